// `optimize` (docs/api.md): the reference-trajectory planner of chapter 7 on a simulate spec
// without its control. Result: the Pareto front, the chosen solution's node control (which a
// simulate job accepts as it is), its simulate summary and its comparison with the GA.
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "aga/api/errors.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/planning/planner.hpp"

namespace aga::api {

namespace {

constexpr double deg = constants::deg;
const std::initializer_list<const char*> planner_keys = {"objectives",
                                                         "constraints",
                                                         "nodes",
                                                         "population",
                                                         "generations",
                                                         "neighbourhood",
                                                         "cr",
                                                         "f",
                                                         "seed",
                                                         "seeds",
                                                         "island_tasks",
                                                         "islands",
                                                         "bank_bounds_deg",
                                                         "flight_path_angle_bounds_deg",
                                                         "optimize_flight_path_angle",
                                                         "angle_of_attack",
                                                         "reversal",
                                                         "target_inclination_deg",
                                                         "selection_max_secondary_deg",
                                                         "penalty_deg",
                                                         "law",
                                                         "altitude_bounds_m",
                                                         "exit_theta_bounds_deg",
                                                         "max_altitude_error_m",
                                                         "modulate_alpha"};

struct OptimizeSpec {
    SimulateSpec sim;
    planning::PlannerSettings planner;
    // The daemon runs each island (seed) as a task any host may lease; the result is
    // the same as the islands run together.
    bool island_tasks = false;
    json normalized;
};

bool is_giant(const std::string& body) {
    return body == "Jupiter" || body == "Saturn" || body == "Uranus" || body == "Neptune";
}

// Objectives (Section 7.4; RAAN error of Section 7.9).
void read_objectives(const Reader& r, planning::PlannerSettings& p, json& n) {
    json objs = r.has("objectives") ? r.raw("objectives")
                                    : json::array({"max_atmospheric_bending", "min_inclination_error"});
    if (!objs.is_array()) r.fail("objectives", "'spec.objectives' must be a list");
    json on = json::array();
    for (std::size_t i = 0; i < objs.size(); ++i) {
        const std::string f = "spec.objectives[" + std::to_string(i) + "]";
        planning::Objective ob;
        using K = planning::Objective::Kind;
        if (objs[i].is_string()) {
            const std::string v = objs[i].get<std::string>();
            if (v == "max_atmospheric_bending")
                ob.kind = K::max_atmospheric_bending;
            else if (v == "max_velocity_bending")
                ob.kind = K::max_velocity_bending;
            else if (v == "min_inclination_error")
                ob.kind = K::min_inclination_error;
            else if (v == "min_raan_error")
                ob.kind = K::min_raan_error;
            else
                throw ValidationError(
                    f, "'" + f + "' = '" + v +
                           "' is not one of: max_atmospheric_bending, max_velocity_bending, "
                           "min_inclination_error, min_raan_error, {\"target_atmospheric_bending_deg\": x}");
            on.push_back(v);
        } else if (objs[i].is_object()) {
            const Reader orr = r.reader(objs[i], f);
            orr.allow_only({"target_atmospheric_bending_deg"});
            ob.kind = K::target_atmospheric_bending;
            const double t = orr.number("target_atmospheric_bending_deg", Range::closed(0.0, 360.0));
            ob.target_rad = t * deg;
            on.push_back({{"target_atmospheric_bending_deg", t}});
        } else {
            throw ValidationError(f, "'" + f + "' must be a name or {\"target_atmospheric_bending_deg\": x}");
        }
        p.objectives.push_back(ob);
    }
    if (p.objectives.size() < 2 || p.objectives.size() > 3)
        r.fail("objectives", "'spec.objectives' needs 2 or 3 objectives for MOEA/D, got " +
                                 std::to_string(p.objectives.size()));
    n["objectives"] = on;
}

// Constraints (Section 7.2): 15 g; 500 W/cm^2 at Mars, 6000 W/cm^2 at the giant planets.
void read_constraints(const Reader& r, planning::PlannerSettings& p, json& n, const std::string& body) {
    {
        static const json empty = json::object();
        const Reader c = r.reader(r.has("constraints") ? r.raw("constraints") : empty, "spec.constraints");
        c.allow_only({"max_g_load", "max_heat_flux_w_cm2", "min_v_inf_out_mps", "max_heat_load_j_cm2"});
        p.max_g_load = c.number("max_g_load", 15.0, Range::positive());
        const double q = c.number("max_heat_flux_w_cm2", is_giant(body) ? 6000.0 : 500.0, Range::positive());
        p.max_heat_flux_w_m2 = q * 1e4;
        n["constraints"] = {{"max_g_load", p.max_g_load}, {"max_heat_flux_w_cm2", q}};
        // Optional (bending compared at kept energy; heat load); echoed only when given.
        if (auto v = c.optional_number("min_v_inf_out_mps", Range::positive())) {
            p.min_v_inf_out_mps = *v;
            n["constraints"]["min_v_inf_out_mps"] = *v;
        }
        if (auto v = c.optional_number("max_heat_load_j_cm2", Range::positive())) {
            p.max_heat_load_j_m2 = *v * 1e4;
            n["constraints"]["max_heat_load_j_cm2"] = *v;
        }
    }
}

// MOEA/D's settings (Section 5.4.2) and the islands' seeds.
void read_search(const Reader& r, planning::PlannerSettings& p, json& n) {
    // At least 2 nodes (a profile needs two ends), in the range itself so that the schema says so.
    p.nodes = r.whole("nodes", 10.0, Range::closed(2.0, 100.0));
    p.population = r.whole("population", 100, Range::closed(4, 100000));
    p.generations = r.whole("generations", 300, Range::closed(0, 1000000));
    p.neighbourhood =
        r.whole("neighbourhood", std::max(2.0, std::round(0.2 * static_cast<double>(p.population))),
                Range::closed(2, 100000));
    if (p.population < p.neighbourhood + 1)
        r.fail(r.has("neighbourhood") ? "neighbourhood" : "population",
               "a population of " + std::to_string(p.population) + " is too small for a neighbourhood of " +
                   std::to_string(p.neighbourhood) + " (needs at least neighbourhood + 1)");
    p.cr = r.number("cr", 0.5, Range::closed(0.0, 1.0));
    p.f = r.number("f", 1.0, Range::closed(0.0, 1.0));
    p.penalty_deg = r.number("penalty_deg", 180.0, Range::positive());
    p.selection_max_secondary = r.number("selection_max_secondary_deg", 1.0, Range::non_negative());
    n["nodes"] = p.nodes;
    n["population"] = p.population;
    n["generations"] = p.generations;
    n["neighbourhood"] = p.neighbourhood;
    n["cr"] = p.cr;
    n["f"] = p.f;
    n["penalty_deg"] = p.penalty_deg;
    n["selection_max_secondary_deg"] = p.selection_max_secondary;

    // Seeds: `seeds` (list), or `seed` and `islands` (seed, seed + 1, ...).
    p.seeds.clear();
    if (r.has("seeds")) {
        const auto ss = r.numbers("seeds", 1, Range::closed(0.0, 4294967295.0));
        for (double v : ss) {
            if (v != std::floor(v)) r.fail("seeds", "'spec.seeds' must hold whole numbers");
            p.seeds.push_back(static_cast<unsigned>(v));
        }
    } else {
        const std::size_t seed = r.whole("seed", 1.0, Range::closed(0.0, 4294967295.0));
        const std::size_t islands = r.whole("islands", 1, Range::closed(1, 64));
        for (std::size_t i = 0; i < islands; ++i)
            p.seeds.push_back(static_cast<unsigned>(seed) + static_cast<unsigned>(i));
        n["seed"] = seed;
        n["islands"] = islands;
    }
    if (p.seeds.size() > 64) r.fail("seeds", "'spec.seeds' allows at most 64 islands");
    // The work bound counts the islands however they were given: checked on `islands` alone, a
    // `seeds` list would let population 100,000 x 1e6 generations through.
    check_limit(r, r.has("seeds") ? "seeds" : "islands",
                static_cast<double>(p.population) * static_cast<double>(p.generations + 1) *
                    static_cast<double>(p.seeds.size()),
                r.context().limits.max_evaluations,
                "population x (generations + 1) x islands; agad --max-evaluations");
    n["seeds"] = p.seeds;
}

// The law and the decision variables' bounds [lower, upper] (equal ends fix the variable).
void read_law_and_bounds(const Reader& r, planning::PlannerSettings& p, json& n) {
    auto pair = [&](const char* key, double lo_d, double hi_d, Range range) {
        const auto v = r.interval(key, range, false);
        return v ? std::pair{(*v)[0], (*v)[1]} : std::pair{lo_d, hi_d};
    };
    // The law: bank nodes (default), or an altitude-hold cruise (hold altitude and exit angle as
    // the decision variables; guidance::AltitudeHoldController).
    const std::string law = r.choice("law", "nodes", {"nodes", "altitude_hold"});
    n["law"] = law;
    if (law == "altitude_hold") {
        p.law = planning::PlannerSettings::Law::altitude_hold;
        if (!r.has("altitude_bounds_m"))
            r.fail("altitude_bounds_m",
                   "'spec.altitude_bounds_m' ([lowest, highest] in m) is required with "
                   "\"law\": \"altitude_hold\"");
        const auto [h0, h1] = pair("altitude_bounds_m", 0.0, 0.0, Range::positive());
        p.hold_altitude_min_m = h0;
        p.hold_altitude_max_m = h1;
        const auto [t0, t1] = pair("exit_theta_bounds_deg", 0.0, 180.0, Range::closed(0.0, 360.0));
        p.exit_theta_min_rad = t0 * deg;
        p.exit_theta_max_rad = t1 * deg;
        // The altitude-error limit of the law: one scale height of the run's atmosphere unless given.
        p.hold_max_altitude_error_m =
            r.number("max_altitude_error_m", default_scale_height(p.simulation), Range::non_negative());
        n["altitude_bounds_m"] = {h0, h1};
        n["exit_theta_bounds_deg"] = {t0, t1};
        n["max_altitude_error_m"] = p.hold_max_altitude_error_m;
        p.hold_modulate_alpha = r.boolean("modulate_alpha", false);
        n["modulate_alpha"] = p.hold_modulate_alpha;
    } else {
        for (const char* k :
             {"altitude_bounds_m", "exit_theta_bounds_deg", "max_altitude_error_m", "modulate_alpha"})
            if (r.has(k))
                r.fail(k, "'spec." + std::string(k) + "' applies to \"law\": \"altitude_hold\" only");
    }
    const auto [b0, b1] = pair("bank_bounds_deg", 0.0, 180.0, Range::closed(0.0, 180.0));
    p.bank_min_rad = b0 * deg;
    p.bank_max_rad = b1 * deg;
    n["bank_bounds_deg"] = {b0, b1};
    const double w = p.simulation.body.rotation_rate_rad_s;
    const double fpa0 = flight_parameters(p.simulation.initial_state, 0.0, w, p.simulation.body.radius_m)
                            .flight_path_angle_rad /
                        deg;
    p.optimise_flight_path_angle = r.boolean("optimize_flight_path_angle", true);
    n["optimize_flight_path_angle"] = p.optimise_flight_path_angle;
    if (p.optimise_flight_path_angle) {
        const auto [f0, f1] =
            pair("flight_path_angle_bounds_deg", fpa0 - 0.5, fpa0 + 0.5, Range::closed(-90.0, 90.0));
        p.fpa_min_rad = f0 * deg;
        p.fpa_max_rad = f1 * deg;
        n["flight_path_angle_bounds_deg"] = {f0, f1};
    }
}

// Angle of attack: at maximum L/D when the model knows it (Section 7.3), a number, or nodes;
// the reversal logic and the target inclination.
void read_alpha_and_reversal(const Reader& r, planning::PlannerSettings& p, json& n) {
    p.alpha_constant_rad = 0.0;  // an optimize spec has no control
    {
        // A waverider's maximum-L/D angle is known once the model is built: NaN until the run
        // builds it (prepare_planner).
        const AerodynamicsSettings& aero = p.simulation.vehicle.aerodynamics;
        std::optional<double> max_ld = settings_alpha_at_max_lift_to_drag_rad(aero);
        if (!max_ld && knows_max_lift_to_drag(aero)) max_ld = std::numeric_limits<double>::quiet_NaN();
        if (max_ld) p.alpha_constant_rad = *max_ld;
        json an = max_ld ? json("max_ld") : json(p.alpha_constant_rad / deg);
        if (r.has("angle_of_attack")) {
            const json& a = r.raw("angle_of_attack");
            if (a.is_number()) {
                p.alpha_constant_rad = r.number("angle_of_attack", Range::closed(-90.0, 90.0)) * deg;
                an = p.alpha_constant_rad / deg;
            } else if (a.is_string()) {
                if (a.get<std::string>() != "max_ld" || !max_ld)
                    r.fail("angle_of_attack",
                           "'spec.angle_of_attack' must be a number, \"max_ld\" (with a table or waverider "
                           "model) or {\"bounds_deg\": [lo, hi]} for angle-of-attack nodes");
            } else {
                const Reader ar = r.object("angle_of_attack");
                ar.allow_only({"bounds_deg"});
                const auto v = ar.numbers("bounds_deg", 2, Range::closed(-90.0, 90.0));
                if (v.size() != 2)
                    ar.fail("bounds_deg", "'spec.angle_of_attack.bounds_deg' must be [lower, upper]");
                if (v[0] > v[1]) ar.fail("bounds_deg", "'spec.angle_of_attack.bounds_deg' is inverted");
                p.alpha_nodes = true;
                p.alpha_min_rad = v[0] * deg;
                p.alpha_max_rad = v[1] * deg;
                an = {{"bounds_deg", v}};
            }
        }
        n["angle_of_attack"] = an;
    }
    {
        static const json empty = json::object();
        json rn;
        p.reversal =
            read_reversal(r.reader(r.has("reversal") ? r.raw("reversal") : empty, "spec.reversal"), rn);
        if (auto ti = r.optional_number("target_inclination_deg", Range::closed(0.0, 180.0))) {
            p.target_inclination_rad = *ti * deg;
            n["target_inclination_deg"] = *ti;
        }
        n["reversal"] = rn;
    }
}

OptimizeSpec read_optimize_spec(const json& spec, const ValidationContext& vc) {
    if (!spec.is_object()) throw ValidationError("spec", "'spec' must be an object");
    if (spec.contains("control"))
        throw ValidationError("spec.control",
                              "an optimize spec has no 'control': the planner makes the node profile");
    json base = json::object();
    for (auto it = spec.begin(); it != spec.end(); ++it) {
        bool planner = false;
        for (const char* k : planner_keys) planner = planner || it.key() == k;
        if (!planner) base[it.key()] = it.value();
    }
    OptimizeSpec o;
    o.sim = read_simulate_spec(base, vc, "spec", false);
    o.normalized = o.sim.normalized;
    const Reader r(spec, "spec", vc);
    planning::PlannerSettings& p = o.planner;
    p.simulation = o.sim.settings;
    json& n = o.normalized;

    read_objectives(r, p, n);
    read_constraints(r, p, n, o.sim.body_name);
    read_search(r, p, n);
    o.island_tasks = r.boolean("island_tasks", false);
    if (o.island_tasks) n["island_tasks"] = true;  // only when asked: older results keep their keys

    read_law_and_bounds(r, p, n);
    read_alpha_and_reversal(r, p, n);
    try {
        planning::check(p);
    } catch (const std::invalid_argument& e) {
        const std::string m = e.what();
        throw ValidationError("spec." + m.substr(0, m.find(':')), m);
    }
    return o;
}

// The chosen decision as a `nodes` control that a simulate job takes as it is.
json control_json(const planning::PlannerSettings& p, const planning::Decision& d, const json& alpha_norm) {
    if (d.hold) return altitude_hold_json(*d.hold);  // its reversal is planning::reversal(p)
    json bank = json::array(), theta = json::array();
    for (double b : d.profile.bank_rad) bank.push_back(b / deg);
    for (double t : d.profile.theta_rad) theta.push_back(t / deg);
    json c = {{"type", "nodes"},
              {"bank_deg", bank},
              {"theta_deg", theta},
              {"reversal", reversal_json(planning::reversal(p))}};
    if (!d.profile.alpha_rad.empty()) {
        json a = json::array();
        for (double v : d.profile.alpha_rad) a.push_back(v / deg);
        c["angle_of_attack_deg"] = a;
    } else if (alpha_norm.is_string()) {
        c["angle_of_attack_deg"] = "max_ld";
    } else {
        c["angle_of_attack_deg"] = d.profile.alpha_constant_rad / deg;
    }
    return c;
}

json evaluation_json(const planning::PlannerSettings& p, const planning::Evaluation& e) {
    const planning::Decision d = planning::decode(p, e.x);
    json bank = json::array();
    for (double b : d.profile.bank_rad) bank.push_back(b / deg);
    json dec = {{"flight_path_angle_deg", d.flight_path_angle_rad / deg}};
    if (d.hold) {
        dec["altitude_m"] = d.hold->altitude_m;
        dec["exit_theta_deg"] = d.hold->exit_theta_rad / deg;
        dec["angle_of_attack_deg"] = d.hold->alpha_rad / deg;
    } else {
        dec["bank_deg"] = bank;
    }
    if (!d.profile.alpha_rad.empty()) {
        json a = json::array();
        for (double v : d.profile.alpha_rad) a.push_back(v / deg);
        dec["angle_of_attack_deg"] = a;
    }
    json obj = json::object();
    for (std::size_t i = 0; i < p.objectives.size(); ++i) {
        // Report bending angles as the positive angles they are.
        const bool neg = p.objectives[i].kind == planning::Objective::Kind::max_atmospheric_bending ||
                         p.objectives[i].kind == planning::Objective::Kind::max_velocity_bending;
        obj[p.objectives[i].name()] = neg ? -e.objectives[i] : e.objectives[i];
    }
    const PassSummary& s = e.summary;
    return {{"decision", dec},
            {"x", e.x},
            {"objectives", obj},
            {"fitness", e.fitness},
            {"feasible", e.feasible},
            {"penalty", e.penalty},
            {"island", e.island},
            {"constraints",
             {{"max_g_load", s.max_g_load},
              {"max_heat_flux_w_cm2", s.max_heat_flux_w_m2 * 1e-4},
              {"eccentricity_out", finite_or_null(s.conic_out.eccentricity)},
              {"exit_reason", exit_reason_name(s.exit_reason)}}}};
}

// The planner's models, built when the search runs, and what only they give: a waverider's
// maximum-L/D angle when the spec flies at it (NaN as read).
void prepare_planner(OptimizeSpec& o, const JobContext& ctx) {
    planning::PlannerSettings& p = o.planner;
    p.models = build_pass_models(o.sim, ctx.build_progress());
    if (std::isnan(p.alpha_constant_rad))
        p.alpha_constant_rad = p.models.aerodynamics->alpha_at_max_lift_to_drag_rad().value_or(0.0);
}

// The result of an optimize from the planner's result: the chosen solution flown with its
// trajectory and against the GA, the Pareto front and the islands. The run and the aggregate of
// the island tasks both end here.
JobOutput optimize_output(const OptimizeSpec& o, const planning::PlannerResult& pr, const JobContext& ctx) {
    const planning::PlannerSettings& p = o.planner;
    // The chosen solution as a simulate spec, flown with its trajectory, and against the GA.
    const planning::Decision d = planning::decode(p, pr.chosen.x);
    const json control = control_json(p, d, o.normalized.at("angle_of_attack"));
    json sim_spec = o.sim.normalized;
    sim_spec["control"] = control;
    if (sim_spec["initial_state"].contains("flight_path_angle_deg"))
        sim_spec["initial_state"]["flight_path_angle_deg"] = d.flight_path_angle_rad / deg;
    SimulateSpec read = read_simulate_spec(sim_spec, ctx.validation());
    read.settings.initial_state = planning::initial_state(p, d.flight_path_angle_rad);
    PreparedPass chosen_pass = prepare_pass(read, ctx);
    const SimulationResult ra = fly_pass(chosen_pass, ctx);
    const SimulateSpec& chosen = chosen_pass.spec;
    PreparedPass ga = without_atmosphere(chosen_pass);
    ga.spec.settings.record_trajectory = chosen.settings.record_trajectory;  // served as ?pass=ga
    const SimulationResult rg = fly_pass(ga, ctx);

    json summary = summary_json(ra.summary, o.sim.body_name);
    summary["feasible"] = pr.chosen.feasible;
    summary["evaluations"] = pr.evaluations;
    summary["wall_s"] = pr.wall_s;
    summary["generations"] = pr.generations_done;
    summary["islands"] = p.seeds.size();
    summary["pareto_size"] = pr.pareto.size();
    summary["flight_path_angle_deg"] = d.flight_path_angle_rad / deg;
    summary["evaluations_per_s"] = pr.wall_s > 0 ? pr.evaluations / pr.wall_s : 0.0;
    json pareto = json::array();
    for (const auto& e : pr.pareto) pareto.push_back(evaluation_json(p, e));
    json islands = json::array();
    for (const auto& i : pr.islands) {
        json isl = {{"seed", i.seed}, {"evaluations", i.evaluations}, {"feasible", i.feasible}};
        if (i.feasible) {
            json ob = json::object();
            for (std::size_t k = 0; k < p.objectives.size(); ++k) {
                const bool neg = p.objectives[k].kind == planning::Objective::Kind::max_atmospheric_bending ||
                                 p.objectives[k].kind == planning::Objective::Kind::max_velocity_bending;
                ob[p.objectives[k].name()] = neg ? -i.best_objectives[k] : i.best_objectives[k];
            }
            isl["best_objectives"] = ob;
        }
        islands.push_back(isl);
    }
    const json sg = summary_json(rg.summary, o.sim.body_name);
    JobOutput out;
    out.result = {{"summary", summary},
                  {"control", control},
                  {"chosen", evaluation_json(p, pr.chosen)},
                  {"simulate_spec", chosen.normalized},
                  {"compare", {{"ga", sg}, {"aga", summary_json(ra.summary, o.sim.body_name)}}},
                  {"pareto", pareto},
                  {"islands", islands},
                  {"spec", o.normalized},
                  {"trajectory", trajectory_info(chosen, {"ga", "aga"})}};
    out.result["summary"]["outcome"] = {{"ga", sg["outcome"]}, {"aga", summary["outcome"]}};
    std::vector<Warning> w = outcome_warnings(ra.summary, chosen, "AGA");
    for (auto& x : outcome_warnings(rg.summary, ga.spec, "GA")) w.push_back(std::move(x));
    out.result["warnings"] = warnings_json(w);
    // The chosen solution against the constraints the spec set.
    const json& cons = o.normalized.at("constraints");
    const json& sm = out.result["summary"];
    out.result["headline"] = json::array(
        {headline_item("feasible", "chosen solution",
                       sm.value("feasible", false) ? "feasible" : "infeasible"),
         headline_item("velocity_bending_deg", "velocity bending", sm["velocity_bending_deg"], "deg"),
         headline_item("atmospheric_bending_deg", "atmospheric bending", sm["atmospheric_bending_deg"],
                       "deg"),
         headline_item("v_inf_out_mps", "V-infinity out", sm["v_inf_out_mps"], "m/s"),
         headline_item("max_g_load", "peak load", sm["max_g_load"], "g0", cons.value("max_g_load", json())),
         headline_item("max_heat_flux_w_cm2", "peak heat flux", sm["max_heat_flux_w_cm2"], "W/cm^2",
                       cons.value("max_heat_flux_w_cm2", json())),
         headline_item("pareto_size", "Pareto front", sm["pareto_size"], "solutions"),
         headline_item("evaluations", "evaluations", sm["evaluations"])});
    out.trajectory = trajectory_table(ra.samples);
    out.ga_trajectory = trajectory_table(rg.samples);
    return out;
}

// ---- islands as tasks ----
// An island's outcome as a task stores it. Numbers that may be infinite or NaN are written as
// strings, so the document round-trips exactly (JSON has no such numbers). Of the pass summary
// only what the result reports of a solution is kept (evaluation_json's constraints).
json number_json(double v) {
    if (std::isfinite(v)) return v;
    return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
}
double number_from(const json& v) {
    if (v.is_number()) return v.get<double>();
    const std::string s = v.get<std::string>();
    return s == "nan" ? std::nan("") : s == "inf" ? HUGE_VAL : -HUGE_VAL;
}
json numbers_json(const std::vector<double>& v) {
    json a = json::array();
    for (double x : v) a.push_back(number_json(x));
    return a;
}
std::vector<double> numbers_from(const json& a) {
    std::vector<double> v;
    for (const auto& x : a) v.push_back(number_from(x));
    return v;
}

json island_json(const planning::IslandOutcome& isl) {
    json pop = json::array();
    for (const auto& e : isl.evaluations)
        pop.push_back({{"x", numbers_json(e.x)},
                       {"objectives", numbers_json(e.objectives)},
                       {"fitness", numbers_json(e.fitness)},
                       {"penalty", number_json(e.penalty)},
                       {"feasible", e.feasible},
                       {"island", e.island},
                       {"max_g_load", number_json(e.summary.max_g_load)},
                       {"max_heat_flux_w_m2", number_json(e.summary.max_heat_flux_w_m2)},
                       {"eccentricity_out", number_json(e.summary.conic_out.eccentricity)},
                       {"exit_reason", static_cast<int>(e.summary.exit_reason)}});
    return {{"seed", isl.report.seed},
            {"evaluations", isl.report.evaluations},
            {"feasible", isl.report.feasible},
            {"best_objectives", numbers_json(isl.report.best_objectives)},
            {"generations_done", isl.generations_done},
            {"population", pop}};
}

planning::IslandOutcome island_from_json(const json& j) {
    planning::IslandOutcome isl;
    isl.report.seed = j.at("seed").get<unsigned>();
    isl.report.evaluations = j.at("evaluations").get<long>();
    isl.report.feasible = j.at("feasible").get<bool>();
    isl.report.best_objectives = numbers_from(j.at("best_objectives"));
    isl.generations_done = j.at("generations_done").get<std::size_t>();
    for (const auto& e : j.at("population")) {
        planning::Evaluation ev;
        ev.x = numbers_from(e.at("x"));
        ev.objectives = numbers_from(e.at("objectives"));
        ev.fitness = numbers_from(e.at("fitness"));
        ev.penalty = number_from(e.at("penalty"));
        ev.feasible = e.at("feasible").get<bool>();
        ev.island = e.at("island").get<std::size_t>();
        ev.summary.max_g_load = number_from(e.at("max_g_load"));
        ev.summary.max_heat_flux_w_m2 = number_from(e.at("max_heat_flux_w_m2"));
        ev.summary.conic_out.eccentricity = number_from(e.at("eccentricity_out"));
        ev.summary.exit_reason = static_cast<ExitReason>(e.at("exit_reason").get<int>());
        isl.evaluations.push_back(std::move(ev));
    }
    return isl;
}

// Every fitness evaluation is one pass: population x (generations + 1) per island, and the
// reference pass.
double optimize_passes(const planning::PlannerSettings& p, std::size_t islands) {
    return static_cast<double>(p.population) * static_cast<double>(p.generations + 1) *
               static_cast<double>(islands) +
           1.0;
}

struct IslandSpec {
    OptimizeSpec o;
    std::size_t island = 0;
};

IslandSpec read_island_spec(const json& spec, const ValidationContext& vc) {
    const Reader r(spec, "spec", vc);
    r.allow_only({"optimize", "island"});
    IslandSpec i;
    try {
        i.o = read_optimize_spec(r.raw("optimize"), vc);
    } catch (const ValidationError& e) {
        throw ValidationError("spec.optimize" + e.field().substr(std::min<std::size_t>(4, e.field().size())),
                              e.what());
    }
    (void)r.raw("island");  // required
    i.island = r.whole("island", 0.0, Range::closed(0.0, static_cast<double>(i.o.planner.seeds.size() - 1)));
    return i;
}

}  // namespace

JobType make_optimize_job() {
    JobDef<OptimizeSpec> t;
    t.passes = [](const OptimizeSpec& o) { return optimize_passes(o.planner, o.planner.seeds.size()); };
    t.name = "optimize";
    t.description =
        "reference-trajectory planning (node control, MOEA/D on pagmo2 islands) for a simulate spec without "
        "control";
    t.read = read_optimize_spec;
    t.normalised = [](const OptimizeSpec& o) { return o.normalized; };
    t.warnings = [](const OptimizeSpec& o) { return entry_warnings(o.sim, true); };
    t.run = [](const OptimizeSpec& spec, const JobContext& ctx) {
        OptimizeSpec o = spec;
        planning::PlannerSettings& p = o.planner;
        ctx.report(0.0);
        prepare_planner(o, ctx);
        p.progress = [&](double f) { ctx.report(0.95 * f); };
        p.on_generation = [&](std::size_t g, std::size_t evaluations, double best) {
            ctx.report_detail({{"generation", g},
                               {"generations", p.generations},
                               {"evaluations", evaluations},
                               {"best", finite_or_null(best)}});
        };
        p.cancelled = ctx.cancelled;
        const planning::PlannerResult pr = planning::plan(p);
        if (pr.cancelled) throw Cancelled();
        JobOutput out = optimize_output(o, pr, ctx);
        ctx.report(1.0);
        return out;
    };
    // With island_tasks, one optimize_island task per seed; the aggregate joins the
    // islands' final populations as plan() does and flies the chosen solution.
    t.tasks = [](const OptimizeSpec& o, const ValidationContext&) {
        std::vector<json> tasks;
        if (!o.island_tasks) return tasks;
        for (std::size_t k = 0; k < o.planner.seeds.size(); ++k)
            tasks.push_back(
                {{"type", "optimize_island"}, {"spec", {{"optimize", o.normalized}, {"island", k}}}});
        return tasks;
    };
    t.aggregate = [](const OptimizeSpec& o, const std::vector<TaskResult>& results, const JobContext& ctx) {
        if (results.size() != o.planner.seeds.size())
            throw std::logic_error("optimize: " + std::to_string(results.size()) + " island outcomes for " +
                                   std::to_string(o.planner.seeds.size()) + " seeds");
        std::vector<planning::IslandOutcome> islands;
        double wall_s = 0.0;
        for (const auto& r : results) {
            if (!r.succeeded) throw_task_failure(r);
            islands.push_back(island_from_json(r.result));
            wall_s += r.result.value("wall_s", 0.0);
        }
        OptimizeSpec prepared = o;
        prepare_planner(prepared, ctx);
        planning::PlannerResult pr = planning::combine_islands(prepared.planner, islands);
        pr.wall_s = wall_s;  // the islands' own run times added (they ran in parallel)
        return optimize_output(o, pr, ctx);
    };
    return erase_job(std::move(t));
}

// One island of an optimize spec (a task of an optimize with island_tasks): its final
// population, evaluated.
JobType make_optimize_island_job() {
    JobDef<IslandSpec> t;
    t.passes = [](const IslandSpec& i) { return optimize_passes(i.o.planner, 1); };
    t.name = "optimize_island";
    t.description = "island (seed index) k of an optimize spec (the task of an optimize with island_tasks)";
    t.read = read_island_spec;
    t.normalised = [](const IslandSpec& i) {
        return json{{"optimize", i.o.normalized}, {"island", i.island}};
    };
    t.run = [](const IslandSpec& spec, const JobContext& ctx) {
        const auto t0 = std::chrono::steady_clock::now();
        IslandSpec i = spec;
        ctx.report(0.0);
        prepare_planner(i.o, ctx);
        i.o.planner.progress = [&](double f) { ctx.report(f); };
        i.o.planner.cancelled = ctx.cancelled;
        const planning::IslandOutcome isl = planning::evolve_island(i.o.planner, i.island);
        if (isl.cancelled) throw Cancelled();
        JobOutput out;
        out.result = island_json(isl);
        out.result["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ctx.report(1.0);
        return out;
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
