#pragma once
// Reference-trajectory planning of chapter 7: node control (7.1) with the entry flight-path angle
// and the bank-angle magnitudes (optionally angles of attack) as decision variables (7.3),
// objectives of Section 7.4 (and the RAAN error of 7.9), the constraints of 7.2 handled by a
// graded penalty (the seed's own advice in 7.7-7.8), solved by pagmo2's MOEA/D (Section 5.4)
// on islands of threads, one per seed (islands.hpp: the runner every optimisation shares).

#include <functional>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "aga/guidance/guidance.hpp"
#include "aga/planning/islands.hpp"
#include "aga/simulator.hpp"

namespace aga::planning {

struct Objective {
    enum class Kind {
        max_atmospheric_bending,
        max_velocity_bending,
        target_atmospheric_bending,
        min_inclination_error,
        min_raan_error
    };
    Kind kind = Kind::max_atmospheric_bending;
    double target_rad = 0.0;  // target_atmospheric_bending
    std::string name() const;
};

struct PlannerSettings {
    SimulationSettings simulation;  // the arrival; its flight-path angle is replaced when optimised
    // The models of `simulation`, built by the caller when the search runs (build_models);
    // empty: each evaluation builds them, uncached (for settings whose models are cheap).
    PassModels models;
    // The control law searched: bank nodes (Section 7.1), or an altitude-hold cruise
    // (guidance::AltitudeHoldController) whose decision variables are the hold altitude and the
    // atmospheric bending angle at which it exits (plus one constant α when `alpha_nodes`).
    enum class Law { nodes, altitude_hold };
    Law law = Law::nodes;
    double hold_altitude_min_m = 0.0, hold_altitude_max_m = 0.0;
    double exit_theta_min_rad = 0.0, exit_theta_max_rad = std::numbers::pi;
    double hold_max_altitude_error_m = 0.0;  // AltitudeHoldSettings::max_altitude_error_m
    // With the altitude-hold law: modulate α over [alpha_min, alpha_max] (needs alpha_nodes' bounds)
    // instead of one constant α decision variable.
    bool hold_modulate_alpha = false;
    std::size_t nodes = 10;
    double bank_min_rad = 0.0, bank_max_rad = std::numbers::pi;
    bool optimise_flight_path_angle = true;
    double fpa_min_rad = 0.0, fpa_max_rad = 0.0;  // relative to the rotating atmosphere
    bool alpha_nodes = false;
    double alpha_min_rad = 0.0, alpha_max_rad = 0.0;
    double alpha_constant_rad = 0.0;
    guidance::ReversalSettings reversal;
    std::optional<double> target_inclination_rad;  // default: the arrival's
    std::vector<Objective> objectives;
    double max_g_load = 15.0;
    double max_heat_flux_w_m2 = 500e4;
    // Optional limits (0 = none): a least outgoing V_inf (osculating, the tables' convention) so
    // that bending is compared at kept energy, and a largest heat load.
    double min_v_inf_out_mps = 0.0;
    double max_heat_load_j_m2 = 0.0;
    double penalty_deg = 180.0;  // objective units (deg) per unit of relative constraint violation
    std::size_t population = 100;
    std::size_t generations = 300;
    std::size_t neighbourhood = 20;  // 20 % of the population (Section 5.4.2)
    double cr = 0.5, f = 1.0;        // Section 5.4.2
    std::vector<unsigned> seeds{1u};
    double selection_max_secondary = 1.0;  // chosen solution: secondary objectives (deg) below this
    // Called after every generation with the fraction done; returning true from `cancelled`
    // stops between generations.
    std::function<void(double)> progress;
    std::function<bool()> cancelled;
    // Called after every generation with the generations done, the fitness evaluations so far
    // (all islands) and the best first objective (penalised, deg) in any island's population.
    std::function<void(std::size_t generation, std::size_t evaluations, double best)> on_generation;
};

// Throws std::invalid_argument naming the setting (nodes < 2, inverted bounds, population too
// small for the neighbourhood, ...).
void check(const PlannerSettings& s);

std::size_t dimension(const PlannerSettings& s);
std::pair<std::vector<double>, std::vector<double>> bounds(const PlannerSettings& s);  // decision units: deg

struct Decision {
    double flight_path_angle_rad = 0.0;
    guidance::NodeProfile profile;                       // Law::nodes
    std::optional<guidance::AltitudeHoldSettings> hold;  // Law::altitude_hold
};
Decision decode(const PlannerSettings& s, const std::vector<double>& x);
State initial_state(const PlannerSettings& s, double flight_path_angle_rad);
guidance::ReversalSettings reversal(const PlannerSettings& s);

// The graded penalty of every optimisation of a pass (the planner's and the patch job's):
// the relative excess of each limit (0 where a limit is absent), plus 1 + max(0, 1 - e) for a
// pass that does not leave on a hyperbola (capture or impact) and 1 more for a pass that failed
// (the step size collapsed). 0 when feasible.
struct PassLimits {
    double max_g_load = 15.0;
    double max_heat_flux_w_m2 = 500e4;
    double max_heat_load_j_m2 = 0.0;  // 0 = none
    double min_v_inf_out_mps = 0.0;   // 0 = none
};
bool leaves(const PassSummary& p, bool failed);  // exited the atmosphere on a hyperbola
double constraint_violation(const PassSummary& p, const PassLimits& limits, bool failed);
PassLimits limits_of(const PlannerSettings& s);

struct Evaluation {
    std::vector<double> x;
    std::vector<double> objectives;  // raw, deg (to minimise; bending as its negative)
    std::vector<double> fitness;     // objectives + penalty
    double penalty = 0.0;            // relative violation, 0 when feasible
    bool feasible = false;
    PassSummary summary;
    std::size_t island = 0;
};
Evaluation evaluate(const PlannerSettings& s, const std::vector<double>& x);

struct IslandReport {
    unsigned seed = 0;
    long evaluations = 0;
    std::vector<double> best_objectives;  // of its best feasible individual by the first objective
    bool feasible = false;
};

struct PlannerResult {
    std::vector<Evaluation> pareto;  // feasible, non-dominated, sorted by the first objective
    Evaluation chosen;
    bool cancelled = false;
    long evaluations = 0;
    std::size_t generations_done = 0;
    double wall_s = 0.0;
    std::vector<IslandReport> islands;
};

PlannerResult plan(const PlannerSettings& s);

// The islands of `plan` one at a time, so that each can run as a task on any host (`island_tasks`,
// docs/api.md `optimize`; docs/scale.md, "Fan-out").
// evolve_island(s, k) is island k of plan(s) (seed s.seeds[k]) alone: its final population
// evaluated, bit for bit what plan's island k holds; combine_islands joins the outcomes of
// every island, in seed order, into plan's result (without wall_s).
struct IslandOutcome {
    IslandReport report;
    std::vector<Evaluation> evaluations;  // the final population, island = k
    std::size_t generations_done = 0;
    bool cancelled = false;
};
IslandOutcome evolve_island(const PlannerSettings& s, std::size_t k);
PlannerResult combine_islands(const PlannerSettings& s, const std::vector<IslandOutcome>& islands);

// Section 6.3.1: MOEA/D wired as in `plan`, on the Himmelblau function over -5 <= x <= 0,
// 0 <= y <= 5 (both objectives the same function). Returns the best point found and its value.
struct HimmelblauResult {
    double x = 0.0, y = 0.0, f = 0.0;
};
HimmelblauResult himmelblau_check(std::size_t population, std::size_t generations, unsigned seed);

// Single-objective tuning with pagmo's SADE (the seed tunes zeta, omega of Section 9.1 this way):
// minimises f over the box, deterministic for a seed: one island of run_islands, f called from
// its thread, `poll` (when given) from the calling thread about every 20 ms.
struct ScalarResult {
    std::vector<double> x;
    double f = 0.0;
    long evaluations = 0;
};
ScalarResult minimise_sade(const std::function<double(const std::vector<double>&)>& f,
                           const std::vector<double>& lo, const std::vector<double>& hi,
                           std::size_t population, std::size_t generations, unsigned seed,
                           const std::function<void()>& poll = {});
ScalarResult scalar_result(const Island& island);  // its champion and evaluations

}  // namespace aga::planning
