// The patch job's result document (docs/api.md, docs/patch.md) and the exports of the AGA pass.
#include <sstream>

#include "aga/constants.hpp"
#include "aga/ephemeris/oem.hpp"
#include "aga/ephemeris/spk_writer.hpp"
#include "aga/ephemeris/time_scales.hpp"
#include "aga/flight_parameters.hpp"
#include "patch_run.hpp"

namespace aga::api::patch_job {

namespace {

namespace eph = aga::ephemeris;
constexpr double deg = constants::deg;

std::string calendar(double et) {
    return eph::format_calendar(eph::j2000_seconds_to_calendar(et), 3) + " TDB";
}

json heliocentric_json(const patch::Heliocentric& h) {
    const double mu_sun = builtin_body("Sun")->mu_m3_s2;
    const patch::Elements el = patch::elements_from_state(h.ecl, mu_sun);
    const patch::Elements eq = patch::elements_from_state(h.j2000, mu_sun);
    return {{"position_m", vec(h.ecl.head<3>())},
            {"velocity_mps", vec(h.ecl.tail<3>())},
            {"speed_mps", h.ecl.tail<3>().norm()},
            {"inclination_deg", el.inclination_rad / deg},
            {"inclination_j2000_deg", eq.inclination_rad / deg},
            {"raan_deg", el.raan_rad / deg},
            {"raan_j2000_deg", eq.raan_rad / deg},
            {"argument_of_perihelion_deg", el.arg_periapsis_rad / deg},
            {"sma_m", el.sma_m},
            {"eccentricity", el.eccentricity},
            {"position_j2000_m", vec(h.j2000.head<3>())},
            {"velocity_j2000_mps", vec(h.j2000.tail<3>())}};
}

std::string b64(const std::string& in) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    std::size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        const unsigned v = (static_cast<unsigned char>(in[i]) << 16) |
                           (static_cast<unsigned char>(in[i + 1]) << 8) |
                           static_cast<unsigned char>(in[i + 2]);
        out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
    }
    if (i + 1 == in.size()) {
        const unsigned v = static_cast<unsigned char>(in[i]) << 16;
        out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
    } else if (i + 2 == in.size()) {
        const unsigned v =
            (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8);
        out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
    }
    return out;
}

// result.summary.heliocentric: before, after GA and AGA, and the differences.
json heliocentric_block(const patch::LegResult& leg, patch::Patching patching, const Vec3& v_inf_in,
                        const json& sg, const json& sa) {
    const json before_j = heliocentric_json(leg.before);
    json helio = {
        {"frame", "ECLIPJ2000"},
        {"patched", patching == patch::Patching::planet
                        ? "at the planet (zero-radius sphere of influence, planet state at closest approach)"
                        : "propagated conically to the sphere of influence and added to the planet's "
                          "state there"},
        {"before", before_j}};
    auto delta = [&](const patch::Departure& o, const char* key_s, const char* key_i, const char* name) {
        const std::string key_i_j2000 =
            std::string(key_i).replace(std::string(key_i).find("_deg"), 4, "_j2000_deg");
        if (!o.ok) {
            helio[name] = nullptr;
            helio[key_s] = nullptr;
            helio[key_i] = nullptr;
            return;
        }
        const json j = heliocentric_json(o.h);
        helio[name] = j;
        helio[key_s] = j["speed_mps"].get<double>() - before_j["speed_mps"].get<double>();
        helio[key_i] = j["inclination_deg"].get<double>() - before_j["inclination_deg"].get<double>();
        helio[key_i_j2000] =
            j["inclination_j2000_deg"].get<double>() - before_j["inclination_j2000_deg"].get<double>();
    };
    delta(leg.after_ga, "delta_speed_ga_mps", "delta_inclination_ga_deg", "after_ga");
    delta(leg.after_aga, "delta_speed_aga_mps", "delta_inclination_aga_deg", "after_aga");
    // Geometric bound: the best heliocentric speed change for each pass's V_inf+ over all
    // directions within its achieved bending of the incoming V_inf, at the planet's velocity at
    // closest approach; the sign of the achieved change says which way "best" is.
    auto bound = [&](const patch::Departure& o, const json& ps, const char* key) {
        const std::string k = key;
        if (!o.ok || ps["velocity_bending_deg"].is_null() || helio[k].is_null()) return;
        const double change = helio[k].get<double>();
        const double b =
            patch::speed_change_bound_mps(leg.planet_velocity_ca_j2000, v_inf_in, o.v_inf_j2000.norm(),
                                          ps["velocity_bending_deg"].get<double>() * deg, change < 0.0);
        const std::string stem = k.substr(0, k.size() - 4);  // without "_mps"
        helio[stem + "_bound_mps"] = b;
        helio[stem + "_fraction_of_bound"] = b != 0.0 ? change / b : NAN;
    };
    bound(leg.after_ga, sg, "delta_speed_ga_mps");
    bound(leg.after_aga, sa, "delta_speed_aga_mps");
    return helio;
}

// What a launch-window map (a sweep of lambert arrivals over departure x arrival
// epochs) reads per case: departure C3 and V-infinity, arrival V-infinity, time of flight, the GA
// and AGA heliocentric speed changes and the AGA's benefit over the GA (and, with `onward`, the
// days it saves to the next body's closest approach).
json launch_window_json(const json& lambert, const json& summary) {
    const double v_dep = lambert["departure_v_inf_mps"].get<double>();
    json w = {{"departure_v_inf_mps", v_dep},
              {"departure_c3_km2_s2", v_dep * v_dep * 1e-6},  // C3 = V-infinity squared
              {"arrival_v_inf_mps", lambert["arrival_v_inf_mps"]},
              {"time_of_flight_days", lambert["time_of_flight_s"].get<double>() / 86400.0},
              {"delta_speed_ga_mps", summary["delta_speed_ga_mps"]},
              {"delta_speed_aga_mps", summary["delta_speed_aga_mps"]},
              {"aga_benefit_mps", nullptr},
              {"onward_days_saved", nullptr}};
    if (summary["delta_speed_ga_mps"].is_number() && summary["delta_speed_aga_mps"].is_number())
        w["aga_benefit_mps"] =
            summary["delta_speed_aga_mps"].get<double>() - summary["delta_speed_ga_mps"].get<double>();
    if (summary.contains("onward")) {
        const json& o = summary["onward"];
        if (o["ga"].is_object() && o["aga"].is_object())
            w["onward_days_saved"] =
                o["ga"]["time_of_flight_days"].get<double>() - o["aga"]["time_of_flight_days"].get<double>();
    }
    return w;
}

json onward_json(const std::optional<patch::OnwardLeg>& leg) {
    if (!leg) return nullptr;
    const double t0 = leg->departure_epoch_tdb_s;
    const patch::OnwardResult& res = leg->result;
    json j = {{"closest_approach_epoch_tdb_s", t0 + res.closest_time_s},
              {"closest_approach_epoch", calendar(t0 + res.closest_time_s)},
              {"time_of_flight_days", res.closest_time_s / 86400.0},
              {"closest_distance_m", res.closest_distance_m},
              {"relative_speed_mps", res.relative_speed_mps},
              {"sphere_of_influence_m", leg->sphere_of_influence_m},
              {"enters_sphere_of_influence", res.enters_soi}};
    if (res.enters_soi) {
        j["soi_entry_epoch_tdb_s"] = t0 + res.soi_entry_time_s;
        j["soi_entry_epoch"] = calendar(t0 + res.soi_entry_time_s);
        j["state_at_soi_entry_j2000"] = {{"position_m", vec(res.relative_state_at_soi.head<3>())},
                                         {"velocity_mps", vec(res.relative_state_at_soi.tail<3>())}};
    }
    return j;
}

json entry_json(const patch::LegResult& leg, const BodyConstants& body, double interface_alt) {
    const patch::LegEntry& entry = leg.entry;
    const State& pci = leg.entry_pci;
    const FlightParameters fp_rot = flight_parameters(pci, 0.0, body.rotation_rate_rad_s, body.radius_m);
    const FlightParameters fp_in =
        flight_parameters(pci, 0.0, body.rotation_rate_rad_s, body.radius_m, VelocityFrame::inertial);
    auto fp_json = [](const FlightParameters& f) {
        return json{{"altitude_m", f.altitude_m},
                    {"latitude_deg", f.latitude_rad / deg},
                    {"longitude_deg", f.longitude_rad / deg},
                    {"velocity_mps", f.speed_mps},
                    {"flight_path_angle_deg", f.flight_path_angle_rad / deg},
                    {"heading_deg", f.heading_rad / deg}};
    };
    const double fpa = entry.flight_path_angle_inertial_rad;
    return {{"epoch_tdb_s", entry.epoch_tdb_s},
            {"epoch", calendar(entry.epoch_tdb_s)},
            {"interface_altitude_m", interface_alt},
            {"flight_path_angle_inertial_deg",
             std::isfinite(fpa) ? json(fpa / deg) : json(fp_in.flight_path_angle_rad / deg)},
            {"rotating", fp_json(fp_rot)},
            {"inertial", fp_json(fp_in)},
            {"state_planetocentric_inertial",
             {{"position_m", vec(pci.head<3>())}, {"velocity_mps", vec(pci.tail<3>())}}},
            {"state_j2000",
             {{"position_m", vec(entry.j2000.head<3>())}, {"velocity_mps", vec(entry.j2000.tail<3>())}}}};
}

// The J2000 states of a pass at TDB epochs (strictly increasing, as the OEM and SPK need).
std::vector<eph::StateSample> j2000_samples(const patch::LegResult& leg, const SimulationResult& pass) {
    std::vector<eph::StateSample> samples;
    for (const auto& s : pass.samples) {
        const double et = leg.entry.epoch_tdb_s + s.time_s;
        if (!samples.empty() && et <= samples.back().et_tdb_s) continue;
        const State j = patch::rotate_state(leg.pci_to_j2000, s.state);
        samples.push_back({et, j.head<3>(), j.tail<3>()});
    }
    return samples;
}

// result.outputs: the AGA pass (and, in the OEM, the GA pass of the same arrival as a second
// segment) as an OEM and an SPK (planetocentric, J2000 axes, TDB).
json exports_json(const PatchRun& run, const patch::LegResult& leg) {
    const PatchSpec& p = run.p;
    const BodyConstants& body = run.body.constants;
    const std::vector<eph::StateSample> samples = j2000_samples(leg, leg.aga);
    json outputs = json::object();
    if (samples.size() < 8) {
        outputs["error"] = "too few trajectory samples to export (lower integrator.output_interval_s)";
        return outputs;
    }
    if (p.oem) {
        std::ostringstream os;
        eph::OemHeader header;
        header.comment = "aga patch job: the " + body.name + " pass, planetocentric, J2000 axes";
        std::vector<eph::OemSegment> segments;
        // Degree 7 Hermite: the SPK type 13 written below interpolates the same states that way.
        eph::OemMetadata meta{"the aerogravity assist (AGA) pass",
                              p.object_name + " AGA",
                              p.spk_id,
                              body.name,
                              p.object_id,
                              "HERMITE",
                              7};
        segments.push_back({meta, samples});
        const std::vector<eph::StateSample> ga = j2000_samples(leg, leg.ga);
        if (ga.size() >= 8) {
            meta.comment = "the gravity assist (GA, atmosphere off) pass of the same arrival";
            meta.object_name = p.object_name + " GA";
            segments.push_back({meta, ga});
        }
        eph::write_oem(os, header, segments);
        outputs["oem"] = os.str();
    }
    if (p.spk) {
        eph::SpkSegmentSpec seg;
        seg.target = p.spk_id;
        seg.center = body.naif_id;
        seg.frame = 1;
        seg.type = 13;
        seg.degree = 7;
        seg.name = "AGA " + body.name + " pass";
        seg.samples = samples;
        std::ostringstream os(std::ios::out | std::ios::binary);
        eph::write_spk(os, {seg}, "AGA PATCH", "aga patch job: AGA pass");
        outputs["spk_base64"] = b64(os.str());
        outputs["spk_target"] = p.spk_id;
        outputs["spk_center"] = body.naif_id;
    }
    return outputs;
}

}  // namespace

namespace {

// The question a patch job answers (docs/api.md, "Headline"): how the GA and the AGA change the
// heliocentric trajectory, the AGA's benefit over the GA, and what the AGA pass costs against
// the limits the spec set. |dv| is the length of the heliocentric velocity change vector.
json patch_headline(const PatchSpec& p, const json& helio, const json& sg, const json& sa) {
    const auto velocity = [&](const char* state, Vec3& v) {
        if (!helio.contains(state) || !helio.at(state).is_object()) return false;
        const json& j = helio.at(state).value("velocity_mps", json());
        for (int i = 0; i < 3; ++i) {
            if (!j.is_array() || j.size() != 3 || !j[i].is_number()) return false;
            v[i] = j[i].get<double>();
        }
        return true;
    };
    const auto dv = [&](const char* after) -> json {
        Vec3 v0, v1;
        if (!velocity("before", v0) || !velocity(after, v1)) return nullptr;
        return finite_or_null((v1 - v0).norm());
    };
    const json ga = helio.value("delta_speed_ga_mps", json());
    const json aga = helio.value("delta_speed_aga_mps", json());
    const json benefit =
        ga.is_number() && aga.is_number() ? json(aga.get<double>() - ga.get<double>()) : json(nullptr);
    const json max_g = p.optimize ? json(p.optimize->max_g_load) : json(nullptr);
    const json max_q = p.optimize ? json(p.optimize->max_heat_flux_w_m2 * 1e-4) : json(nullptr);
    return json::array({headline_item("outcome_ga", "GA pass", sg.at("outcome")),
                        headline_item("outcome_aga", "AGA pass", sa.at("outcome")),
                        headline_item("delta_speed_ga_mps", "GA heliocentric speed change", ga, "m/s"),
                        headline_item("delta_speed_aga_mps", "AGA heliocentric speed change", aga, "m/s"),
                        headline_item("aga_benefit_mps", "AGA minus GA speed change", benefit, "m/s"),
                        headline_item("delta_v_ga_mps", "GA heliocentric |dv|", dv("after_ga"), "m/s"),
                        headline_item("delta_v_aga_mps", "AGA heliocentric |dv|", dv("after_aga"), "m/s"),
                        headline_item("max_g_load", "AGA peak load", sa.at("max_g_load"), "g0", max_g),
                        headline_item("max_heat_flux_w_cm2", "AGA peak heat flux",
                                      sa.at("max_heat_flux_w_cm2"), "W/cm^2", max_q)});
}

}  // namespace

JobOutput patch_result(PatchRun& run, const patch::LegTargeting& targeting, const patch::LegResult& leg,
                       const json& arrival_out, json optimisation) {
    const PatchSpec& p = run.p;
    const BodyConstants& body = run.body.constants;
    const patch::Approach& ap = targeting.approach();
    const patch::BPlane& bplane = leg.entry.bplane;
    const json sg = summary_json(leg.ga.summary, body.name), sa = summary_json(leg.aga.summary, body.name);
    // The bound rotates the V_inf the before state was patched with (at infinity).
    const Vec3 v_inf_before = p.patching == patch::Patching::planet
                                  ? Vec3(leg.before.j2000.tail<3>() - leg.planet_velocity_ca_j2000)
                                  : ap.v_inf_mps;
    const json helio = heliocentric_block(leg, p.patching, v_inf_before, sg, sa);
    json summary = {
        {"body", body.name},
        {"arrival", arrival_type(p.arrival)},
        {"exit_reason", sa["exit_reason"]},
        {"exit_reason_ga", sg["exit_reason"]},
        {"velocity_bending_ga_deg", sg["velocity_bending_deg"]},
        {"velocity_bending_aga_deg", sa["velocity_bending_deg"]},
        {"atmospheric_bending_aga_deg", sa["atmospheric_bending_deg"]},
        {"v_inf_in_ga_mps", sg["v_inf_in_mps"]},
        {"v_inf_in_aga_mps", sa["v_inf_in_mps"]},
        {"v_inf_in_mps", sa["v_inf_in_mps"]},
        {"v_inf_out_ga_mps", sg["v_inf_out_mps"]},
        {"v_inf_out_aga_mps", sa["v_inf_out_mps"]},
        {"v_inf_in_vector_j2000_mps", vec(ap.v_inf_mps)},
        {"v_inf_out_ga_vector_j2000_mps", leg.after_ga.ok ? vec(leg.after_ga.v_inf_j2000) : json(nullptr)},
        {"v_inf_out_aga_vector_j2000_mps", leg.after_aga.ok ? vec(leg.after_aga.v_inf_j2000) : json(nullptr)},
        {"max_g_load", sa["max_g_load"]},
        {"max_heat_flux_w_cm2", sa["max_heat_flux_w_cm2"]},
        {"heat_load_j_cm2", sa["heat_load_j_cm2"]},
        {"min_altitude_aga_m", sa["min_altitude_m"]},
        {"b_plane",
         {{"b_m", bplane.b_m},
          {"b_dot_t_m", bplane.b_dot_t_m},
          {"b_dot_r_m", bplane.b_dot_r_m},
          {"angle_deg", bplane.angle_rad / deg},
          {"reference_plane", body.name + " equator"},
          {"periapsis_altitude_m", bplane.periapsis_radius_m - body.radius_m},
          {"eccentricity", bplane.eccentricity}}},
        {"entry", entry_json(leg, body, targeting.interface_altitude_m())},
        {"closest_approach_epoch_tdb_s", ap.closest_approach_tdb_s},
        {"closest_approach_epoch", calendar(ap.closest_approach_tdb_s)},
        {"sphere_of_influence_m", run.body.sphere_of_influence_m},
        {"heliocentric", helio},
        {"ephemeris", run.sources.empty() ? json("builtin") : json(run.sources)},
    };
    for (const char* k : {"delta_speed_ga_mps", "delta_speed_aga_mps", "delta_inclination_ga_deg",
                          "delta_inclination_aga_deg"})
        summary[k] = helio[k];
    for (const char* k : {"delta_speed_ga_bound_mps", "delta_speed_ga_fraction_of_bound",
                          "delta_speed_aga_bound_mps", "delta_speed_aga_fraction_of_bound"})
        if (helio.contains(k)) summary[k] = finite_or_null(helio[k].get<double>());
    // docs/api.md: velocity_bending_deg and v_inf_in_mps "for GA and AGA": the two pass summaries
    // (also at the top of the result, as `compare` has them).
    if (p.onward)
        summary["onward"] = {
            {"body", p.onward->body},
            {"propagated", "two-body about the Sun from the patched state (no planetary perturbations)"},
            {"ga", onward_json(leg.onward_ga)},
            {"aga", onward_json(leg.onward_aga)}};
    if (arrival_out.contains("lambert"))
        summary["window"] = launch_window_json(arrival_out["lambert"], summary);
    summary["ga"] = sg;
    summary["aga"] = sa;
    JobOutput out;
    out.result = {{"summary", summary}, {"ga", sg}, {"aga", sa}, {"spec", run.spec}};
    if (!arrival_out.empty()) out.result["arrival"] = arrival_out;
    if (!optimisation.is_null()) {
        const PassSummary& ps = leg.aga.summary;
        optimisation["feasible"] = ps.exit_reason == ExitReason::exited_atmosphere &&
                                   ps.conic_out.hyperbolic() && ps.max_g_load <= p.optimize->max_g_load &&
                                   ps.max_heat_flux_w_m2 <= p.optimize->max_heat_flux_w_m2;
        out.result["optimisation"] = optimisation;
        out.result["summary"]["optimised"] = true;
    }
    if (p.oem || p.spk) out.result["outputs"] = exports_json(run, leg);
    std::vector<Warning> w = outcome_warnings(leg.aga.summary, run.job.pass, "AGA");
    for (auto& x : outcome_warnings(leg.ga.summary, run.job.pass, "GA")) w.push_back(std::move(x));
    // "auto" fell back to the built-in ephemeris (no kernels loaded): fine for a first look, not
    // for a mission's numbers (docs/validation.md: the planets' positions differ from DE405 by up
    // to 19,277 km, Mars).
    if (run.choice == "auto" && (run.sources.empty() || run.sources.find("builtin") != std::string::npos))
        w.push_back({"builtin_ephemeris", "spec.ephemeris",
                     "the planets' states came from the built-in analytic ephemeris (up to 19,277 km from "
                     "DE405 for Mars, docs/validation.md); load SPK kernels (--kernels) for a mission's "
                     "numbers, or set \"ephemeris\": \"builtin\" when this is what you want"});
    out.result["warnings"] = warnings_json(w);
    out.result["headline"] = patch_headline(p, helio, sg, sa);
    out.trajectory = trajectory_table(leg.aga.samples);
    return out;
}

}  // namespace aga::api::patch_job
