// The patch job's embedded optimisation: the bank profile (or altitude hold) of the AGA pass, and
// optionally the entry flight-path angle and a constant angle of attack, for a heliocentric
// objective (docs/patch.md, "Optimisation").
#include <algorithm>
#include <atomic>
#include <memory>

#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/planning/planner.hpp"
#include "patch_run.hpp"

namespace aga::api::patch_job {

namespace {

constexpr double deg = constants::deg;
const std::string fpa_field = "spec.optimize.flight_path_angle_bounds_deg";

// The decision vector's layout: x = [γ (if optimised)] [α (if optimised)] then the law's
// variables: bank nodes (deg), or the hold altitude (m) and the exit bending angle (deg).
struct Layout {
    std::size_t alpha_index = 0, first_law = 0, n_law = 0;
    bool alpha_variable = false;
    Layout() = default;
    explicit Layout(const OptimizeSettings& op)
        : alpha_index(op.fpa_bounds_rad ? 1 : 0),
          first_law(alpha_index + (op.alpha_bounds_rad && !op.modulate_alpha ? 1 : 0)),
          n_law(op.altitude_hold ? 2 : op.nodes),
          alpha_variable(op.alpha_bounds_rad && !op.modulate_alpha) {}
};

// The control a decision vector stands for.
ControlSpec control_of(const std::vector<double>& x, const OptimizeSettings& op, const Layout& L,
                       const SimulateSpec& base, double alpha) {
    const double alpha_rad = L.alpha_variable ? x[L.alpha_index] * deg : alpha;
    if (op.altitude_hold) {
        guidance::AltitudeHoldSettings h;
        h.altitude_m = x[L.first_law];
        h.exit_theta_rad = x[L.first_law + 1] * deg;
        h.alpha_rad = alpha_rad;
        h.reversal = op.reversal;
        h.max_altitude_error_m = default_scale_height(base.settings);
        if (op.modulate_alpha) {
            h.modulate_alpha = true;
            h.alpha_min_rad = (*op.alpha_bounds_rad)[0];
            h.alpha_max_rad = (*op.alpha_bounds_rad)[1];
        }
        return h;
    }
    guidance::NodeLawSettings n;
    n.reversal = op.reversal;
    n.profile.theta_rad = guidance::NodeProfile::default_theta_rad(op.nodes);
    for (double& t : n.profile.theta_rad) t *= op.theta_span_rad / constants::pi;
    for (std::size_t k = L.first_law; k < x.size(); ++k) n.profile.bank_rad.push_back(x[k] * deg);
    n.profile.alpha_constant_rad = alpha_rad;
    return n;
}

// The objective of a pass that leaves (smaller is better) and its penalty scale.
std::pair<double, double> objective_value(const OptimizeSettings& op, const PassSummary& ps, const Vec3& v,
                                          const State& pl_ca, double mu_sun) {
    const Conic& c = ps.conic_out;
    switch (op.objective) {
        case Objective::min_heliocentric_speed:
            return {v.norm(), 1e4};
        case Objective::max_heliocentric_speed:
            return {-v.norm(), 1e4};
        case Objective::max_velocity_bending:
            return {-ps.velocity_bending_rad / deg, 180.0};
        case Objective::max_inclination_change:
            return {-std::abs(c.inclination_rad - ps.conic_in.inclination_rad) / deg, 180.0};
        case Objective::target_heliocentric_inclination:
            break;
    }
    State h;
    h << pl_ca.head<3>(), v;
    return {std::abs(patch::elements_from_state(patch::rotate_state(patch::ecliptic_from_j2000(), h), mu_sun)
                         .inclination_rad -
                     op.target_inclination_rad) /
                deg,
            180.0};
}

// The bounds of the decision vector.
void bounds_of(const OptimizeSettings& op, const Layout& L, std::vector<double>& lo,
               std::vector<double>& hi) {
    lo.assign(L.first_law + L.n_law, 0.0);
    hi.assign(L.first_law + L.n_law, 180.0);
    if (op.altitude_hold) {
        lo[L.first_law] = op.altitude_bounds_m[0];
        hi[L.first_law] = op.altitude_bounds_m[1];
        lo[L.first_law + 1] = op.exit_theta_bounds_rad[0] / deg;
        hi[L.first_law + 1] = op.exit_theta_bounds_rad[1] / deg;
    }
    if (op.fpa_bounds_rad) {
        lo[0] = (*op.fpa_bounds_rad)[0] / deg;
        hi[0] = (*op.fpa_bounds_rad)[1] / deg;
    }
    if (L.alpha_variable) {
        lo[L.alpha_index] = (*op.alpha_bounds_rad)[0] / deg;
        hi[L.alpha_index] = (*op.alpha_bounds_rad)[1] / deg;
    }
}

// The angle of attack: the spec's, else the vehicle model's (the waverider's "angle_of_attack",
// or its maximum L/D), else 0.
double default_alpha(const OptimizeSettings& op, const json& spec, const PassModels& models) {
    if (op.alpha_rad) return *op.alpha_rad;
    if (spec["vehicle"]["aerodynamics"].contains("angle_of_attack") &&
        spec["vehicle"]["aerodynamics"]["angle_of_attack"].is_number())
        return spec["vehicle"]["aerodynamics"]["angle_of_attack"].get<double>() * deg;
    if (auto m = models.aerodynamics->alpha_at_max_lift_to_drag_rad()) return *m;
    return 0.0;
}

json control_json(const ControlSpec& cs, const OptimizeSettings& op) {
    if (op.altitude_hold) return altitude_hold_json(std::get<guidance::AltitudeHoldSettings>(cs));
    const guidance::NodeProfile& nodes = std::get<guidance::NodeLawSettings>(cs).profile;
    json theta = json::array(), bank = json::array();
    for (double t : nodes.theta_rad) theta.push_back(t / deg);
    for (double b : nodes.bank_rad) bank.push_back(b / deg);
    return {{"type", "nodes"},
            {"bank_deg", bank},
            {"theta_deg", theta},
            {"angle_of_attack_deg", nodes.alpha_constant_rad / deg},
            {"reversal", reversal_json(op.reversal)}};
}

}  // namespace

namespace {

// The patch job's problem (a plain struct as pagmo's UDPs): one objective, the heliocentric one
// of the outgoing asymptote patched at the planet at closest approach, plus the penalty. Every
// island evolves its own copy; what the copies share is read only, or atomic.
struct PassProblem {
    const PatchRun* run = nullptr;
    const patch::LegTargeting* targeting = nullptr;
    const patch::LegEntry* entry = nullptr;  // the nominal entry (the candidates' when γ is fixed)
    const OptimizeSettings* op = nullptr;
    const SimulateSpec* base = nullptr;
    SimulationSettings sim;  // the nominal entry's pass, without trajectory
    PassModels models;       // its models
    Mat3 c0_to_j2000;        // the nominal entry's frame to J2000
    State pl_ca;             // the planet at closest approach, heliocentric
    Layout layout;
    double alpha = 0.0, mu_sun = 0.0;
    planning::PassLimits limits;  // the g and heat-flux limits (no heat-load or V-inf limit)
    std::shared_ptr<std::atomic<bool>> stop;
    std::shared_ptr<std::atomic<long>> evals;
    std::vector<double> lo, hi;

    std::vector<double> fitness(const std::vector<double>& x) const { return {value(x)}; }
    std::pair<std::vector<double>, std::vector<double>> get_bounds() const { return {lo, hi}; }
    std::vector<double>::size_type get_nobj() const { return 1u; }

    double value(const std::vector<double>& x) const {
        if (stop->load()) return 1e12;
        ++*evals;
        Mat3 to_j2000_c = c0_to_j2000;
        SimulationSettings s = sim;
        patch::LegEntry en = *entry;
        if (op->fpa_bounds_rad) {
            try {
                en = targeting->entry(x[0] * deg, fpa_field);
                // The candidate's own frame (frozen at its entry epoch), as the final pass has.
                const Mat3 c = run->body.equator_from_j2000(en.epoch_tdb_s);
                s.initial_state = patch::rotate_state(c, en.j2000);
                to_j2000_c = c.transpose();
            } catch (const patch::LegError&) {
                return 1e9;  // not reachable (cannot happen inside checked bounds; kept safe)
            }
        }
        const auto controller = make_controller(control_of(x, *op, layout, *base, alpha), s, models);
        PassSummary ps = simulate(s, models, *controller).summary;
        // The step size collapsed: the worst outcome, as the planner scores it (an empty summary).
        const bool failed = ps.exit_reason == ExitReason::step_size_collapsed;
        if (failed) ps = PassSummary{};
        // The planner's graded penalty (Sections 7.7-7.8, planning::constraint_violation): the
        // relative excess of the g and heat-flux limits, and for a pass that does not leave
        // 1 + (1 - e) more, 1 more again when it failed. A pass that does not leave has no
        // asymptote to score, so it scores 1e6 x (1 + penalty): worse than any that leaves, and
        // the closer to leaving (e -> 1) the better.
        const double pen = planning::constraint_violation(ps, limits, failed);
        if (!planning::leaves(ps, failed)) return 1e6 * (1.0 + pen);
        // V-infinity at infinity, as the result is patched (the osculating V_inf+ at the
        // exit differs from it by the J2 potential there: 22 % of V_inf+^2 for Ulysses' AGA).
        const Conic& c = ps.conic_out;
        const double v_inf = patch::patched_v_inf_out_mps(targeting->approach(), en, ps);
        const Vec3 v = pl_ca.tail<3>() + to_j2000_c * (v_inf * outgoing_asymptote(c));
        const auto [f, scale] = objective_value(*op, ps, v, pl_ca, mu_sun);
        return f + scale * pen;
    }
};

}  // namespace

Optimised optimise_pass(PatchRun& run, const patch::LegTargeting& targeting, const patch::LegEntry& entry,
                        const IslandChoice& choice) {
    // Decision variables: [the entry flight-path angle relative to the rotating atmosphere,
    // when `flight_path_angle_bounds_deg` is given: each candidate is targeted again with the
    // same V-infinity and B-plane angle] + the law's variables (bank magnitudes at nodes equally
    // spaced in the atmospheric bending angle, Section 7.1; the seed optimises both, Section 7.4).
    // Objective from the outgoing asymptote patched at the planet at closest approach; the graded
    // penalty of the planner (Sections 7.7-7.8) for the g and heat-flux limits and for passes
    // that do not leave.
    const OptimizeSettings& op = *run.p.optimize;
    const JobContext& ctx = run.ctx;
    const SimulateSpec base = run.pass_spec(entry);
    PassProblem prob;
    prob.run = &run;
    prob.targeting = &targeting;
    prob.entry = &entry;
    prob.op = &op;
    prob.base = &base;
    // A candidate with its own entry angle is flown in its own frame (frozen at its entry
    // epoch, as the final pass is); only a Sun perturbation, when on, keeps the nominal entry
    // epoch's position table (the entry epochs differ by seconds). The chosen pass is flown
    // again from a spec read for its own entry, so the reported result is exact.
    prob.c0_to_j2000 = run.body.equator_from_j2000(entry.epoch_tdb_s).transpose();
    prob.pl_ca =
        run.body.heliocentric_state(targeting.approach().closest_approach_tdb_s, "spec.arrival.epoch");
    prob.sim = base.settings;
    prob.sim.record_trajectory = false;
    prob.sim.cancelled = nullptr;
    prob.models = run.models();
    prob.layout = Layout(op);
    prob.alpha = default_alpha(op, run.spec, prob.models);
    prob.mu_sun = builtin_body("Sun")->mu_m3_s2;
    prob.limits.max_g_load = op.max_g_load;
    prob.limits.max_heat_flux_w_m2 = op.max_heat_flux_w_m2;
    prob.stop = std::make_shared<std::atomic<bool>>(false);
    prob.evals = std::make_shared<std::atomic<long>>(0);
    bounds_of(op, prob.layout, prob.lo, prob.hi);
    const auto stop = prob.stop;
    const auto evals = prob.evals;
    const Layout L = prob.layout;
    const double alpha = prob.alpha;
    const double total = static_cast<double>(op.islands * op.population * (op.generations + 1));

    // Islands (planning::run_islands): independent SADE runs with seeds seed, seed+1, ...; the
    // best champion wins (ties: the lowest seed), so the answer does not depend on the thread
    // count. The job's callbacks from this thread only.
    planning::IslandsSettings is;
    planning::Sade sade;
    sade.generations = static_cast<unsigned>(op.generations);
    is.algorithm = sade;
    is.population = op.population;
    is.poll = [&] {
        if (!stop->load() && ctx.cancelled && ctx.cancelled()) *stop = true;
        if (choice.only) return;
        ctx.report(0.1 + 0.8 * std::min(1.0, static_cast<double>(evals->load()) / total));
        ctx.report_detail({{"phase", "optimisation"},
                           {"evaluations", static_cast<long>(evals->load())},
                           {"evaluations_total", static_cast<long>(total)},
                           {"islands", op.islands}});
    };
    std::vector<planning::ScalarResult> results;
    if (choice.only) {
        // One island as a task: its SADE run alone, as the islands together would run it.
        const std::size_t k = *choice.only;
        is.seeds = {op.seed + static_cast<unsigned>(k)};
        const planning::ScalarResult r =
            planning::scalar_result(planning::run_islands(planning::problem_of(prob), is).islands.front());
        if (*stop) throw Cancelled();
        Optimised o{entry, {}, json()};
        o.document = {{"x", r.x}, {"f", r.f}, {"evaluations", r.evaluations}, {"seed", op.seed + k}};
        return o;
    }
    long given_evaluations = 0;
    if (choice.given) {
        if (choice.given->size() != op.islands)
            throw std::logic_error("patch: " + std::to_string(choice.given->size()) +
                                   " island outcomes for " + std::to_string(op.islands) + " islands");
        results = *choice.given;
        // An island's evaluations are its objective calls (one per fitness evaluation).
        for (const auto& r : results) given_evaluations += r.evaluations;
    } else {
        for (std::size_t k = 0; k < op.islands; ++k) is.seeds.push_back(op.seed + static_cast<unsigned>(k));
        const planning::IslandsResult ir = planning::run_islands(planning::problem_of(prob), is);
        if (*stop) throw Cancelled();
        for (const auto& isl : ir.islands) results.push_back(planning::scalar_result(isl));
    }
    std::size_t best_k = 0;
    for (std::size_t k = 1; k < results.size(); ++k)
        if (results[k].f < results[best_k].f) best_k = k;
    const planning::ScalarResult& best = results[best_k];
    Optimised o{entry, control_of(best.x, op, L, base, alpha), json()};
    json islands = json::array();
    for (std::size_t k = 0; k < results.size(); ++k)
        islands.push_back({{"seed", op.seed + k}, {"objective_value", results[k].f}});
    o.document = {{"objective", objective_name(op.objective)},
                  {"objective_value", best.f},
                  {"evaluations", choice.given ? given_evaluations : evals->load()},
                  {"islands", islands},
                  {"seed", op.seed + best_k},
                  {"control", control_json(o.control, op)}};
    if (op.fpa_bounds_rad) {
        o.entry = targeting.entry(best.x[0] * deg, fpa_field);
        o.document["flight_path_angle_deg"] = best.x[0];
        // The same entry as a targeting block a later patch job can use as it is.
        const patch::Approach& ap = targeting.approach();
        o.document["targeting"] = {{"interface_altitude_m", targeting.interface_altitude_m()},
                                   {"v_inf_mps", ap.v_inf_mps.norm()},
                                   {"b_plane_angle_deg", ap.b_plane_angle_rad / deg},
                                   {"flight_path_angle_deg", best.x[0]},
                                   {"velocity_frame", "rotating"}};
    }
    return o;
}

}  // namespace aga::api::patch_job
