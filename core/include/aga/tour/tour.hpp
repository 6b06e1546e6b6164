#pragma once
// Multiple gravity-assist (MGA) tours (docs/tours.md): a sequence of bodies joined by Lambert arcs
// between their heliocentric states, each intermediate body a flyby of one of three models, the
// launch and the arrival costed as impulses; the objective is the total Δv. Pure functions on
// values: the planets' states come from the caller through `TourProblem::state`, so aga_core stays
// free of I/O.
//
// The formulation is the MGA model of ESA's GTOP database (Izzo, "Global optimization and space
// pruning for spacecraft trajectory design", in Conway (ed.), Spacecraft Trajectory Optimization,
// CUP 2010, Ch. 7): one single-revolution prograde Lambert arc per leg, decision vector
// [t0, T1, ..., Tn] (launch epoch and leg times of flight, days), a powered flyby's impulse given at
// periapsis, a periapsis below its bound penalised linearly, the launch V∞ above what the launcher
// gives counted as Δv, and an insertion into an orbit (rp, e) at the last body.

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "aga/frames.hpp"
#include "aga/tour/capability.hpp"

namespace aga::tour {

enum class FlybyModel {
    ga,          // unpowered: |V∞⁺| = |V∞⁻|, turn at most that of the lowest allowed periapsis
    powered_ga,  // an impulse at periapsis (GTOP's MGA model)
    aga,         // aerogravity assist, constant L/D (Johnson & Longuski; McRonald & Randolph)
};
const char* model_name(FlybyModel m);

// One intermediate body of a tour and how it is flown.
struct FlybySettings {
    FlybyModel model = FlybyModel::powered_ga;
    // ga, powered_ga: the lowest periapsis radius allowed (m from the centre).
    double min_periapsis_radius_m = 0.0;
    // powered_ga: Δv added per metre of periapsis below the bound (1/s; GTOP's Venus and Earth
    // 0.01 km/s per km = 0.01 /s, Jupiter 0.001 /s).
    double periapsis_penalty_per_s = 0.01;
    // aga: the constant-altitude pass' radius (m from the centre) and its lift-to-drag ratio.
    double atmosphere_radius_m = 0.0;
    double lift_to_drag = 0.0;
    // aga: the simulated capability of a vehicle (capability.hpp) in place of the constant-L/D
    // model when set; shared, since every evaluation of a search reads it.
    std::shared_ptr<const Capability> capability;
};

// What a flyby costs for a required incoming and outgoing V∞ (planetocentric, any inertial frame).
struct FlybyOutcome {
    double dv_mps = 0.0;       // the impulse its model needs (ga: the V∞⁺ correction, below)
    double penalty_mps = 0.0;  // powered_ga: the periapsis penalty (0 when rp >= the bound)
    double periapsis_radius_m = 0.0;
    double turn_rad = 0.0;              // angle between V∞⁻ and V∞⁺
    double atmospheric_turn_rad = 0.0;  // aga: θ, the turn flown in the atmosphere (0: none)
    bool feasible = true;               // the periapsis bound met (ga, powered_ga)
    // aga with a simulated capability: the point of the front chosen (capability_choice) and
    // whether the table covers |V∞⁻| (false: only the flyby above the atmosphere is available).
    double v_inf_ratio = 1.0;
    double exit_theta_rad = 0.0;
    double azimuth_rad = 0.0;  // CapabilitySample::azimuth_rad of the pass chosen
    double capability_turn_rad = 0.0;
    bool above_atmosphere = false;
    bool capability_covered = true;
};

// The periapsis radius at which a hyperbola arriving with |V∞⁻| = v_in and leaving with
// |V∞⁺| = v_out (the change made by an impulse at periapsis) turns V∞ by `turn_rad`:
//   asin(1/e⁻) + asin(1/e⁺) = turn,  e± = 1 + rp v±² / mu,
// the root of a function decreasing from π - turn (rp -> 0) to -turn (rp -> ∞): Newton's method,
// kept inside a bracket that it shrinks (so it always converges), to a relative 1e-14.
double periapsis_for_turn(double v_in, double v_out, double turn_rad, double mu);

// GTOP's powered flyby: rp from periapsis_for_turn, Δv = |sqrt(v_out² + 2mu/rp) - sqrt(v_in² + 2mu/rp)|
// (the impulse at periapsis), plus the penalty when rp is below the bound.
FlybyOutcome powered_flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s);
// An unpowered flyby keeps |V∞| and turns at most δmax = 2 asin(1/(1 + rp_min v_in²/mu)); `dv_mps` is
// the distance from the required V∞⁺ to the nearest one it can reach,
// sqrt(v_in² + v_out² - 2 v_in v_out cos(max(0, turn - δmax))): zero for a flyable flyby, what a
// correction near the planet would cost otherwise.
FlybyOutcome unpowered_flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s);
// A constant-L/D aerogravity assist with an exit impulse. A turn a powered flyby makes with
// rp >= the atmosphere's radius ra is flown as one (no atmosphere). Otherwise the hyperbolas
// graze at ra and the rest of the turn, θ = turn - asin(1/e⁻) - asin(1/e⁺) with e± = 1 + ra v±²/mu,
// is flown at constant altitude, where the speed decays as V = V_entry exp(-θ / (L/D))
// (McRonald & Randolph, JSR 27(3) 1990; Johnson & Longuski, AIAA 2000-4031); the impulse at the
// exit gives the speed of the outgoing hyperbola: Δv = |sqrt(v_out² + 2mu/ra) - V_entry e^(-θ/(L/D))|.
// With `capability` set, the simulated model instead: the Δv of capability_choice (the distance from
// the required V∞⁺ to the nearest the vehicle's front reaches), the pass at the front point chosen.
FlybyOutcome aga_flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s);
FlybyOutcome flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s);

struct LaunchSettings {
    double v_inf_free_mps = 0.0;          // what the launcher gives; the excess is Δv (GTOP's DVlaunch)
    std::optional<double> v_inf_max_mps;  // a constraint (sqrt of the launcher's C3 bound)
};

struct ArrivalSettings {
    enum class Kind {
        v_inf,  // the arrival V∞ is the Δv (a rendezvous with the body's heliocentric velocity)
        orbit,  // an impulse at periapsis into the orbit (rp, e) about the last body
        flyby,  // no cost: the tour ends passing the body
    };
    Kind kind = Kind::v_inf;
    double periapsis_radius_m = 0.0;
    double eccentricity = 0.0;
    std::optional<double> v_inf_max_mps;  // a constraint
};

// Δv of an insertion at periapsis rp into an orbit of eccentricity e from a hyperbola of V∞:
// |sqrt(v_inf² + 2mu/rp) - sqrt(mu (1 + e) / rp)|.
double insertion_dv(double v_inf, double mu, double rp, double e);

struct TourBody {
    std::string name;
    double mu_m3_s2 = 0.0;
};

struct TourProblem {
    std::vector<TourBody> bodies;                     // n >= 2, in visit order
    std::vector<FlybySettings> flybys;                // n - 2: bodies[1 .. n-2]
    std::pair<double, double> launch_window_days;     // TDB days past J2000
    std::vector<std::pair<double, double>> tof_days;  // n - 1 leg bounds
    LaunchSettings launch;
    ArrivalSettings arrival;
    std::optional<double> max_duration_days;  // a constraint on the sum of the legs
    double mu_sun = 0.0;
    // A constraint's violation (in m/s, or days x 1 m/s/day for the duration) is added to the
    // objective times this weight, so that the search is drawn back inside.
    double constraint_weight = 10.0;
    // The heliocentric state of bodies[i] at TDB seconds past J2000, in one inertial frame (the
    // result's vectors are in it; the ecliptic of J2000 for the tour job). Called concurrently
    // from the search's threads.
    std::function<State(std::size_t i, double tdb_s)> state;

    std::size_t dimension() const { return bodies.size(); }  // t0 and n - 1 legs
    std::pair<std::vector<double>, std::vector<double>> bounds() const;
};

struct LegOutcome {
    double departure_tdb_s = 0.0, arrival_tdb_s = 0.0;
    Vec3 v_inf_departure_mps = Vec3::Zero(), v_inf_arrival_mps = Vec3::Zero();
    Vec3 departure_velocity_mps = Vec3::Zero(), arrival_velocity_mps = Vec3::Zero();  // heliocentric
};

struct TourEvaluation {
    bool valid = false;  // false: a Lambert arc could not be solved (the fitness is then `invalid_fitness`)
    std::vector<LegOutcome> legs;
    std::vector<FlybyOutcome> flybys;
    double launch_v_inf_mps = 0.0, launch_dv_mps = 0.0;
    double arrival_v_inf_mps = 0.0, arrival_dv_mps = 0.0;
    double flyby_dv_mps = 0.0, penalty_mps = 0.0;  // penalty: periapsis penalties
    double constraint_violation = 0.0;             // launch, arrival, duration (unweighted)
    double total_dv_mps = 0.0;                     // launch + flybys + arrival (no penalty)
    double objective = 0.0;                        // total + penalties + weight x violation
    double time_of_flight_days = 0.0;
};

inline constexpr double invalid_fitness = 1e12;

// The tour of a decision vector [t0 (TDB days past J2000), T1, ..., Tn (days)].
TourEvaluation evaluate(const TourProblem& p, const std::vector<double>& x);

enum class Objectives {
    total_dv,           // one objective: SADE islands, the best champion
    total_dv_and_time,  // a front of the objective (Δv with penalties) against the time of flight: MOEA/D
};

struct SearchSettings {
    Objectives objectives = Objectives::total_dv;
    std::size_t population = 40;
    unsigned generations = 100;  // per step
    std::size_t steps = 10;
    std::vector<unsigned> seeds{1};  // one island each; the best champion wins (lowest seed on a tie)
    std::size_t threads = 0;
    std::function<bool()> cancelled;
    std::function<void()> poll;
    // After every step: steps done, and the best objective and evaluations so far.
    std::function<void(std::size_t, double, long)> after_step;
};

struct FrontPoint {
    std::vector<double> x;
    TourEvaluation evaluation;
};

struct SearchResult {
    std::vector<double> x;
    TourEvaluation best;
    unsigned seed = 0;  // the island it came from
    long evaluations = 0;
    std::size_t steps_done = 0;
    bool cancelled = false;
    std::vector<double> island_best;  // in seed order: each island's lowest objective
    // total_dv_and_time: the non-dominated tours of every island's final population, by increasing
    // objective (so by decreasing time of flight); `x` and `best` are its first.
    std::vector<FrontPoint> front;
};

// Self-adaptive DE (pagmo::sade) islands for total_dv, MOEA/D (pagmo::moead) islands for
// total_dv_and_time, one per seed (planning/islands.hpp); the outcome depends on the seeds and
// settings only.
SearchResult search(const TourProblem& p, const SearchSettings& s);

}  // namespace aga::tour
