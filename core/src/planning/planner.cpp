#include "aga/planning/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "aga/executor.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/planning/islands.hpp"

namespace aga::planning {

namespace {

constexpr double pi = std::numbers::pi;
constexpr double deg = pi / 180.0;

double wrap_deg(double a) {
    a = std::remainder(a, 360.0);
    return std::abs(a);
}

// The planner's problem (a plain struct as pagmo's UDPs): fitness = objectives + graded penalty.
struct NodeProblem {
    std::shared_ptr<const PlannerSettings> s;
    std::vector<double> fitness(const std::vector<double>& x) const { return evaluate(*s, x).fitness; }
    std::pair<std::vector<double>, std::vector<double>> get_bounds() const { return bounds(*s); }
    std::vector<double>::size_type get_nobj() const { return s->objectives.size(); }
    std::string get_name() const { return "aga node-control planner"; }
};

struct HimmelblauProblem {
    std::vector<double> fitness(const std::vector<double>& v) const {
        const double x = v[0], y = v[1];
        const double f = (x * x + y - 11.0) * (x * x + y - 11.0) + (x + y * y - 7.0) * (x + y * y - 7.0);
        return {f, f};
    }
    std::pair<std::vector<double>, std::vector<double>> get_bounds() const {
        return {{-5.0, 0.0}, {0.0, 5.0}};
    }
    std::vector<double>::size_type get_nobj() const { return 2u; }
};

struct ScalarProblem {
    std::shared_ptr<const std::function<double(const std::vector<double>&)>> f;
    std::vector<double> lo, hi;
    std::vector<double> fitness(const std::vector<double>& x) const { return {(*f)(x)}; }
    std::pair<std::vector<double>, std::vector<double>> get_bounds() const { return {lo, hi}; }
    std::vector<double>::size_type get_nobj() const { return 1u; }
};

bool dominates(const std::vector<double>& a, const std::vector<double>& b) {
    bool strictly = false;
    for (std::size_t i = 0; i < a.size(); ++i) {
        if (a[i] > b[i]) return false;
        if (a[i] < b[i]) strictly = true;
    }
    return strictly;
}

Moead moead_of(const PlannerSettings& s) {
    // Tchebycheff decomposition with DE operators (Section 5.4.1), one generation per step; grid
    // weights for two objectives, low-discrepancy weights (any population size) for three.
    Moead m;
    m.generations = 1u;
    m.weights = s.objectives.size() == 2 ? Moead::Weights::grid : Moead::Weights::low_discrepancy;
    m.neighbourhood = s.neighbourhood;
    m.cr = s.cr;
    m.f = s.f;
    return m;
}

// The islands of `plan` (all seeds) or of `evolve_island` (one), one MOEA/D generation per step.
IslandsSettings islands_of(const PlannerSettings& s, std::vector<unsigned> seeds) {
    IslandsSettings is;
    is.algorithm = moead_of(s);
    is.population = s.population;
    is.seeds = std::move(seeds);
    is.steps = s.generations;
    return is;
}

}  // namespace

std::string Objective::name() const {
    switch (kind) {
        case Kind::max_atmospheric_bending:
            return "max_atmospheric_bending";
        case Kind::max_velocity_bending:
            return "max_velocity_bending";
        case Kind::target_atmospheric_bending:
            return "target_atmospheric_bending";
        case Kind::min_inclination_error:
            return "min_inclination_error";
        case Kind::min_raan_error:
            return "min_raan_error";
    }
    return "?";
}

void check(const PlannerSettings& s) {
    auto fail = [](const std::string& m) { throw std::invalid_argument(m); };
    if (s.law == PlannerSettings::Law::nodes && s.nodes < 2)
        fail("nodes: at least 2 nodes are needed, got " + std::to_string(s.nodes));
    if (s.law == PlannerSettings::Law::altitude_hold) {
        if (!(s.hold_altitude_min_m > 0.0 && s.hold_altitude_min_m <= s.hold_altitude_max_m))
            fail("altitude_bounds_m: [lowest, highest] above the surface, lowest <= highest");
        if (!(s.exit_theta_min_rad >= 0.0 && s.exit_theta_min_rad <= s.exit_theta_max_rad))
            fail("exit_theta_bounds_deg: [lowest, highest] with 0 <= lowest <= highest");
        if (s.hold_modulate_alpha && !(s.alpha_nodes && s.alpha_min_rad < s.alpha_max_rad))
            fail("modulate_alpha: needs \"angle_of_attack\": {\"bounds_deg\": [lo, hi]} with lo < hi");
    }
    if (!(s.bank_min_rad <= s.bank_max_rad))
        fail("bank_bounds_deg: the lower bound is above the upper bound");
    if (s.optimise_flight_path_angle && !(s.fpa_min_rad <= s.fpa_max_rad))
        fail("flight_path_angle_bounds_deg: the lower bound is above the upper bound");
    if (s.alpha_nodes && !(s.alpha_min_rad <= s.alpha_max_rad))
        fail("angle_of_attack.bounds_deg: the lower bound is above the upper bound");
    if (s.objectives.size() < 2 || s.objectives.size() > 3)
        fail("objectives: MOEA/D needs 2 or 3 objectives");
    if (s.neighbourhood < 2) fail("neighbourhood: at least 2");
    if (s.population < s.neighbourhood + 1)
        fail("population: " + std::to_string(s.population) + " is too small for a neighbourhood of " +
             std::to_string(s.neighbourhood) + " (needs at least neighbourhood + 1)");
    if (s.seeds.empty()) fail("seeds: at least one seed");
}

std::size_t dimension(const PlannerSettings& s) {
    if (s.law == PlannerSettings::Law::altitude_hold)
        return (s.optimise_flight_path_angle ? 1 : 0) + 2 + (s.alpha_nodes && !s.hold_modulate_alpha ? 1 : 0);
    return (s.optimise_flight_path_angle ? 1 : 0) + s.nodes * (s.alpha_nodes ? 2 : 1);
}

std::pair<std::vector<double>, std::vector<double>> bounds(const PlannerSettings& s) {
    std::vector<double> lo, hi;
    if (s.optimise_flight_path_angle) {
        lo.push_back(s.fpa_min_rad / deg);
        hi.push_back(s.fpa_max_rad / deg);
    }
    if (s.law == PlannerSettings::Law::altitude_hold) {
        // [h_ref (m), θ_exit (deg), α (deg) when optimised]
        lo.push_back(s.hold_altitude_min_m);
        hi.push_back(s.hold_altitude_max_m);
        lo.push_back(s.exit_theta_min_rad / deg);
        hi.push_back(s.exit_theta_max_rad / deg);
        if (s.alpha_nodes && !s.hold_modulate_alpha) {
            lo.push_back(s.alpha_min_rad / deg);
            hi.push_back(s.alpha_max_rad / deg);
        }
        return {lo, hi};
    }
    for (std::size_t i = 0; i < s.nodes; ++i) {
        lo.push_back(s.bank_min_rad / deg);
        hi.push_back(s.bank_max_rad / deg);
    }
    if (s.alpha_nodes)
        for (std::size_t i = 0; i < s.nodes; ++i) {
            lo.push_back(s.alpha_min_rad / deg);
            hi.push_back(s.alpha_max_rad / deg);
        }
    return {lo, hi};
}

Decision decode(const PlannerSettings& s, const std::vector<double>& x) {
    Decision d;
    std::size_t k = 0;
    const double w = s.simulation.body.rotation_rate_rad_s;
    d.flight_path_angle_rad =
        s.optimise_flight_path_angle
            ? x[k++] * deg
            : flight_parameters(s.simulation.initial_state, 0.0, w, s.simulation.body.radius_m)
                  .flight_path_angle_rad;
    if (s.law == PlannerSettings::Law::altitude_hold) {
        guidance::AltitudeHoldSettings h;
        h.altitude_m = x[k++];
        h.exit_theta_rad = x[k++] * deg;
        h.alpha_rad = s.alpha_nodes && !s.hold_modulate_alpha ? x[k++] * deg : s.alpha_constant_rad;
        if (s.hold_modulate_alpha) {
            h.modulate_alpha = true;
            h.alpha_min_rad = s.alpha_min_rad;
            h.alpha_max_rad = s.alpha_max_rad;
            h.alpha_rad = s.alpha_max_rad;
        }
        h.max_altitude_error_m = s.hold_max_altitude_error_m;
        h.reversal = reversal(s);
        d.hold = h;
        d.profile.alpha_constant_rad = h.alpha_rad;
        return d;
    }
    d.profile.theta_rad = guidance::NodeProfile::default_theta_rad(s.nodes);
    for (std::size_t i = 0; i < s.nodes; ++i) d.profile.bank_rad.push_back(x[k++] * deg);
    if (s.alpha_nodes)
        for (std::size_t i = 0; i < s.nodes; ++i) d.profile.alpha_rad.push_back(x[k++] * deg);
    d.profile.alpha_constant_rad = s.alpha_constant_rad;
    return d;
}

State initial_state(const PlannerSettings& s, double fpa) {
    const double w = s.simulation.body.rotation_rate_rad_s, r = s.simulation.body.radius_m;
    FlightParameters fp = flight_parameters(s.simulation.initial_state, 0.0, w, r);
    fp.flight_path_angle_rad = fpa;
    return inertial_state(fp, 0.0, w, r);
}

guidance::ReversalSettings reversal(const PlannerSettings& s) {
    guidance::ReversalSettings r = s.reversal;
    if (s.target_inclination_rad && !r.target_inclination_rad)
        r.target_inclination_rad = s.target_inclination_rad;
    return r;
}

bool leaves(const PassSummary& p, bool failed) {
    return !failed && p.exit_reason == ExitReason::exited_atmosphere && p.conic_out.eccentricity > 1.0;
}

double constraint_violation(const PassSummary& p, const PassLimits& l, bool failed) {
    // Graded penalty (Sections 7.7-7.8): relative excess of each limit, so that an infeasible
    // pass still tells the search how far off it is; a pass that does not leave (capture or
    // impact) costs at least 1 and more the less hyperbolic it is, a pass that failed 1 more.
    double pen = 0.0;
    pen += std::max(0.0, p.max_g_load / l.max_g_load - 1.0);
    pen += std::max(0.0, p.max_heat_flux_w_m2 / l.max_heat_flux_w_m2 - 1.0);
    if (l.max_heat_load_j_m2 > 0.0) pen += std::max(0.0, p.heat_load_j_m2 / l.max_heat_load_j_m2 - 1.0);
    if (l.min_v_inf_out_mps > 0.0) {
        const double v = std::isfinite(p.conic_out.v_inf_mps) ? p.conic_out.v_inf_mps : 0.0;
        pen += std::max(0.0, 1.0 - v / l.min_v_inf_out_mps);
    }
    if (!leaves(p, failed)) pen += 1.0 + std::max(0.0, 1.0 - p.conic_out.eccentricity);
    if (failed) pen += 1.0;
    return pen;
}

PassLimits limits_of(const PlannerSettings& s) {
    return {s.max_g_load, s.max_heat_flux_w_m2, s.max_heat_load_j_m2, s.min_v_inf_out_mps};
}

Evaluation evaluate(const PlannerSettings& s, const std::vector<double>& x) {
    Evaluation e;
    e.x = x;
    const Decision d = decode(s, x);
    SimulationSettings sim = s.simulation;
    sim.record_trajectory = false;
    sim.cancelled = nullptr;
    if (s.optimise_flight_path_angle) sim.initial_state = initial_state(s, d.flight_path_angle_rad);
    const PassModels models = s.models.atmosphere && s.models.aerodynamics ? s.models : build_models(sim);
    std::unique_ptr<Controller> controller;
    if (d.hold)
        controller = std::make_unique<guidance::AltitudeHoldController>(
            *d.hold, sim.body.mu_m3_s2, sim.body.rotation_rate_rad_s, models.aerodynamics);
    else
        controller = std::make_unique<guidance::NodeController>(d.profile, reversal(s));
    e.summary = simulate(sim, models, *controller).summary;
    // The step size collapsed: treat as the worst outcome (an empty summary, as before the pass).
    const bool failed = e.summary.exit_reason == ExitReason::step_size_collapsed;
    if (failed) e.summary = PassSummary{};
    const PassSummary& p = e.summary;
    const double pen = constraint_violation(p, limits_of(s), failed);
    e.penalty = pen;
    e.feasible = pen == 0.0;
    const double i_target = s.target_inclination_rad ? *s.target_inclination_rad : p.conic_in.inclination_rad;
    for (const Objective& o : s.objectives) {
        double v = 0.0;
        switch (o.kind) {
            case Objective::Kind::max_atmospheric_bending:
                v = -p.atmospheric_bending_rad / deg;
                break;
            case Objective::Kind::max_velocity_bending:
                v = std::isfinite(p.velocity_bending_rad) ? -p.velocity_bending_rad / deg : 0.0;
                break;
            case Objective::Kind::target_atmospheric_bending:
                v = std::abs(p.atmospheric_bending_rad - o.target_rad) / deg;
                break;
            case Objective::Kind::min_inclination_error:
                v = std::abs(p.conic_out.inclination_rad - i_target) / deg;
                break;
            case Objective::Kind::min_raan_error:
                v = wrap_deg((p.conic_out.raan_rad - p.conic_in.raan_rad) / deg);
                break;
        }
        if (failed || !std::isfinite(v)) v = 180.0;
        e.objectives.push_back(v);
        e.fitness.push_back(v + s.penalty_deg * pen);
    }
    return e;
}

namespace {
// An island's final population re-evaluated for its constraint values and pass summaries.
IslandOutcome finish_island(const PlannerSettings& s, std::size_t k, const Island& isl) {
    IslandOutcome out;
    IslandReport& rep = out.report;
    rep.seed = s.seeds[k];
    rep.evaluations = isl.evaluations;
    for (const auto& x : isl.x) {
        Evaluation e = evaluate(s, x);
        e.island = k;
        ++rep.evaluations;
        if (e.feasible && (!rep.feasible || e.objectives[0] < rep.best_objectives[0])) {
            rep.feasible = true;
            rep.best_objectives = e.objectives;
        }
        out.evaluations.push_back(std::move(e));
    }
    return out;
}

// finish_island for every island on the executor's threads: they are independent, so the
// outcome is the same as one after the other, and the 4 x 100 final passes share the cores.
std::vector<IslandOutcome> finish_islands(const PlannerSettings& s, const std::vector<Island>& run) {
    std::vector<IslandOutcome> out(run.size());
    parallel_for(run.size(), [&](std::size_t k) { out[k] = finish_island(s, k, run[k]); });
    return out;
}

std::shared_ptr<PlannerSettings> without_callbacks(const PlannerSettings& s_in) {
    auto s = std::make_shared<PlannerSettings>(s_in);
    s->progress = nullptr;
    s->cancelled = nullptr;
    s->on_generation = nullptr;
    return s;
}
}  // namespace

PlannerResult plan(const PlannerSettings& s_in) {
    check(s_in);
    const auto t0 = std::chrono::steady_clock::now();
    auto s = without_callbacks(s_in);
    // One island per seed, no migration, so every island is the run its seed alone would give
    // (evolve_island, run as a task elsewhere).
    IslandsSettings is = islands_of(*s, s->seeds);
    is.cancelled = s_in.cancelled;
    is.after_step = [&](std::size_t g, const std::vector<Island>& now) {
        if (s_in.on_generation) {
            std::size_t evaluations = 0;
            double best = std::numeric_limits<double>::infinity();
            for (const auto& isl : now) {
                evaluations += static_cast<std::size_t>(isl.evaluations);
                for (const auto& f : isl.f)
                    if (!f.empty()) best = std::min(best, f[0]);
            }
            s_in.on_generation(g, evaluations, best);
        }
        if (s_in.progress) s_in.progress(static_cast<double>(g) / static_cast<double>(s->generations + 1));
    };
    const IslandsResult run = run_islands(problem_of(NodeProblem{s}), is);

    const std::vector<IslandOutcome> islands = finish_islands(*s, run.islands);
    PlannerResult res = combine_islands(*s, islands);
    res.cancelled = run.cancelled;
    res.generations_done = run.steps_done;
    if (s_in.progress) s_in.progress(1.0);
    res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
}

IslandOutcome evolve_island(const PlannerSettings& s_in, std::size_t k) {
    check(s_in);
    if (k >= s_in.seeds.size()) throw std::invalid_argument("island: no seed " + std::to_string(k));
    auto s = without_callbacks(s_in);
    // What plan's island k does: the same population and algorithm from the seed, one evolve
    // per generation on the same algorithm object.
    IslandsSettings is = islands_of(*s, {s->seeds[k]});
    is.threads = 1;
    is.cancelled = s_in.cancelled;
    is.after_step = [&](std::size_t g, const std::vector<Island>&) {
        if (s_in.progress) s_in.progress(static_cast<double>(g) / static_cast<double>(s->generations + 1));
    };
    const IslandsResult run = run_islands(problem_of(NodeProblem{s}), is);
    IslandOutcome out = finish_island(*s, k, run.islands.front());
    out.generations_done = run.steps_done;
    out.cancelled = run.cancelled;
    return out;
}

PlannerResult combine_islands(const PlannerSettings& s, const std::vector<IslandOutcome>& islands) {
    PlannerResult res;
    std::vector<Evaluation> all;
    for (const auto& isl : islands) {
        res.evaluations += isl.report.evaluations;
        res.islands.push_back(isl.report);
        all.insert(all.end(), isl.evaluations.begin(), isl.evaluations.end());
    }
    for (const auto& e : all) {
        if (!e.feasible) continue;
        bool dominated = false;
        for (const auto& o : all)
            if (o.feasible && dominates(o.objectives, e.objectives)) {
                dominated = true;
                break;
            }
        bool duplicate = false;
        for (const auto& p : res.pareto) duplicate = duplicate || p.objectives == e.objectives;
        if (!dominated && !duplicate) res.pareto.push_back(e);
    }
    std::sort(res.pareto.begin(), res.pareto.end(),
              [](const Evaluation& a, const Evaluation& b) { return a.objectives < b.objectives; });
    if (!res.pareto.empty()) {
        // The seed's pick (Fig. 7.2): the best first objective among solutions whose other
        // objectives (inclination, RAAN error) stay within the threshold.
        const Evaluation* best = nullptr;
        for (const auto& p : res.pareto) {
            bool ok = true;
            for (std::size_t i = 1; i < p.objectives.size(); ++i)
                ok = ok && p.objectives[i] <= s.selection_max_secondary;
            if (ok && (!best || p.objectives[0] < best->objectives[0])) best = &p;
        }
        res.chosen = best ? *best : res.pareto.front();
    } else if (!all.empty()) {
        res.chosen = *std::min_element(all.begin(), all.end(), [](const Evaluation& a, const Evaluation& b) {
            return a.penalty < b.penalty || (a.penalty == b.penalty && a.fitness < b.fitness);
        });
    }
    for (const auto& isl : islands)
        res.generations_done = std::max(res.generations_done, isl.generations_done);
    return res;
}

HimmelblauResult himmelblau_check(std::size_t population, std::size_t generations, unsigned seed) {
    Moead m;
    m.generations = static_cast<unsigned>(generations);
    m.neighbourhood = std::max<std::size_t>(2, population / 5);
    IslandsSettings is;
    is.algorithm = m;
    is.population = population;
    is.seeds = {seed};
    const Island isl = run_islands(problem_of(HimmelblauProblem{}), is).islands.front();
    HimmelblauResult r;
    r.f = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < isl.f.size(); ++i)
        if (isl.f[i][0] < r.f) {
            r.f = isl.f[i][0];
            r.x = isl.x[i][0];
            r.y = isl.x[i][1];
        }
    return r;
}

ScalarResult minimise_sade(const std::function<double(const std::vector<double>&)>& f,
                           const std::vector<double>& lo, const std::vector<double>& hi,
                           std::size_t population, std::size_t generations, unsigned seed,
                           const std::function<void()>& poll) {
    ScalarProblem p{std::make_shared<const std::function<double(const std::vector<double>&)>>(f), lo, hi};
    IslandsSettings is;
    Sade sade;
    sade.generations = static_cast<unsigned>(generations);
    is.algorithm = sade;
    is.population = population;
    is.seeds = {seed};
    is.threads = 1;
    is.poll = poll;
    return scalar_result(run_islands(problem_of(std::move(p)), is).islands.front());
}

ScalarResult scalar_result(const Island& isl) {
    ScalarResult r;
    r.x = isl.champion_x;
    r.f = isl.champion_f.empty() ? std::numeric_limits<double>::infinity() : isl.champion_f[0];
    r.evaluations = isl.evaluations;
    return r;
}

}  // namespace aga::planning
