#pragma once
// Leg patching (docs/patch.md, "Formulas and sources"): two-body conics about the Sun or a
// planet, Izzo's Lambert solver, the hyperbolic B-plane and entry targeting. Pure functions on
// values: the planet's state comes from the caller (the job layer reads it from the ephemeris), so
// aga_core stays free of I/O.

#include <functional>
#include <optional>
#include <vector>

#include "aga/constants.hpp"
#include "aga/frames.hpp"

namespace aga::patch {

// Obliquity of the ecliptic of J2000 as SPICE's ECLIPJ2000 uses it (constants.hpp).
inline constexpr double obliquity_j2000_rad = constants::obliquity_j2000_rad;
// J2000 (EME2000) components -> ECLIPJ2000 components: R1(obliquity).
Mat3 ecliptic_from_j2000();
// Both halves of a state rotated by `c`.
State rotate_state(const Mat3& c, const State& s);

// Classical elements of a two-body orbit relative to the frame's XY plane (ellipse or hyperbola).
struct Elements {
    double sma_m = 0.0;  // a (negative for a hyperbola)
    double eccentricity = 0.0;
    double inclination_rad = 0.0;    // angle between h and +Z
    double raan_rad = 0.0;           // from +X toward +Y, [0, 2 pi); 0 for an equatorial orbit
    double arg_periapsis_rad = 0.0;  // [0, 2 pi); from the node (or +X when equatorial)
    double true_anomaly_rad = 0.0;   // [0, 2 pi)
};
Elements elements_from_state(const State& s, double mu);

// Universal-variable Kepler propagation (Battin 1999, Ch. 4; Vallado 2013, Alg. 8) by `dt_s`
// (either sign) of a two-body state about `mu`. Throws aga::ComputationError (computation_error.hpp) if it
// fails to converge.
State propagate_kepler(const State& s, double mu, double dt_s);

// Time from periapsis (negative before it) at radius `r` on a hyperbola, on the incoming (before
// periapsis) or outgoing branch. Requires rp <= r.
double hyperbolic_time_from_periapsis(double mu, double v_inf, double rp, double r, bool incoming);

// Izzo (2015), "Revisiting Lambert's problem", Celest. Mech. Dyn. Astr. 121:1-15. All solutions
// with up to `max_revolutions` full revolutions; the transfer direction is prograde about +Z
// unless `retrograde`. Solutions: index 0 is the single-revolution one; then for each N the
// left (long-period) and right (short-period) branch.
struct LambertSolution {
    int revolutions = 0;
    Vec3 v1_mps, v2_mps;
    int iterations = 0;
};
std::vector<LambertSolution> solve_lambert(const Vec3& r1, const Vec3& r2, double tof_s, double mu,
                                           bool retrograde = false, int max_revolutions = 0);

// B-plane of a hyperbolic approach (Kizner 1961; Vallado 2013 Sec. 12.7): S along V-infinity,
// T = S x pole / |S x pole| (in the reference plane, the planet's equator when pole = spin axis),
// R = S x T; B from the planet to the asymptote's piercing point.
struct BPlane {
    Vec3 v_inf_mps;  // incoming V-infinity vector
    double v_inf = 0.0;
    Vec3 s_hat, t_hat, r_hat;
    double b_m = 0.0;  // |B|
    double b_dot_t_m = 0.0, b_dot_r_m = 0.0;
    double angle_rad = 0.0;  // atan2(B.R, B.T)
    double periapsis_radius_m = 0.0;
    double eccentricity = 0.0;
};
// From a planetocentric hyperbolic state; nullopt when the orbit is not a hyperbola.
std::optional<BPlane> b_plane_from_state(const State& s, double mu, const Vec3& pole);
// From the V-infinity vector, |B| and the B-plane angle.
BPlane b_plane_from_v_inf(const Vec3& v_inf_mps, double b_m, double angle_rad, double mu, const Vec3& pole);
// Impact parameter for a periapsis radius: b = rp sqrt(1 + 2 mu / (rp v_inf^2)).
double impact_parameter_for_periapsis(double rp, double v_inf, double mu);
double periapsis_for_impact_parameter(double b, double v_inf, double mu);

// The state on the incoming branch at radius r (r >= rp) of the hyperbola a B-plane defines.
State state_at_radius(const BPlane& bp, double mu, double r, bool incoming = true);
// The incoming and outgoing asymptote unit vectors.
Vec3 outgoing_v_inf(const BPlane& bp, double mu);

// Where the targeting puts the entry.
struct EntryTarget {
    enum class Mode { periapsis_altitude, flight_path_angle_inertial, flight_path_angle_rotating };
    Mode mode = Mode::periapsis_altitude;
    double value = 0.0;  // periapsis radius (m) or flight-path angle (rad)
    double interface_radius_m = 0.0;
    double rotation_rate_rad_s = 0.0;  // for the rotating-frame flight-path angle (about `pole`)
};
struct EntryResult {
    BPlane b_plane;
    State entry_state;                 // in the frame of the V-infinity vector
    double time_to_periapsis_s = 0.0;  // from the entry to the conic's periapsis (> 0)
    double flight_path_angle_inertial_rad = 0.0;
};
// Throws std::invalid_argument with a message saying why a target cannot be reached (periapsis
// above the interface, flight-path angle not on this hyperbola, ...).
EntryResult target_entry(const Vec3& v_inf_mps, double b_plane_angle_rad, double mu, const Vec3& pole,
                         const EntryTarget& target);

// Laplace's sphere of influence a (m_p / m_sun)^(2/5), with `a` the planet's distance.
inline double sphere_of_influence_m(double distance_m, double mu_planet, double mu_sun);

// Onward leg: the spacecraft's heliocentric conic (state `s0` at t = 0, two-body about the Sun)
// against a body whose heliocentric state `body(t)` is given (an ephemeris), over 0..t_max.
// Closest approach: the least distance on a grid of `samples` instants, refined by golden-section
// search between the neighbouring grid points; the first entry into the body's sphere of influence
// (radius `soi_m`, taken constant) by bisection on the grid interval where it happens.
struct OnwardResult {
    double closest_time_s = 0.0;  // since t = 0
    double closest_distance_m = 0.0;
    double relative_speed_mps = 0.0;  // at closest approach
    bool enters_soi = false;
    double soi_entry_time_s = 0.0;
    State relative_state_at_soi;  // spacecraft minus body, at SOI entry
};
OnwardResult onward_closest_approach(const State& s0, double mu_sun, const std::function<State(double)>& body,
                                     double t_max_s, double soi_m, std::size_t samples = 4000);

// The geometric bound of a swing-by (docs/validation.md, "Rosetta against its geometric bound"):
// the best change of heliocentric speed |V_p + V_out u| - |V_p + V_in| over every direction u
// within `cone_rad` of the incoming V_inf (the bending achieved or allowed), for an outgoing excess
// speed V_out. minimise = true for the largest decrease. The optimum lies on the cone's
// axis-to-(-/+V_p) great circle: u = -/+V_p direction when the cone contains it, else the cone's
// edge nearest it.
double speed_change_bound_mps(const Vec3& v_planet, const Vec3& v_inf_in, double v_inf_out, double cone_rad,
                              bool minimise);

}  // namespace aga::patch

#include <cmath>
inline double aga::patch::sphere_of_influence_m(double distance_m, double mu_planet, double mu_sun) {
    return distance_m * std::pow(mu_planet / mu_sun, 0.4);
}
