// The tour job's simulated aerogravity assists (tour_aga.hpp; docs/tours.md, "Simulated AGA
// capability").
#include "tour_aga.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <mutex>

#include "aga/api/control_spec.hpp"
#include "aga/api/errors.hpp"
#include "aga/api/jobs.hpp"
#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/patch/patch.hpp"

namespace aga::api::tour_job {

namespace {
constexpr double km = 1e3;
constexpr double deg = constants::deg;
// The simulate reader's keys an `aga` flyby passes on as they are (the patch job's pass keys
// less body, ephemeris and control, which the tour sets).
constexpr const char* pass_keys[] = {"vehicle", "atmosphere", "perturbations", "heating", "integrator"};

json vec_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// The capability passes' entry: V∞⁻ along +x, the B-plane angle 90° about the pole +z, so the pass
// is polar (the atmosphere's rotation across it, neither helping nor opposing), its conic's
// periapsis at the hold altitude (where the constant-L/D model grazes too).
State capability_entry(const SimulatedAga& a, double v_inf) {
    patch::EntryTarget t;
    t.mode = patch::EntryTarget::Mode::periapsis_altitude;
    t.value = a.body.radius_m + a.pass_altitude_m;
    t.interface_radius_m = a.body.radius_m + a.interface_altitude_m;
    const patch::EntryResult e =
        patch::target_entry(Vec3(v_inf, 0.0, 0.0), 0.5 * constants::pi, a.body.mu_m3_s2, Vec3::UnitZ(), t);
    return e.entry_state;
}

// The capability pass' frame (capability_entry): S = +x, -B = +z, S x (-B) = -y.
tour::CapabilityPoint point_of(const SimulationResult& r, const SimulatedAga& a) {
    const PassSummary& ps = r.summary;
    const planning::PassLimits& limits = a.limits;
    tour::CapabilityPoint p;
    if (const auto bp = patch::b_plane_from_state(r.final_state, a.body.mu_m3_s2, Vec3::UnitZ())) {
        const Vec3 out = patch::outgoing_v_inf(*bp, a.body.mu_m3_s2);
        p.azimuth_rad = std::atan2(-out.y(), out.z());
    }
    const bool failed = ps.exit_reason == ExitReason::step_size_collapsed;
    p.feasible =
        !failed && planning::leaves(ps, failed) && planning::constraint_violation(ps, limits, failed) == 0.0;
    p.ratio = ps.v_inf_out_at_infinity_mps / ps.v_inf_in_at_infinity_mps;
    p.turn_rad = ps.velocity_bending_rad;
    p.atmospheric_turn_rad = ps.atmospheric_bending_rad;
    p.max_g_load = ps.max_g_load;
    p.max_heat_flux_w_m2 = ps.max_heat_flux_w_m2;
    p.heat_load_j_m2 = ps.heat_load_j_m2;
    if (!std::isfinite(p.ratio) || !std::isfinite(p.turn_rad)) p.feasible = false;
    return p;
}

guidance::AltitudeHoldSettings hold_of(const SimulateSpec& s) {
    return std::get<guidance::AltitudeHoldSettings>(s.control);
}

}  // namespace

SimulatedAga read_simulated_aga(const Reader& r, const BodyConstants& body, double pass_altitude_m,
                                std::size_t k) {
    SimulatedAga a;
    a.flyby = k;
    a.field = r.path();
    a.body = body;
    a.pass_altitude_m = pass_altitude_m;
    json n = json::object();
    const double h_int = r.number("interface_altitude_km", pass_altitude_m / km + 100.0,
                                  Range{pass_altitude_m / km, 2000.0, false, true});
    a.interface_altitude_m = h_int * km;
    n["interface_altitude_km"] = h_int;
    a.limits = planning::PassLimits{};
    json ln = json::object();
    if (const auto l = r.optional_object("limits")) {
        l->allow_only({"max_g_load", "max_heat_flux_w_cm2", "max_heat_load_j_cm2"});
        a.limits.max_g_load = l->number("max_g_load", 15.0, Range{0.0, 1000.0, false, true});
        a.limits.max_heat_flux_w_m2 =
            l->number("max_heat_flux_w_cm2", 500.0, Range{0.0, 1e6, false, true}) * 1e4;
        if (const auto q = l->optional_number("max_heat_load_j_cm2", Range::positive())) {
            a.limits.max_heat_load_j_m2 = *q * 1e4;
            ln["max_heat_load_j_cm2"] = *q;
        }
    }
    ln["max_g_load"] = a.limits.max_g_load;
    ln["max_heat_flux_w_cm2"] = a.limits.max_heat_flux_w_m2 / 1e4;
    n["limits"] = ln;
    // The grid: |V∞⁻| points evenly over [min, max], exit angles evenly over (0, max].
    double vmin = 3000.0, vmax = 12000.0, tmax = 120.0;
    std::size_t nv = 5, nt = 9;
    if (const auto g = r.optional_object("capability_grid")) {
        g->allow_only(
            {"v_inf_min_mps", "v_inf_max_mps", "v_inf_points", "exit_theta_max_deg", "exit_theta_points"});
        vmin = g->number("v_inf_min_mps", vmin, Range{0.0, 100000.0, false, true});
        vmax = g->number("v_inf_max_mps", vmax, Range{0.0, 100000.0, false, true});
        if (!(vmax > vmin))
            g->fail("v_inf_max_mps",
                    "'" + g->field("v_inf_max_mps") + "' must be above '" + g->field("v_inf_min_mps") + "'");
        nv = g->whole("v_inf_points", 5, Range::closed(2, static_cast<double>(max_capability_v_inf)));
        tmax = g->number("exit_theta_max_deg", tmax, Range{0.0, 180.0, false, true});
        nt = g->whole("exit_theta_points", 9, Range::closed(1, static_cast<double>(max_capability_exit)));
    }
    for (std::size_t i = 0; i < nv; ++i)
        a.v_inf_mps.push_back(vmin + (vmax - vmin) * static_cast<double>(i) / static_cast<double>(nv - 1));
    for (std::size_t j = 1; j <= nt; ++j)
        a.exit_theta_rad.push_back(tmax * deg * static_cast<double>(j) / static_cast<double>(nt));
    n["capability_grid"] = {{"v_inf_min_mps", vmin},
                            {"v_inf_max_mps", vmax},
                            {"v_inf_points", nv},
                            {"exit_theta_max_deg", tmax},
                            {"exit_theta_points", nt}};
    a.flown_tolerance_mps = r.number("flown_tolerance_mps", 100.0, Range::closed(0.0, 1e5));
    n["flown_tolerance_mps"] = a.flown_tolerance_mps;
    // The pass keys, read by the simulate reader (errors name spec.sequence[K].vehicle...), with a
    // placeholder entry (each pass gets its own, simulate_spec_at) and the altitude-hold law.
    if (!r.has("vehicle"))
        r.fail("vehicle", "'" + r.field("vehicle") + "' is required with 'capability': 'simulated'");
    json sim = {{"body", body.name},
                {"epoch", 0.0},
                {"initial_state",
                 {{"altitude_m", a.interface_altitude_m},
                  {"latitude_deg", 0.0},
                  {"longitude_deg", 0.0},
                  {"velocity_mps", 10000.0},
                  {"flight_path_angle_deg", -10.0},
                  {"heading_deg", 0.0}}}};
    // Reversals that keep the pass' plane (not an inclination, which would tie the pass to the
    // body's equator): a table flown in one plane then holds in any other about V∞⁻.
    json control = {{"type", "altitude_hold"},
                    {"altitude_m", pass_altitude_m},
                    {"reversal", {{"mode", "plane"}, {"threshold_deg", 3.0}}}};
    if (r.has("angle_of_attack_deg")) control["angle_of_attack_deg"] = r.raw("angle_of_attack_deg");
    sim["control"] = control;
    a.pass_keys = json::object();
    for (const char* key : pass_keys)
        if (r.has(key)) {
            sim[key] = r.raw(key);
            a.pass_keys[key] = r.raw(key);
        }
    try {
        a.base = read_simulate_spec(sim, r.context(), a.field);
    } catch (const ValidationError& e) {
        // The law is the tour's, not a key the user wrote: only its angle of attack comes from
        // the spec.
        if (e.field().rfind(a.field + ".control", 0) == 0)
            throw ValidationError(a.field + ".angle_of_attack_deg", e.what());
        throw;
    }
    a.base.settings.record_trajectory = false;
    for (const char* key : pass_keys)
        if (a.base.normalized.contains(key)) n[key] = a.base.normalized[key];
    if (r.has("angle_of_attack_deg")) n["angle_of_attack_deg"] = r.raw("angle_of_attack_deg");
    a.normalized = n;
    json key = n;
    key["control"] = a.base.normalized["control"];  // the law as read, with its defaults
    key.erase("flown_tolerance_mps");               // the check after the search, not the table
    key["body"] = body.name;
    key["pass_altitude_m"] = pass_altitude_m;
    a.key = key.dump();
    return a;
}

std::shared_ptr<const tour::Capability> capability_for(const SimulatedAga& a, const JobContext& ctx,
                                                       bool& cached, double& wall_s) {
    // Tables are kept in the process: a table is at most 16 x 32 points (some 40 kB), and an
    // identical spec (a sweep's cases, a re-run) finds it here instead of flying its passes again.
    // At most `kept` tables; the least recently built goes first.
    constexpr std::size_t kept = 64;
    static std::mutex m;
    static std::deque<std::string> order;
    static std::map<std::string, std::shared_ptr<const tour::Capability>> cache;
    {
        const std::lock_guard<std::mutex> lock(m);
        if (const auto it = cache.find(a.key); it != cache.end()) {
            cached = true;
            wall_s = 0.0;
            return it->second;
        }
    }
    cached = false;
    const auto start = std::chrono::steady_clock::now();
    const ValidationContext vc = ctx.validation();
    tour::CapabilityGrid g;
    g.v_inf_mps = a.v_inf_mps;
    g.exit_theta_rad = a.exit_theta_rad;
    g.interface_radius_m = a.body.radius_m + a.interface_altitude_m;
    g.mu_m3_s2 = a.body.mu_m3_s2;
    // The vehicle's models, built once for the table's passes (each differs in its entry state
    // and exit angle only), and the law completed with them.
    const PreparedPass base = prepare_pass(a.base, ctx);
    g.fly = [&](double v, double theta) {
        ctx.check_cancel();
        PreparedPass p{simulate_spec_at(base.spec, 0.0, capability_entry(a, v), "builtin", vc), base.models};
        p.spec.settings.record_trajectory = false;
        auto h = hold_of(p.spec);
        h.exit_theta_rad = theta;
        p.spec.control = h;
        const SimulationResult r = fly_pass(p, ctx);
        return point_of(r, a);
    };
    auto c = std::make_shared<const tour::Capability>(tour::build_capability(g));
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::lock_guard<std::mutex> lock(m);
    const auto [it, added] = cache.emplace(a.key, c);
    if (added) {
        order.push_back(a.key);
        while (order.size() > kept) {
            cache.erase(order.front());
            order.pop_front();
        }
    }
    return it->second;
}

json capability_json(const tour::Capability& c) {
    const auto pt = [](const tour::CapabilityPoint& p) {
        // A pass that did not leave has no V∞⁺ (null).
        json j = {{"v_inf_ratio", finite_or_null(p.ratio)},
                  {"turn_deg", finite_or_null(p.turn_rad / deg)},
                  {"atmospheric_turn_deg", finite_or_null(p.atmospheric_turn_rad / deg)},
                  {"azimuth_deg", finite_or_null(p.azimuth_rad / deg)},
                  {"feasible", p.feasible}};
        if (p.analytic) {
            j["above_atmosphere"] = true;
        } else {
            j["exit_theta_deg"] = p.exit_theta_rad / deg;
            j["max_g_load"] = finite_or_null(p.max_g_load);
            j["max_heat_flux_w_cm2"] = finite_or_null(p.max_heat_flux_w_m2 / 1e4);
            j["heat_load_j_cm2"] = finite_or_null(p.heat_load_j_m2 / 1e4);
        }
        return j;
    };
    json rows = json::array();
    for (const auto& row : c.rows) {
        json pts = json::array(), front = json::array();
        for (const auto& p : row.points) pts.push_back(pt(p));
        for (const auto& p : row.front) front.push_back(pt(p));
        rows.push_back({{"v_inf_mps", row.v_inf_mps}, {"points", pts}, {"front", front}});
    }
    return {{"interface_radius_km", c.interface_radius_m / km}, {"rows", rows}};
}

json fly_simulated_aga(const SimulatedAga& a, double epoch_tdb_s, const Vec3& v_inf_in_ecl,
                       const Vec3& v_inf_out_ecl, const tour::FlybyOutcome& f, const JobContext& ctx,
                       bool& miss, double& correction_mps) {
    const Mat3 ecl = patch::ecliptic_from_j2000();
    // The B-plane angle that puts the turn in the plane of V∞⁻ and the required V∞⁺: the velocity
    // turns toward the planet, so B points away from V∞⁺'s part across V∞⁻ (Vallado 2013,
    // Sec. 12.7: T = S x pole / |S x pole|, R = S x T, angle = atan2(B.R, B.T)).
    const Vec3 pole =
        builtin_ephemeris().body_equator_inertial(a.body.naif_id, epoch_tdb_s).transpose() * Vec3::UnitZ();
    const Vec3 s_hat = (ecl.transpose() * v_inf_in_ecl).normalized();
    const Vec3 u = (ecl.transpose() * v_inf_out_ecl).normalized();
    Vec3 across = u - u.dot(s_hat) * s_hat;
    const Vec3 t_hat = s_hat.cross(pole).normalized(), r_hat = s_hat.cross(t_hat);
    if (!(across.norm() > 1e-12)) across = t_hat;  // no turn asked: any plane
    across.normalize();
    // The table's pass leaves at an azimuth φ from -B about S: aim -B at the required direction
    // turned back by φ.
    const double phi = f.azimuth_rad;
    const Vec3 minus_b = std::cos(phi) * across - std::sin(phi) * s_hat.cross(across);
    const Vec3 b_hat = -minus_b.normalized();
    const double angle = std::atan2(b_hat.dot(r_hat), b_hat.dot(t_hat));
    // The law as the table flew it: completed with the vehicle's models (a waverider's maximum-L/D
    // angle of attack is known once it is built; the process's cache holds it by then).
    guidance::AltitudeHoldSettings h =
        hold_of(control_needs_models(a.base.control) ? prepare_pass(a.base, ctx).spec : a.base);
    h.exit_theta_rad = f.exit_theta_rad;
    json spec = {
        {"body", a.body.name},
        {"ephemeris", "builtin"},
        {"arrival",
         {{"type", "v_infinity"},
          {"epoch", epoch_tdb_s},
          {"frame", "ECLIPJ2000"},
          {"v_inf_mps", vec_json(v_inf_in_ecl)},
          {"b_plane_angle_deg", angle / deg}}},
        {"targeting",
         {{"interface_altitude_m", a.interface_altitude_m}, {"periapsis_altitude_m", a.pass_altitude_m}}},
        {"patching", "planet"},
        {"control", altitude_hold_json(h)}};
    for (auto it = a.pass_keys.begin(); it != a.pass_keys.end(); ++it) spec[it.key()] = it.value();
    static const JobType patch_type = make_patch_job();
    JobContext child = ctx;  // the tour reports its own progress
    child.progress = nullptr;
    child.progress_detail = nullptr;
    JobOutput out;
    try {
        out = patch_type.run(patch_type.read(spec, ctx.validation()), child);
    } catch (const ValidationError& e) {
        throw RunError("flying the AGA of " + a.field + " as a patch pass: " + e.what() + " (" + e.field() +
                       ")");
    }
    const json& sm = out.result.at("summary");
    const json& pass = sm.at("aga");
    json flown = {{"patch_spec", spec}, {"outcome", pass.at("outcome")}};
    const Vec3 target = v_inf_out_ecl;
    const bool left = pass.at("outcome") == "flyby" && sm.at("v_inf_out_aga_vector_j2000_mps").is_array() &&
                      !sm.at("v_inf_out_aga_vector_j2000_mps")[0].is_null();
    Vec3 got = Vec3::Constant(NAN);
    if (left) {
        const auto d = sm.at("v_inf_out_aga_vector_j2000_mps").get<std::vector<double>>();
        // The direction of the exit's osculating asymptote, the magnitude at infinity (the patched
        // figure, leg.hpp's patched_v_inf_out_mps).
        got = ecl * Vec3(d[0], d[1], d[2]).normalized() * pass.at("v_inf_out_at_infinity_mps").get<double>();
    }
    correction_mps = left ? (got - target).norm() : NAN;
    // What the table promised: |V∞⁺| = ratio |V∞⁻|, turned by the table's turn from V∞⁻ toward the
    // required V∞⁺ (the plane the B-plane angle aims the pass at).
    const Vec3 s_ecl = v_inf_in_ecl.normalized();
    Vec3 a_ecl = v_inf_out_ecl - v_inf_out_ecl.dot(s_ecl) * s_ecl;
    a_ecl = a_ecl.norm() > 1e-12 * v_inf_out_ecl.norm() ? a_ecl.normalized() : Vec3(ecl * t_hat);
    const Vec3 predicted =
        f.v_inf_ratio * v_inf_in_ecl.norm() *
        (std::cos(f.capability_turn_rad) * s_ecl + std::sin(f.capability_turn_rad) * a_ecl);
    flown["table_v_inf_out_mps"] = vec_json(predicted);
    flown["table_v_inf_out_magnitude_mps"] = predicted.norm();
    flown["table_error_mps"] = left ? json((got - predicted).norm()) : json(nullptr);
    flown["table_direction_error_deg"] = left ? json(angle_between(got, predicted) / deg) : json(nullptr);
    miss = !left || correction_mps > f.dv_mps + a.flown_tolerance_mps;
    flown["targeted_v_inf_out_mps"] = vec_json(target);
    flown["targeted_v_inf_out_magnitude_mps"] = target.norm();
    flown["flown_v_inf_out_mps"] = left ? vec_json(got) : json(nullptr);
    flown["flown_v_inf_out_magnitude_mps"] = left ? pass.at("v_inf_out_at_infinity_mps") : json(nullptr);
    flown["direction_error_deg"] = left ? json(angle_between(got, target) / deg) : json(nullptr);
    flown["correction_dv_mps"] = finite_or_null(correction_mps);
    flown["model_dv_mps"] = f.dv_mps;
    flown["miss"] = miss;
    flown["b_plane_angle_deg"] = angle / deg;
    flown["exit_theta_deg"] = f.exit_theta_rad / deg;
    flown["azimuth_deg"] = phi / deg;
    flown["max_g_load"] = pass.at("max_g_load");
    flown["max_heat_flux_w_cm2"] = pass.at("max_heat_flux_w_cm2");
    flown["heat_load_j_cm2"] = pass.at("heat_load_j_cm2");
    flown["velocity_bending_deg"] = pass.at("velocity_bending_deg");
    flown["atmospheric_bending_deg"] = pass.at("atmospheric_bending_deg");
    flown["min_altitude_m"] = pass.at("min_altitude_m");
    const bool within = pass.at("max_g_load").get<double>() <= a.limits.max_g_load &&
                        pass.at("max_heat_flux_w_cm2").get<double>() * 1e4 <= a.limits.max_heat_flux_w_m2 &&
                        (a.limits.max_heat_load_j_m2 <= 0.0 ||
                         pass.at("heat_load_j_cm2").get<double>() * 1e4 <= a.limits.max_heat_load_j_m2);
    flown["within_limits"] = within;
    if (!within) miss = true;
    flown["miss"] = miss;
    return flown;
}

}  // namespace aga::api::tour_job
