// `simulate` and `compare` (docs/api.md): one pass, and the same arrival with and without the
// atmosphere (the seed's GA and AGA columns of Tables 7.2 and 8.x).
#include <cmath>
#include <numbers>

#include "aga/api/errors.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"

namespace aga::api {

namespace {

double pct(double aga, double ga) {
    return (std::isfinite(aga) && std::isfinite(ga) && ga != 0.0) ? 100.0 * (aga - ga) / ga : NAN;
}

}  // namespace

PreparedPass prepare_pass(const SimulateSpec& spec, const JobContext& ctx) {
    return prepare_pass(spec, ctx.validation(), ctx.build_progress());
}

SimulationResult fly_pass(PreparedPass& pass, const JobContext& ctx) {
    SimulateSpec& spec = pass.spec;
    spec.settings.cancelled = ctx.cancelled;
    std::unique_ptr<Controller> controller;
    try {
        controller = make_controller(spec.control, spec.settings, pass.models);
    } catch (const guidance::DragReferenceError& e) {
        throw RunError(e.what());
    }
    SimulationResult r = simulate(spec.settings, pass.models, *controller);
    if (r.summary.exit_reason == ExitReason::cancelled) throw Cancelled();
    if (r.summary.exit_reason == ExitReason::step_size_collapsed) throw RunError(r.message);
    return r;
}

PreparedPass without_atmosphere(const PreparedPass& pass) {
    PreparedPass ga = pass;
    AtmosphereSettings none;
    none.model = AtmosphereSettings::Model::none;
    none.gas = pass.models.atmosphere->gas();
    ga.spec.settings.atmosphere = none;
    ga.models.atmosphere = build_atmosphere(none);
    ga.spec.settings.record_trajectory = false;
    return ga;
}

namespace {
SimulateSpec read_pass(const json& spec, const ValidationContext& vc) { return read_simulate_spec(spec, vc); }
json normalised_pass(const SimulateSpec& s) { return s.normalized; }
}  // namespace

JobType make_simulate_job() {
    JobDef<SimulateSpec> t;
    t.name = "simulate";
    t.description = "one atmospheric pass with gravity, J2, third bodies, aerodynamics and heating";
    t.read = read_pass;
    t.normalised = normalised_pass;
    t.warnings = [](const SimulateSpec& s) { return entry_warnings(s, false); };
    t.run = [](const SimulateSpec& spec, const JobContext& ctx) {
        ctx.report(0.0);
        PreparedPass p = prepare_pass(spec, ctx);
        const SimulateSpec& s = p.spec;
        const SimulationResult r = fly_pass(p, ctx);
        JobOutput out;
        out.result = {{"summary", summary_json(r.summary, s.body_name)},
                      {"spec", s.normalized},
                      {"trajectory", trajectory_info(s, {"aga"})},
                      {"warnings", warnings_json(outcome_warnings(r.summary, s, ""))}};
        const json& sm = out.result["summary"];
        out.result["headline"] = json::array(
            {headline_item("outcome", "outcome", sm["outcome"]),
             headline_item("velocity_bending_deg", "velocity bending", sm["velocity_bending_deg"], "deg"),
             headline_item("v_inf_in_mps", "V-infinity in", sm["v_inf_in_mps"], "m/s"),
             headline_item("v_inf_out_mps", "V-infinity out", sm["v_inf_out_mps"], "m/s"),
             headline_item("max_g_load", "peak load", sm["max_g_load"], "g0"),
             headline_item("max_heat_flux_w_cm2", "peak heat flux", sm["max_heat_flux_w_cm2"], "W/cm^2"),
             headline_item("heat_load_j_cm2", "heat load", sm["heat_load_j_cm2"], "J/cm^2")});
        if (!s.ephemeris_source.empty()) out.result["summary"]["ephemeris"] = s.ephemeris_source;
        out.trajectory = trajectory_table(r.samples);
        ctx.report(1.0);
        return out;
    };
    return erase_job(std::move(t));
}

JobType make_compare_job() {
    JobDef<SimulateSpec> t;
    t.name = "compare";
    t.description = "the gravity assist (atmosphere off) against the aerogravity assist for the same arrival";
    t.read = read_pass;
    t.normalised = normalised_pass;
    t.warnings = [](const SimulateSpec& s) { return entry_warnings(s, true); };
    t.passes = [](const SimulateSpec&) { return 2.0; };  // the GA pass and the AGA pass
    t.run = [](const SimulateSpec& spec, const JobContext& ctx) {
        ctx.report(0.0);
        PreparedPass aga_pass = prepare_pass(spec, ctx);
        PreparedPass ga_pass = without_atmosphere(aga_pass);
        const SimulateSpec& aga = aga_pass.spec;
        const SimulateSpec& ga = ga_pass.spec;
        ga_pass.spec.settings.record_trajectory = aga.settings.record_trajectory;  // served as ?pass=ga
        const SimulationResult rg = fly_pass(ga_pass, ctx);
        ctx.report(0.5);
        const SimulationResult ra = fly_pass(aga_pass, ctx);
        const json sg = summary_json(rg.summary, ga.body_name);
        const json sa = summary_json(ra.summary, aga.body_name);
        // A change between the passes' outgoing asymptotes needs both (summary_json: null otherwise).
        const auto left = [](const PassSummary& p) {
            const std::string o = pass_outcome(p);
            return o != "impact" && o != "captured";
        };
        const bool both_left = left(rg.summary) && left(ra.summary);
        auto d = [both_left](const PassSummary& p) {
            return both_left ? p.velocity_bending_rad * 180.0 / std::numbers::pi : NAN;
        };
        auto v_out = [both_left](const PassSummary& p) { return both_left ? p.conic_out.v_inf_mps : NAN; };
        json summary = {
            {"outcome", {{"ga", sg["outcome"]}, {"aga", sa["outcome"]}}},
            {"body", aga.body_name},
            {"exit_reason", sa["exit_reason"]},
            {"velocity_bending_ga_deg", sg["velocity_bending_deg"]},
            {"velocity_bending_aga_deg", sa["velocity_bending_deg"]},
            {"velocity_bending_change_pct", finite_or_null(pct(d(ra.summary), d(rg.summary)))},
            {"v_inf_in_mps", sa["v_inf_in_mps"]},
            {"v_inf_out_ga_mps", sg["v_inf_out_mps"]},
            {"v_inf_out_aga_mps", sa["v_inf_out_mps"]},
            {"v_inf_in_at_infinity_mps", sa["v_inf_in_at_infinity_mps"]},
            {"v_inf_out_ga_at_infinity_mps", sg["v_inf_out_at_infinity_mps"]},
            {"v_inf_out_aga_at_infinity_mps", sa["v_inf_out_at_infinity_mps"]},
            {"v_inf_out_change_pct", finite_or_null(pct(v_out(ra.summary), v_out(rg.summary)))},
            {"inclination_out_ga_deg", sg["inclination_out_deg"]},
            {"inclination_out_aga_deg", sa["inclination_out_deg"]},
            {"max_g_load", sa["max_g_load"]},
            {"max_heat_flux_w_cm2", sa["max_heat_flux_w_cm2"]},
        };
        if (!aga.ephemeris_source.empty()) summary["ephemeris"] = aga.ephemeris_source;
        JobOutput out;
        out.result = {{"summary", summary},
                      {"ga", sg},
                      {"aga", sa},
                      {"spec", aga.normalized},
                      {"trajectory", trajectory_info(aga, {"ga", "aga"})}};
        std::vector<Warning> w = outcome_warnings(ra.summary, aga, "AGA");
        for (auto& x : outcome_warnings(rg.summary, ga, "GA")) w.push_back(std::move(x));
        out.result["warnings"] = warnings_json(w);
        out.result["headline"] =
            json::array({headline_item("outcome_ga", "GA pass", sg["outcome"]),
                         headline_item("outcome_aga", "AGA pass", sa["outcome"]),
                         headline_item("velocity_bending_ga_deg", "GA velocity bending",
                                       sg["velocity_bending_deg"], "deg"),
                         headline_item("velocity_bending_aga_deg", "AGA velocity bending",
                                       sa["velocity_bending_deg"], "deg"),
                         headline_item("v_inf_out_ga_mps", "GA V-infinity out", sg["v_inf_out_mps"], "m/s"),
                         headline_item("v_inf_out_aga_mps", "AGA V-infinity out", sa["v_inf_out_mps"], "m/s"),
                         headline_item("max_g_load", "AGA peak load", sa["max_g_load"], "g0"),
                         headline_item("max_heat_flux_w_cm2", "AGA peak heat flux", sa["max_heat_flux_w_cm2"],
                                       "W/cm^2")});
        out.trajectory = trajectory_table(ra.samples);
        out.ga_trajectory = trajectory_table(rg.samples);
        ctx.report(1.0);
        return out;
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
