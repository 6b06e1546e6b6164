#pragma once
// The simulated capability of an aerogravity assist (docs/tours.md, "Simulated AGA capability"):
// for a grid of incoming |V∞⁻|, what a named vehicle flies under its limits, as the front of the
// turn of V∞ against the kept fraction |V∞⁺|/|V∞⁻|, and the cost of a flyby the tour's legs ask
// for, interpolated in that table. Pure functions on values: the passes are flown by the caller
// (the job layer, with the simulator), through `CapabilityGrid`'s callback.
#include <cstddef>
#include <functional>
#include <vector>

#include "aga/frames.hpp"

namespace aga::tour {

// One simulated pass of the table: the altitude-hold law's exit angle (its parameter) and what the
// pass did, as the simulator's pass summary reports it.
struct CapabilityPoint {
    double exit_theta_rad = 0.0;        // the law's exit bending angle (the parameter flown)
    double ratio = 1.0;                 // |V∞⁺| / |V∞⁻|, both at infinity
    double turn_rad = 0.0;              // angle between the incoming and outgoing asymptotes
    double atmospheric_turn_rad = 0.0;  // Eq. (7.1) between the interface crossings
    double azimuth_rad = 0.0;           // CapabilitySample::azimuth_rad of this pass
    double max_g_load = 0.0, max_heat_flux_w_m2 = 0.0, heat_load_j_m2 = 0.0;
    bool feasible = false;  // left on a hyperbola within every limit
    bool analytic = false;  // the flyby above the atmosphere (no pass flown)
};

struct CapabilityRow {
    double v_inf_mps = 0.0;
    std::vector<CapabilityPoint> points;  // every pass flown, by the grid's exit angles
    // The front: the point above the atmosphere first (ratio 1), then the feasible passes that no
    // other beats in both turn and ratio, by decreasing ratio (so increasing turn).
    std::vector<CapabilityPoint> front;
};

struct Capability {
    std::vector<CapabilityRow> rows;     // by increasing v_inf_mps, at least two
    std::vector<double> exit_theta_rad;  // the exit angles of every row's points, increasing
    double interface_radius_m = 0.0;
    double mu_m3_s2 = 0.0;
};

struct CapabilityGrid {
    std::vector<double> v_inf_mps;       // increasing, at least two
    std::vector<double> exit_theta_rad;  // the law's exit angles flown at each |V∞⁻|
    double interface_radius_m = 0.0;     // where the atmosphere begins (the flyby above it)
    double mu_m3_s2 = 0.0;
    // Flies one pass: |V∞⁻| and the exit angle; returns the point (exit_theta_rad filled in by the
    // caller or not: the builder sets it).
    std::function<CapabilityPoint(double v_inf_mps, double exit_theta_rad)> fly;
};

// The front of a row's points (CapabilityRow::front) with the flyby above the atmosphere at its
// head: ratio 1, turn 2 asin(1 / (1 + r_i v²/mu)) (the unpowered hyperbola grazing the interface).
std::vector<CapabilityPoint> capability_front(const std::vector<CapabilityPoint>& points, double v_inf_mps,
                                              double interface_radius_m, double mu);

// Every pass of the grid flown (row by row, in grid order) and each row's front.
Capability build_capability(const CapabilityGrid& g);

// The capability at an incoming |V∞⁻| and an exit angle of the law: the grid's points interpolated
// bilinearly in |V∞⁻| and the exit angle (the same control parameter in every row, so a sample is
// a pass one can fly), feasible only when every grid point it is interpolated from is. Exit angles
// below the grid's first are not sampled (no pass of the grid stands for them).
struct CapabilitySample {
    double ratio = 1.0, turn_rad = 0.0, atmospheric_turn_rad = 0.0, exit_theta_rad = 0.0;
    // Where the outgoing V∞ lies about the incoming one: 0 in the plane the B-plane targeting sets
    // (toward -B), positive toward S x (-B) (the out-of-plane part of the law's sideways lift).
    double azimuth_rad = 0.0;
    bool feasible = false;
    bool analytic = false;  // the flyby above the atmosphere (ratio 1, no pass)
};
// False when v_in is outside the table's |V∞⁻| (then only the flyby above the atmosphere is known).
bool capability_covers(const Capability& c, double v_in);
CapabilitySample capability_at(const Capability& c, double v_in, double exit_theta_rad);

// The cheapest reachable outgoing V∞ for a required one (docs/tours.md): the reachable set is every
// feasible pass of the interpolated table (V∞⁺ of magnitude ratio |V∞⁻| at a turn of turn(θ), in
// any plane about V∞⁻, the B-plane angle choosing it) and, at ratio 1, every turn up to that of the
// hyperbola grazing the interface (the flyby above the atmosphere); the cost is the distance from
// the required V∞⁺ to its nearest reachable vector,
//   sqrt(v_out² + v² - 2 v_out v cos(δ - turn(θ))),  v = ratio(θ) |V∞⁻|,
// minimised over the exit angle θ (a grid of 64 intervals over the table's exit angles, then
// golden-section search on the two intervals about the best feasible one).
struct CapabilityChoice {
    double dv_mps = 0.0;
    CapabilitySample sample;
    bool covered = true;  // v_in inside the table
};
CapabilityChoice capability_choice(const Capability& c, const Vec3& v_inf_in, const Vec3& v_inf_out);

}  // namespace aga::tour
