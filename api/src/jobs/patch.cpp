// `patch` (issue 7, CONTRACT.md): an interplanetary arrival turned into an entry by B-plane
// targeting, flown as an aerogravity assist (AGA, with the spec's control) and as a gravity assist
// (GA, atmosphere off, as the seed does for its GA columns, Section 8.1), and patched back to the
// heliocentric trajectory. Formulas and sources: docs/patch.md.
#include "aga/patch/patch.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <thread>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/constants.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/spk_writer.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/planning/planner.hpp"

namespace aga::api {

namespace {

namespace eph = aga::ephemeris;
using patch::BPlane;
constexpr double deg = constants::deg;

json vec(const Vec3& v) { return json::array({finite_or_null(v.x()), finite_or_null(v.y()), finite_or_null(v.z())}); }

// Keys of the patch spec that go on to the simulate reader as they are.
const char* const pass_keys[] = {"body",          "ephemeris", "vehicle", "atmosphere",
                                 "perturbations", "heating",   "control", "integrator"};

struct PatchSpec {
    json normalized;
    std::string arrival_type;
    json arrival;    // normalised arrival
    json targeting;  // normalised targeting
    std::string patching = "planet";
    bool oem = false, spk = false;
    // Onward leg: propagate the heliocentric states after GA and AGA (two-body about the Sun) to
    // the closest approach of a next body.
    struct Onward {
        bool enabled = false;
        std::string body;
        double max_days = 0.0;
        std::size_t samples = 4000;
    } onward;
    int spk_id = -999;
    // Embedded optimisation of a node bank profile (planning::minimise_sade) for a heliocentric
    // objective; the targeting's entry state is kept.
    struct Optimize {
        bool enabled = false;
        std::string objective = "min_heliocentric_speed";
        double target_inclination_rad = 0.0;
        std::size_t nodes = 5, population = 16, generations = 20;
        unsigned seed = 1;
        std::size_t islands = 1;  // SADE runs with seeds seed, seed+1, ...; the best is kept
        double max_g_load = 15.0, max_heat_flux_w_m2 = 500e4;
        std::optional<double> alpha_rad;  // default: the vehicle model's (waverider angle_of_attack, max L/D)
        guidance::ReversalSettings reversal;
        // Entry flight-path angle range (rad, relative to the rotating atmosphere at the
        // interface): when set, the angle is the first decision variable.
        std::optional<std::array<double, 2>> fpa_bounds_rad;
        // The nodes span 0..theta_span of the atmospheric bending angle (Eq. 7.1 with θ_max in place
        // of 180°): a pass that turns 60° in the atmosphere is steered by all its nodes, not by
        // the first third of them.
        double theta_span_rad = constants::pi;
        // Angle-of-attack range (rad): when set, a constant α over the pass is a decision variable
        // (after the flight-path angle): a higher α raises C_L, so the same lift needs a thinner
        // atmosphere and the heat flux falls, at the cost of L/D (Section 10.2's trade).
        std::optional<std::array<double, 2>> alpha_bounds_rad;
        // The control law searched: "nodes" (bank magnitudes at nodes, Section 7.1) or
        // "altitude_hold" (guidance::AltitudeHoldController: the hold altitude and the bending
        // angle at which to exit are the decision variables).
        std::string law = "nodes";
        std::array<double, 2> altitude_bounds_m{0.0, 0.0};
        std::array<double, 2> exit_theta_bounds_rad{0.0, constants::pi};
        // altitude_hold: modulate α over angle_of_attack_bounds_deg (bank 0/180°) instead of
        // searching one constant α.
        bool modulate_alpha = false;
    } optimize;
};

double epoch_of(const Reader& r, const std::string& key, const eph::Ephemeris& e) {
    const json& v = r.raw(key);
    if (v.is_number()) return v.get<double>();
    if (!v.is_string())
        r.fail(key, "'" + r.field(key) + "' must be an epoch string with a scale or TDB seconds");
    try {
        return e.parse_epoch(v.get<std::string>());
    } catch (const std::exception& ex) {
        r.fail(key, "'" + r.field(key) + "' = '" + v.get<std::string>() + "': " + ex.what());
    }
}

Vec3 vec3_of(const Reader& r, const std::string& key) {
    const auto v = r.numbers(key, 3);
    if (v.size() != 3) r.fail(key, "'" + r.field(key) + "' must have 3 components");
    return {v[0], v[1], v[2]};
}

// Structural reading of the patch-specific keys (no ephemeris look-ups beyond epoch parsing).
PatchSpec read_patch_keys(const json& spec, const eph::Ephemeris& e) {
    const Reader r(spec, "spec");
    r.allow_only({"body", "ephemeris", "vehicle", "atmosphere", "perturbations", "heating", "control",
                  "integrator", "arrival", "targeting", "patching", "outputs", "optimize", "onward"});
    PatchSpec p;
    const Reader a = r.object("arrival");
    p.arrival_type = a.choice("type", "", {"entry_state", "heliocentric", "v_infinity", "spk", "lambert"});
    if (p.arrival_type.empty())
        a.fail("type",
               "'spec.arrival.type' is required: entry_state, heliocentric, v_infinity, spk or lambert");
    json an = {{"type", p.arrival_type}};
    an["epoch"] = a.raw("epoch");
    epoch_of(a, "epoch", e);
    if (p.arrival_type == "entry_state") {
        a.allow_only({"type", "epoch", "initial_state"});
        a.object("initial_state");
        an["initial_state"] = a.raw("initial_state");
    } else if (p.arrival_type == "heliocentric") {
        a.allow_only({"type", "epoch", "frame", "position_m", "velocity_mps"});
        an["frame"] = a.choice("frame", "ECLIPJ2000", {"ECLIPJ2000", "J2000"});
        an["position_m"] = vec(vec3_of(a, "position_m"));
        an["velocity_mps"] = vec(vec3_of(a, "velocity_mps"));
    } else if (p.arrival_type == "v_infinity") {
        a.allow_only({"type", "epoch", "frame", "v_inf_mps", "b_plane_angle_deg"});
        an["frame"] = a.choice("frame", "J2000", {"ECLIPJ2000", "J2000"});
        an["v_inf_mps"] = vec(vec3_of(a, "v_inf_mps"));
        an["b_plane_angle_deg"] = a.number("b_plane_angle_deg", 0.0, Range::closed(-360.0, 360.0));
    } else if (p.arrival_type == "spk") {
        a.allow_only({"type", "epoch", "target"});
        const json& t = a.raw("target");
        if (!t.is_number_integer() && !t.is_string())
            a.fail("target", "'spec.arrival.target' must be a NAIF id or name");
        an["target"] = t;
    } else {
        a.allow_only(
            {"type", "epoch", "departure_body", "departure_epoch", "revolutions", "branch", "retrograde"});
        an["departure_body"] = a.string("departure_body");
        an["departure_epoch"] = a.raw("departure_epoch");
        const double t0 = epoch_of(a, "departure_epoch", e), t1 = epoch_of(a, "epoch", e);
        if (!(t1 > t0)) a.fail("epoch", "'spec.arrival.epoch' must be after 'spec.arrival.departure_epoch'");
        an["revolutions"] = static_cast<int>(a.number("revolutions", 0.0, Range::closed(0, 20)));
        an["branch"] = a.choice("branch", "left", {"left", "right"});
        an["retrograde"] = a.boolean("retrograde", false);
    }
    p.arrival = an;

    json tn = json::object();
    if (auto t = r.optional_object("targeting")) {
        t->allow_only({"interface_altitude_m", "v_inf_mps", "b_plane_angle_deg", "periapsis_altitude_m",
                       "flight_path_angle_deg", "velocity_frame"});
        if (auto v = t->optional_number("interface_altitude_m", Range::positive()))
            tn["interface_altitude_m"] = *v;
        if (auto v = t->optional_number("v_inf_mps", Range::positive())) tn["v_inf_mps"] = *v;
        if (auto v = t->optional_number("b_plane_angle_deg", Range::closed(-360.0, 360.0)))
            tn["b_plane_angle_deg"] = *v;
        if (t->has("periapsis_altitude_m") && t->has("flight_path_angle_deg"))
            t->fail("periapsis_altitude_m",
                    "give either 'spec.targeting.periapsis_altitude_m' or 'flight_path_angle_deg', not both");
        if (auto v = t->optional_number("periapsis_altitude_m")) tn["periapsis_altitude_m"] = *v;
        if (auto v = t->optional_number("flight_path_angle_deg", Range{-90.0, 0.0, false, false})) {
            tn["flight_path_angle_deg"] = *v;
            tn["velocity_frame"] = t->choice("velocity_frame", "rotating", {"rotating", "inertial"});
        }
    }
    if (p.arrival_type != "entry_state" && !tn.contains("interface_altitude_m"))
        r.fail("targeting", "'spec.targeting.interface_altitude_m' is required for a '" + p.arrival_type +
                                "' arrival: the altitude where the pass starts");
    p.targeting = tn;
    p.patching = r.choice("patching", "planet", {"planet", "soi"});
    json on = {{"oem", false}, {"spk", false}, {"spk_id", -999}};
    if (auto o = r.optional_object("outputs")) {
        o->allow_only({"oem", "spk", "spk_id"});
        p.oem = o->boolean("oem", false);
        p.spk = o->boolean("spk", false);
        p.spk_id = static_cast<int>(o->number("spk_id", -999.0, Range::closed(-2147483648.0, -1.0)));
        on = {{"oem", p.oem}, {"spk", p.spk}, {"spk_id", p.spk_id}};
    }
    if (auto o = r.optional_object("onward")) {
        o->allow_only({"body", "max_days", "samples"});
        p.onward.enabled = true;
        p.onward.body = o->string("body");
        p.onward.max_days = o->number("max_days", 3650.0, Range{0.0, 36525.0, false, true});
        p.onward.samples = static_cast<std::size_t>(o->number("samples", 4000.0, Range::closed(100.0, 1e6)));
        p.normalized["onward"] = {
            {"body", p.onward.body}, {"max_days", p.onward.max_days}, {"samples", p.onward.samples}};
    }
    if (auto o = r.optional_object("optimize")) {
        o->allow_only({"objective", "nodes", "population", "generations", "seed", "max_g_load",
                       "max_heat_flux_w_cm2", "reversal", "angle_of_attack_deg", "flight_path_angle_bounds_deg",
                       "theta_span_deg", "angle_of_attack_bounds_deg", "islands", "law", "altitude_bounds_m",
                       "exit_theta_bounds_deg", "modulate_alpha"});
        auto& op = p.optimize;
        op.enabled = true;
        json obj = "min_heliocentric_speed";
        if (o->has("objective") && o->raw("objective").is_object()) {
            const Reader ob = o->object("objective");
            ob.allow_only({"target_heliocentric_inclination_deg"});
            op.objective = "target_heliocentric_inclination";
            op.target_inclination_rad =
                ob.number("target_heliocentric_inclination_deg", Range::closed(0.0, 180.0)) * deg;
            obj = {{"target_heliocentric_inclination_deg", op.target_inclination_rad / deg}};
        } else {
            op.objective = o->choice("objective", "min_heliocentric_speed",
                                     {"min_heliocentric_speed", "max_heliocentric_speed",
                                      "max_velocity_bending", "max_inclination_change"});
            obj = op.objective;
        }
        op.nodes = o->whole("nodes", 5.0, Range::closed(2.0, 20.0));
        op.population = o->whole("population", 16.0, Range::closed(7.0, 1000.0));
        op.generations = o->whole("generations", 20.0, Range::closed(1.0, 10000.0));
        op.seed = static_cast<unsigned>(o->whole("seed", 1.0, Range::closed(0.0, 4294967295.0)));
        op.islands = o->whole("islands", 1.0, Range::closed(1.0, 64.0));
        check_limit(*o, "islands",
                    static_cast<double>(op.population) * static_cast<double>(op.generations + 1) * static_cast<double>(op.islands),
                    current_limits().max_evaluations, "population x (generations + 1) x islands; agad --max-evaluations");
        if (auto a = o->optional_number("angle_of_attack_deg", Range::closed(-90.0, 90.0)))
            op.alpha_rad = *a * deg;
        op.max_g_load = o->number("max_g_load", 15.0, Range::positive());
        op.max_heat_flux_w_m2 = o->number("max_heat_flux_w_cm2", 500.0, Range::positive()) * 1e4;
        json rn = json::object();
        if (auto rv = o->optional_object("reversal"))
            op.reversal = read_reversal(*rv, rn);
        else
            rn = reversal_json(op.reversal);
        p.normalized["optimize"] = {{"objective", obj},
                                    {"nodes", op.nodes},
                                    {"population", op.population},
                                    {"generations", op.generations},
                                    {"seed", op.seed},
                                    {"islands", op.islands},
                                    {"max_g_load", op.max_g_load},
                                    {"max_heat_flux_w_cm2", op.max_heat_flux_w_m2 * 1e-4},
                                    {"reversal", rn}};
        if (op.alpha_rad) p.normalized["optimize"]["angle_of_attack_deg"] = *op.alpha_rad / deg;
        op.theta_span_rad = o->number("theta_span_deg", 180.0, Range{0.0, 360.0, false, true}) * deg;
        p.normalized["optimize"]["theta_span_deg"] = op.theta_span_rad / deg;
        auto bounds = [&](const char* k, Range each) {
            const auto v = o->interval(k, each);
            if (v) p.normalized["optimize"][k] = {(*v)[0], (*v)[1]};
            return v;  // as given (deg or m)
        };
        auto radians = [](std::optional<std::array<double, 2>> b) -> std::optional<std::array<double, 2>> {
            if (b) return std::array<double, 2>{(*b)[0] * deg, (*b)[1] * deg};
            return std::nullopt;
        };
        op.fpa_bounds_rad = radians(bounds("flight_path_angle_bounds_deg", Range{-90.0, 0.0, false, false}));
        op.alpha_bounds_rad = radians(bounds("angle_of_attack_bounds_deg", Range::closed(-90.0, 90.0)));
        op.law = o->choice("law", "nodes", {"nodes", "altitude_hold"});
        p.normalized["optimize"]["law"] = op.law;
        if (op.law == "altitude_hold") {
            const auto h = bounds("altitude_bounds_m", Range::positive());
            if (!h)
                o->fail("altitude_bounds_m", "'spec.optimize.altitude_bounds_m' ([lowest, highest] in m) is required "
                                             "with \"law\": \"altitude_hold\"");
            op.altitude_bounds_m = *h;
            if (auto t = radians(bounds("exit_theta_bounds_deg", Range::closed(0.0, 360.0))))
                op.exit_theta_bounds_rad = *t;
            else
                op.exit_theta_bounds_rad = {0.0, op.theta_span_rad};
            p.normalized["optimize"]["exit_theta_bounds_deg"] = {op.exit_theta_bounds_rad[0] / deg,
                                                                 op.exit_theta_bounds_rad[1] / deg};
            op.modulate_alpha = o->boolean("modulate_alpha", false);
            p.normalized["optimize"]["modulate_alpha"] = op.modulate_alpha;
            if (op.modulate_alpha && !op.alpha_bounds_rad)
                o->fail("modulate_alpha", "'spec.optimize.modulate_alpha' needs 'spec.optimize.angle_of_attack_bounds_deg' "
                                          "(the range α moves in)");
        } else {
            for (const char* k : {"altitude_bounds_m", "exit_theta_bounds_deg", "modulate_alpha"})
                if (o->has(k)) o->fail(k, "'" + o->field(k) + "' applies to \"law\": \"altitude_hold\" only");
        }
        if (op.alpha_bounds_rad && op.alpha_rad)
            o->fail("angle_of_attack_bounds_deg", "give either 'spec.optimize.angle_of_attack_deg' or "
                                                  "'spec.optimize.angle_of_attack_bounds_deg', not both");
    }
    json n = p.normalized.is_object() ? p.normalized : json::object();
    n["arrival"] = p.arrival;
    n["targeting"] = tn;
    n["patching"] = p.patching;
    n["outputs"] = on;
    p.normalized = n;
    return p;
}

// A simulate spec for one pass: the patch spec's pass keys, the entry epoch and state.
json simulate_spec_for(const json& spec, double epoch_tdb_s, const State& entry,
                       const std::string& ephemeris_override) {
    json s = json::object();
    for (const char* k : pass_keys)
        if (spec.contains(k)) s[k] = spec[k];
    if (!ephemeris_override.empty()) s["ephemeris"] = ephemeris_override;
    s["epoch"] = epoch_tdb_s;
    s["initial_state"] = {{"position_m", vec(entry.head<3>())}, {"velocity_mps", vec(entry.tail<3>())}};
    return s;
}

// Issue 14: what a launch-window map (a sweep of lambert arrivals over departure x arrival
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
        w["aga_benefit_mps"] = summary["delta_speed_aga_mps"].get<double>() - summary["delta_speed_ga_mps"].get<double>();
    if (summary.contains("onward")) {
        const json& o = summary["onward"];
        if (o["ga"].is_object() && o["aga"].is_object())
            w["onward_days_saved"] =
                o["ga"]["time_of_flight_days"].get<double>() - o["aga"]["time_of_flight_days"].get<double>();
    }
    return w;
}

json validate_patch(const json& spec) {
    const eph::Ephemeris& e = builtin_ephemeris();
    PatchSpec p = read_patch_keys(spec, e);
    // The pass keys through the simulate reader, with a placeholder entry far above the body
    // (the real one comes from the targeting at run time) and the built-in ephemeris (kernels
    // are only known to the runner).
    const auto body = spec.contains("body") && spec["body"].is_string()
                          ? builtin_body(spec["body"].get<std::string>())
                          : std::optional<BodyConstants>{};
    State dummy = State::Zero();
    dummy[0] = body ? 10.0 * body->radius_m : 1e12;
    dummy[4] = 1.0;
    const std::string choice = spec.value("ephemeris", std::string("auto"));
    const SimulateSpec ss = read_simulate_spec(simulate_spec_for(spec, 0.0, dummy, "builtin"), "spec",
                                               !p.optimize.enabled, nullptr);
    // An entry_state arrival's initial state is checked now (a 400, not a failed job).
    if (p.arrival_type == "entry_state") {
        json sim = simulate_spec_for(spec, 0.0, dummy, "builtin");
        sim["initial_state"] = spec["arrival"]["initial_state"];
        try {
            read_simulate_spec(sim, "spec", !p.optimize.enabled, nullptr);
        } catch (const ValidationError& ex) {
            std::string f = ex.field();
            if (f.rfind("spec.initial_state", 0) == 0) f = "spec.arrival" + f.substr(4);
            throw ValidationError(f, ex.what());
        }
    }
    json n = ss.normalized;
    n.erase("initial_state");
    n.erase("epoch");
    n["ephemeris"] = choice;
    for (auto it = p.normalized.begin(); it != p.normalized.end(); ++it) n[it.key()] = it.value();
    return n;
}

struct Heliocentric {
    State ecl;  // ECLIPJ2000 wrt the Sun
    State j2000;
};

json heliocentric_json(const Heliocentric& h, double mu_sun) {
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

std::string upper(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

// CCSDS 502.0-B-2 Orbit Ephemeris Message in KVN: km, km/s, TDB, EME2000 about the body.
std::string oem_kvn(const std::vector<eph::StateSample>& samples, const std::string& body, int id) {
    auto cal = [](double et) { return eph::format_calendar(eph::j2000_seconds_to_calendar(et), 6); };
    std::ostringstream os;
    os << "CCSDS_OEM_VERS = 2.0\nCOMMENT aga patch job: the AGA pass, planetocentric, J2000 axes\n"
       << "CREATION_DATE = " << cal(samples.front().et_tdb_s) << "\nORIGINATOR = aga\n\nMETA_START\n"
       << "OBJECT_NAME = AGA VEHICLE\nOBJECT_ID = " << id << "\nCENTER_NAME = " << upper(body)
       << "\nREF_FRAME = EME2000\nTIME_SYSTEM = TDB\nSTART_TIME = " << cal(samples.front().et_tdb_s)
       << "\nSTOP_TIME = " << cal(samples.back().et_tdb_s) << "\nMETA_STOP\n\n";
    char buf[256];
    for (const auto& s : samples) {
        std::snprintf(buf, sizeof buf, "%s %.9f %.9f %.9f %.12f %.12f %.12f\n", cal(s.et_tdb_s).c_str(),
                      s.position_m.x() * 1e-3, s.position_m.y() * 1e-3, s.position_m.z() * 1e-3,
                      s.velocity_mps.x() * 1e-3, s.velocity_mps.y() * 1e-3, s.velocity_mps.z() * 1e-3);
        os << buf;
    }
    return os.str();
}

JobOutput run_patch(const json& spec_in, const JobContext& ctx) {
    const json spec = validate_patch(spec_in);
    const std::string choice = spec["ephemeris"].get<std::string>();
    // The job context's kernels, else the ones the program loaded at start-up.
    const auto process_default = default_ephemeris();
    const eph::Ephemeris* loaded = ctx.ephemeris ? ctx.ephemeris : process_default.get();
    if (choice == "kernels" && !(loaded && loaded->has_spk()))
        throw ValidationError("spec.ephemeris",
                              "'spec.ephemeris' = 'kernels' but no SPK kernels are loaded (start agad or aga "
                              "with --kernels PATH)");
    const eph::Ephemeris& e = (choice != "builtin" && loaded) ? *loaded : builtin_ephemeris();
    const auto mode = choice == "builtin" ? eph::EphemerisMode::builtin : eph::EphemerisMode::automatic;
    const PatchSpec p = read_patch_keys(spec, e);
    const Reader r(spec, "spec");
    const Reader a = r.object("arrival");
    ctx.report(0.0);

    // The body: its constants, NAIF id, spin axis.
    const SimulateSpec probe = read_simulate_spec(
        simulate_spec_for(spec, 0.0, (State() << 1e13, 0, 0, 0, 1, 0).finished(), "builtin"), "spec",
        !p.optimize.enabled, nullptr);
    const BodyConstants body = probe.settings.body;
    const double mu = body.mu_m3_s2;
    const double mu_sun = builtin_body("Sun")->mu_m3_s2;
    const int body_id = body.naif_id;
    std::string sources;
    auto note_source = [&](const std::string& s) {
        if (sources.find(s) == std::string::npos) sources += (sources.empty() ? "" : ", ") + s;
    };
    // Planet wrt Sun, J2000; ephemeris errors name the field whose epoch is at fault.
    auto planet = [&](int id, double et, const std::string& field) {
        try {
            const eph::State st = e.state(id, 10, et, 1, mode);
            note_source(st.source);
            State s;
            s << st.position_m, st.velocity_mps;
            return s;
        } catch (const eph::EphemerisError& ex) {
            throw ValidationError(field, std::string("ephemeris: ") + ex.what() +
                                             (loaded && loaded->has_spk() && choice == "auto"
                                                  ? " (kernels are loaded, so the built-in ephemeris is not "
                                                    "used; set \"ephemeris\": \"builtin\" to use it)"
                                                  : ""));
        }
    };
    auto c_pci = [&](double et) { return e.body_equator_inertial(body_id, et); };  // J2000 -> PCI(et)
    const Mat3 ecl = patch::ecliptic_from_j2000();

    const double epoch = epoch_of(a, "epoch", e);
    const std::string epoch_field = "spec.arrival.epoch";
    const Vec3 pole = c_pci(epoch).transpose() * Vec3::UnitZ();  // spin axis in J2000
    const State planet_at_epoch = planet(body_id, epoch, epoch_field);
    const double soi = patch::sphere_of_influence_m(planet_at_epoch.head<3>().norm(), mu, mu_sun);

    // 1. The arrival as a planetocentric J2000 approach: V-infinity, B-plane, closest approach.
    Vec3 v_inf;
    double b_angle = 0.0, b_mag = NAN, t_ca = epoch;
    std::optional<State> given_entry;  // entry_state arrival flown as it is
    double given_entry_epoch = epoch;
    json arrival_out = json::object();
    auto from_planetocentric = [&](const State& rel_j2000, double et, const std::string& field) {
        const auto bp = patch::b_plane_from_state(rel_j2000, mu, pole);
        if (!bp)
            throw ValidationError(field, "the arrival is not a hyperbola about " + body.name +
                                             " (V-infinity too small: energy " +
                                             std::to_string(0.5 * rel_j2000.tail<3>().squaredNorm() -
                                                            mu / rel_j2000.head<3>().norm()) +
                                             " J/kg)");
        v_inf = bp->v_inf_mps;
        b_angle = bp->angle_rad;
        b_mag = bp->b_m;
        const double rn = rel_j2000.head<3>().norm();
        const bool before = rel_j2000.head<3>().dot(rel_j2000.tail<3>()) < 0.0;
        const double tp = patch::hyperbolic_time_from_periapsis(mu, bp->v_inf, bp->periapsis_radius_m,
                                                                std::max(rn, bp->periapsis_radius_m), before);
        t_ca = et - tp;
    };
    if (p.arrival_type == "entry_state") {
        json sim = simulate_spec_for(spec, epoch, State::Zero(), "builtin");
        sim["initial_state"] = spec["arrival"]["initial_state"];
        SimulateSpec ss;
        try {
            ss = read_simulate_spec(sim, "spec", !p.optimize.enabled, nullptr);
        } catch (const ValidationError& ex) {
            std::string f = ex.field();
            if (f.rfind("spec.initial_state", 0) == 0) f = "spec.arrival" + f.substr(4);
            throw ValidationError(f, ex.what());
        }
        const State pci = ss.settings.initial_state;
        const State j2 = patch::rotate_state(c_pci(epoch).transpose(), pci);
        from_planetocentric(j2, epoch, "spec.arrival.initial_state");
        given_entry = pci;
    } else if (p.arrival_type == "heliocentric") {
        State sc = State::Zero();
        sc << vec3_of(a, "position_m"), vec3_of(a, "velocity_mps");
        if (p.arrival["frame"] == "ECLIPJ2000") sc = patch::rotate_state(ecl.transpose(), sc);
        const State rel = sc - planet_at_epoch;
        arrival_out["distance_from_body_m"] = rel.head<3>().norm();
        if (rel.head<3>().norm() < soi) {
            from_planetocentric(rel, epoch, "spec.arrival.velocity_mps");
        } else {
            // Outside the sphere of influence only the relative velocity counts (zero-radius
            // patched conic, closest approach at the given epoch).
            v_inf = rel.tail<3>();
        }
    } else if (p.arrival_type == "v_infinity") {
        v_inf = vec3_of(a, "v_inf_mps");
        if (p.arrival["frame"] == "ECLIPJ2000") v_inf = ecl.transpose() * v_inf;
        b_angle = p.arrival["b_plane_angle_deg"].get<double>() * deg;
    } else if (p.arrival_type == "spk") {
        const json& tj = spec["arrival"]["target"];
        eph::State st;
        try {
            if (!loaded || !loaded->has_spk())
                throw ValidationError("spec.arrival.target",
                                      "an 'spk' arrival needs kernels (run agad or aga with --kernels PATH)");
            const std::string target = tj.is_string() ? tj.get<std::string>() : std::to_string(tj.get<int>());
            st = loaded->state(target, std::to_string(body_id), epoch, "J2000", eph::EphemerisMode::kernels);
        } catch (const eph::EphemerisError& ex) {
            throw ValidationError(epoch_field, std::string("ephemeris: ") + ex.what());
        }
        note_source(st.source);
        State rel;
        rel << st.position_m, st.velocity_mps;
        if (rel.head<3>().norm() > soi)
            throw ValidationError(epoch_field, "the spacecraft is " + std::to_string(rel.head<3>().norm()) +
                                                   " m from " + body.name +
                                                   ", outside its sphere of influence (" +
                                                   std::to_string(soi) + " m)");
        if (rel.head<3>().dot(rel.tail<3>()) >= 0.0)
            throw ValidationError(
                epoch_field,
                "the spacecraft is already past closest approach at this epoch; give an epoch before it");
        from_planetocentric(rel, epoch, "spec.arrival.target");
        arrival_out["spacecraft_state_j2000"] = {{"position_m", vec(rel.head<3>())},
                                                 {"velocity_mps", vec(rel.tail<3>())}};
    } else {  // lambert
        const std::string dep = spec["arrival"]["departure_body"].get<std::string>();
        int dep_id = 0;
        try {
            dep_id = e.body_id(dep);
        } catch (const eph::EphemerisError& ex) {
            throw ValidationError("spec.arrival.departure_body", ex.what());
        }
        const double t0 = epoch_of(a, "departure_epoch", e);
        const State s0 = patch::rotate_state(ecl, planet(dep_id, t0, "spec.arrival.departure_epoch"));
        const State s1 = patch::rotate_state(ecl, planet_at_epoch);
        const int n = p.arrival["revolutions"].get<int>();
        std::vector<patch::LambertSolution> sols;
        try {
            sols = patch::solve_lambert(s0.head<3>(), s1.head<3>(), epoch - t0, mu_sun,
                                        p.arrival["retrograde"].get<bool>(), n);
        } catch (const std::exception& ex) {
            throw ValidationError("spec.arrival", std::string("Lambert: ") + ex.what());
        }
        const patch::LambertSolution* sol = nullptr;
        for (const auto& s : sols) {
            if (s.revolutions != n) continue;
            if (!sol || n == 0)
                sol = &s;
            else if (p.arrival["branch"] == "right")
                sol = &s;  // the second of the pair
        }
        if (!sol)
            throw ValidationError(
                "spec.arrival.revolutions",
                "no " + std::to_string(n) + "-revolution Lambert solution for this time of flight");
        v_inf = ecl.transpose() * (sol->v2_mps - s1.tail<3>());
        arrival_out["lambert"] = {{"departure_v_inf_mps", (sol->v1_mps - s0.tail<3>()).norm()},
                                  {"arrival_v_inf_mps", (sol->v2_mps - s1.tail<3>()).norm()},
                                  {"departure_velocity_ecliptic_mps", vec(sol->v1_mps)},
                                  {"arrival_velocity_ecliptic_mps", vec(sol->v2_mps)},
                                  {"revolutions", sol->revolutions},
                                  {"time_of_flight_s", epoch - t0}};
    }
    if (!(v_inf.norm() > 1.0))
        throw ValidationError("spec.arrival", "V-infinity of " + std::to_string(v_inf.norm()) +
                                                  " m/s is too small for a hyperbolic pass");

    // 2. Targeting: keep or set V-infinity and the B-plane angle; entry by flight-path angle at
    // the interface or by periapsis altitude.
    const json& tg = spec["targeting"];
    const bool retarget = tg.contains("v_inf_mps") || tg.contains("b_plane_angle_deg") ||
                          tg.contains("periapsis_altitude_m") || tg.contains("flight_path_angle_deg") ||
                          tg.contains("interface_altitude_m") || !given_entry;
    double interface_alt =
        tg.contains("interface_altitude_m") ? tg["interface_altitude_m"].get<double>() : NAN;
    if (given_entry && std::isnan(interface_alt))
        interface_alt =
            flight_parameters(*given_entry, 0.0, body.rotation_rate_rad_s, body.radius_m).altitude_m;
    const double ri = body.radius_m + interface_alt;
    if (ri >= soi)
        throw ValidationError("spec.targeting.interface_altitude_m",
                              "the interface altitude " + std::to_string(interface_alt) +
                                  " m is above the sphere of influence of " + body.name + " (" +
                                  std::to_string(soi - body.radius_m) + " m altitude)");
    if (tg.contains("v_inf_mps")) v_inf = v_inf.normalized() * tg["v_inf_mps"].get<double>();
    if (tg.contains("b_plane_angle_deg")) b_angle = tg["b_plane_angle_deg"].get<double>() * deg;

    // The entry for the targeting (or, with `fpa_override`, for that flight-path angle relative to
    // the rotating atmosphere at the interface, keeping V-infinity and the B-plane angle: the
    // embedded optimisation's first decision variable).
    struct Entry {
        State j2000;
        double epoch = NAN;
        BPlane bplane;
        double fpa_inertial = NAN;
    };
    auto target = [&](std::optional<double> fpa_override, const std::string& override_field) {
        Entry en;
        if (given_entry && !retarget && !fpa_override) {
            en.epoch = given_entry_epoch;
            en.j2000 = patch::rotate_state(c_pci(epoch).transpose(), *given_entry);
            en.bplane = *patch::b_plane_from_state(en.j2000, mu, pole);
            return en;
        }
        patch::EntryTarget t;
        t.interface_radius_m = ri;
        t.rotation_rate_rad_s = body.rotation_rate_rad_s;
        std::string field = "spec.targeting";
        if (fpa_override) {
            t.mode = patch::EntryTarget::Mode::flight_path_angle_rotating;
            t.value = *fpa_override;
            field = override_field;
        } else if (tg.contains("periapsis_altitude_m")) {
            t.mode = patch::EntryTarget::Mode::periapsis_altitude;
            t.value = body.radius_m + tg["periapsis_altitude_m"].get<double>();
            field += ".periapsis_altitude_m";
        } else if (tg.contains("flight_path_angle_deg")) {
            t.mode = tg["velocity_frame"] == "inertial"
                         ? patch::EntryTarget::Mode::flight_path_angle_inertial
                         : patch::EntryTarget::Mode::flight_path_angle_rotating;
            t.value = tg["flight_path_angle_deg"].get<double>() * deg;
            field += ".flight_path_angle_deg";
        } else if (std::isfinite(b_mag)) {  // keep |B| of the arrival
            t.mode = patch::EntryTarget::Mode::periapsis_altitude;
            t.value = patch::periapsis_for_impact_parameter(b_mag, v_inf.norm(), mu);
            field = "spec.targeting";
            if (t.value > ri)
                throw ValidationError(
                    field, "the arrival's periapsis altitude " + std::to_string(t.value - body.radius_m) +
                               " m is above the interface altitude " + std::to_string(interface_alt) +
                               " m: set spec.targeting.periapsis_altitude_m or flight_path_angle_deg to "
                               "enter the atmosphere");
        } else {
            throw ValidationError("spec.targeting",
                                  "this arrival defines no B-plane offset: give "
                                  "spec.targeting.periapsis_altitude_m or flight_path_angle_deg");
        }
        if (t.mode == patch::EntryTarget::Mode::periapsis_altitude && t.value <= body.radius_m)
            throw ValidationError(field, "the periapsis is below the surface of " + body.name);
        patch::EntryResult er;
        try {
            er = patch::target_entry(v_inf, b_angle, mu, pole, t);
        } catch (const std::invalid_argument& ex) {
            throw ValidationError(field, std::string("targeting: ") + ex.what());
        }
        en.bplane = er.b_plane;
        en.fpa_inertial = er.flight_path_angle_inertial_rad;
        en.j2000 = er.entry_state;
        en.epoch = t_ca - er.time_to_periapsis_s;
        return en;
    };
    if (given_entry && !retarget) {
        // The closest approach of the given entry's conic.
        const Entry en = target(std::nullopt, "");
        const double tp = patch::hyperbolic_time_from_periapsis(
            mu, en.bplane.v_inf, en.bplane.periapsis_radius_m,
            std::max(en.j2000.head<3>().norm(), en.bplane.periapsis_radius_m), true);
        t_ca = en.epoch - tp;
    }
    const auto& op = p.optimize;
    const std::string fpa_field = "spec.optimize.flight_path_angle_bounds_deg";
    if (op.enabled && op.fpa_bounds_rad) {
        // Both ends of the range must be reachable entries (a 400 naming the field, not a job
        // that silently searches a smaller range).
        target((*op.fpa_bounds_rad)[0], fpa_field);
        target((*op.fpa_bounds_rad)[1], fpa_field);
    }
    Entry entry = target(std::nullopt, "");
    ctx.report(0.1);
    ctx.check_cancel();

    // 3. The passes, in the planetocentric inertial frame frozen at the entry epoch.
    auto pass_spec = [&](const Entry& en) {
        const State pci = patch::rotate_state(c_pci(en.epoch), en.j2000);
        SimulateSpec s = read_simulate_spec(simulate_spec_for(spec, en.epoch, pci, ""), "spec", !op.enabled, loaded);
        if (!s.ephemeris_source.empty()) note_source(s.ephemeris_source);
        return s;
    };
    auto fly = [&](SimulateSpec& s) { return fly_pass(s, ctx); };
    json optimisation;
    std::optional<ControlSpec> optimised_control;
    if (op.enabled) {
        // Decision variables: [the entry flight-path angle relative to the rotating atmosphere,
        // when `flight_path_angle_bounds_deg` is given: each candidate is targeted again with the
        // same V-infinity and B-plane angle] + the bank magnitudes at nodes equally spaced in the
        // atmospheric bending angle (Section 7.1; the seed optimises both, Section 7.4). Objective
        // from the outgoing asymptote patched at the planet at closest approach; the graded
        // penalty of the planner (Sections 7.7-7.8) for the g and heat-flux limits and for passes
        // that do not leave.
        const SimulateSpec base = pass_spec(entry);
        // A candidate with its own entry angle is flown in its own frame (frozen at its entry
        // epoch, as the final pass is); only a Sun perturbation, when on, keeps the nominal entry
        // epoch's position table (the entry epochs differ by seconds). The chosen pass is flown
        // again from a spec read for its own entry, so the reported result is exact.
        const Mat3 c0_to_j2000 = c_pci(entry.epoch).transpose();
        const State pl_ca = planet(body_id, t_ca, epoch_field);
        SimulationSettings base_sim = base.settings;
        base_sim.record_trajectory = false;
        base_sim.cancelled = nullptr;
        std::atomic<bool> stop{false};
        std::atomic<long> evals{0};
        // The angle of attack: the spec's, else the vehicle model's (the waverider's
        // "angle_of_attack", or its maximum L/D), else 0.
        double alpha = 0.0;
        if (op.alpha_rad) {
            alpha = *op.alpha_rad;
        } else if (spec["vehicle"]["aerodynamics"].contains("angle_of_attack") &&
                   spec["vehicle"]["aerodynamics"]["angle_of_attack"].is_number()) {
            alpha = spec["vehicle"]["aerodynamics"]["angle_of_attack"].get<double>() * deg;
        } else if (auto m = base.settings.vehicle.aerodynamics->alpha_at_max_lift_to_drag_rad()) {
            alpha = *m;
        }
        // x = [γ (if optimised)] [α (if optimised)] then the law's variables: bank nodes (deg), or the
        // hold altitude (m) and the exit bending angle (deg).
        const std::size_t alpha_index = op.fpa_bounds_rad ? 1 : 0;
        const bool alpha_variable = op.alpha_bounds_rad && !op.modulate_alpha;
        const std::size_t first_law = alpha_index + (alpha_variable ? 1 : 0);
        const bool hold = op.law == "altitude_hold";
        const std::size_t n_law = hold ? 2 : op.nodes;
        const double total = static_cast<double>(op.islands * op.population * (op.generations + 1));
        auto control_of = [&](const std::vector<double>& x) {
            ControlSpec cs = base.control;
            cs.alpha_rad = alpha_variable ? x[alpha_index] * deg : alpha;
            cs.alpha_max_ld = false;
            cs.reversal = op.reversal;
            if (hold) {
                cs.type = "altitude_hold";
                cs.hold = {};
                cs.hold.altitude_m = x[first_law];
                cs.hold.exit_theta_rad = x[first_law + 1] * deg;
                cs.hold.alpha_rad = cs.alpha_rad;
                cs.hold.reversal = op.reversal;
                cs.hold.max_altitude_error_m = default_scale_height(base.settings);
                if (op.modulate_alpha) {
                    cs.hold.modulate_alpha = true;
                    cs.hold.alpha_min_rad = (*op.alpha_bounds_rad)[0];
                    cs.hold.alpha_max_rad = (*op.alpha_bounds_rad)[1];
                }
            } else {
                cs.type = "nodes";
                cs.nodes = {};
                cs.nodes.theta_rad = guidance::NodeProfile::default_theta_rad(op.nodes);
                for (double& t : cs.nodes.theta_rad) t *= op.theta_span_rad / constants::pi;
                for (std::size_t k = first_law; k < x.size(); ++k) cs.nodes.bank_rad.push_back(x[k] * deg);
                cs.nodes.alpha_constant_rad = cs.alpha_rad;
            }
            return cs;
        };
        // One island's objective, with its own copy of the pass settings (islands run in threads).
        auto objective_for = [&](SimulationSettings& sim) {
          return [&](const std::vector<double>& x) {
            if (stop.load()) return 1e12;
            ++evals;
            Mat3 to_j2000_c = c0_to_j2000;
            if (op.fpa_bounds_rad) {
                try {
                    const Entry en = target(x[0] * deg, fpa_field);
                    // The candidate's own frame (frozen at its entry epoch), as the final pass has.
                    const Mat3 c = c_pci(en.epoch);
                    sim.initial_state = patch::rotate_state(c, en.j2000);
                    to_j2000_c = c.transpose();
                } catch (const ValidationError&) {
                    return 1e9;  // not reachable (cannot happen inside checked bounds; kept safe)
                }
            }
            PassSummary ps;
            try {
                const auto controller = make_controller(control_of(x), sim);
                ps = simulate(sim, *controller).summary;
            } catch (const std::exception&) {
                return 1e9;
            }
            double pen = std::max(0.0, ps.max_g_load / op.max_g_load - 1.0) +
                         std::max(0.0, ps.max_heat_flux_w_m2 / op.max_heat_flux_w_m2 - 1.0);
            const Conic& c = ps.conic_out;
            const bool leaves = ps.exit_reason == ExitReason::exited_atmosphere && c.hyperbolic();
            if (!leaves) return 1e6 * (2.0 + pen);
            const Vec3 v = pl_ca.tail<3>() + to_j2000_c * (c.v_inf_mps * outgoing_asymptote(c));
            double f = 0.0, scale = 1.0;
            if (op.objective == "min_heliocentric_speed")
                f = v.norm(), scale = 1e4;
            else if (op.objective == "max_heliocentric_speed")
                f = -v.norm(), scale = 1e4;
            else if (op.objective == "max_velocity_bending")
                f = -ps.velocity_bending_rad / deg, scale = 180.0;
            else if (op.objective == "max_inclination_change")
                f = -std::abs(c.inclination_rad - ps.conic_in.inclination_rad) / deg, scale = 180.0;
            else {
                State h;
                h << pl_ca.head<3>(), v;
                f = std::abs(patch::elements_from_state(patch::rotate_state(ecl, h), mu_sun).inclination_rad -
                             op.target_inclination_rad) /
                    deg;
                scale = 180.0;
            }
            return f + scale * pen;
          };
        };
        std::vector<double> lo(first_law + n_law, 0.0), hi(first_law + n_law, 180.0);
        if (hold) {
            lo[first_law] = op.altitude_bounds_m[0];
            hi[first_law] = op.altitude_bounds_m[1];
            lo[first_law + 1] = op.exit_theta_bounds_rad[0] / deg;
            hi[first_law + 1] = op.exit_theta_bounds_rad[1] / deg;
        }
        if (op.fpa_bounds_rad) {
            lo[0] = (*op.fpa_bounds_rad)[0] / deg;
            hi[0] = (*op.fpa_bounds_rad)[1] / deg;
        }
        if (alpha_variable) {
            lo[alpha_index] = (*op.alpha_bounds_rad)[0] / deg;
            hi[alpha_index] = (*op.alpha_bounds_rad)[1] / deg;
        }
        // Islands: independent SADE runs with seeds seed, seed+1, ... in a pool of threads; the best
        // champion wins (ties: the lowest seed), so the answer does not depend on the thread count.
        std::vector<planning::ScalarResult> results(op.islands);
        std::vector<std::exception_ptr> failures(op.islands);
        std::atomic<std::size_t> next{0};
        auto worker = [&] {
            for (std::size_t k; (k = next.fetch_add(1)) < op.islands;) {
                SimulationSettings sim = base_sim;
                auto f = objective_for(sim);
                try {
                    results[k] = planning::minimise_sade(f, lo, hi, op.population, op.generations,
                                                         op.seed + static_cast<unsigned>(k));
                } catch (...) {
                    failures[k] = std::current_exception();
                }
            }
        };
        {
            const std::size_t hw = std::max(1u, std::thread::hardware_concurrency());
            std::vector<std::thread> pool;
            for (std::size_t t = 0; t < std::min(hw, op.islands); ++t) pool.emplace_back(worker);
            // The job's callbacks from this thread only (as montecarlo does).
            // Each worker's last fetch_add (the one past the end) marks it done.
            while (next.load() < op.islands + pool.size()) {
                if (!stop.load() && ctx.cancelled && ctx.cancelled()) stop = true;
                ctx.report(0.1 + 0.8 * std::min(1.0, static_cast<double>(evals.load()) / total));
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
            }
            for (auto& t : pool) t.join();
        }
        if (stop) throw Cancelled();
        for (const auto& e : failures)
            if (e) std::rethrow_exception(e);
        std::size_t best_k = 0;
        for (std::size_t k = 1; k < results.size(); ++k)
            if (results[k].f < results[best_k].f) best_k = k;
        const planning::ScalarResult& best = results[best_k];
        const ControlSpec cs = control_of(best.x);
        optimised_control = cs;
        json control;
        if (hold) {
            control = altitude_hold_json(cs.hold);        } else {
            json theta = json::array(), bank = json::array();
            for (double t : cs.nodes.theta_rad) theta.push_back(t / deg);
            for (double b : cs.nodes.bank_rad) bank.push_back(b / deg);
            control = {{"type", "nodes"},
                       {"bank_deg", bank},
                       {"theta_deg", theta},
                       {"angle_of_attack_deg", cs.alpha_rad / deg},
                       {"reversal", reversal_json(op.reversal)}};
        }
        json islands = json::array();
        for (std::size_t k = 0; k < results.size(); ++k)
            islands.push_back({{"seed", op.seed + k}, {"objective_value", results[k].f}});
        optimisation = {{"objective", op.objective},
                        {"objective_value", best.f},
                        {"evaluations", evals.load()},
                        {"islands", islands},
                        {"seed", op.seed + best_k},
                        {"control", control}};
        if (op.fpa_bounds_rad) {
            entry = target(best.x[0] * deg, fpa_field);
            optimisation["flight_path_angle_deg"] = best.x[0];
            // The same entry as a targeting block a later patch job can use as it is.
            optimisation["targeting"] = {{"interface_altitude_m", interface_alt},
                                         {"v_inf_mps", v_inf.norm()},
                                         {"b_plane_angle_deg", b_angle / deg},
                                         {"flight_path_angle_deg", best.x[0]},
                                         {"velocity_frame", "rotating"}};
        }
    }
    // Both passes from the (chosen) entry: the AGA with the control, the GA with the atmosphere
    // off (the seed's GA of Section 8.1).
    SimulateSpec aga = pass_spec(entry);
    if (optimised_control) aga.control = *optimised_control;
    SimulateSpec ga = without_atmosphere(aga);
    const double entry_epoch = entry.epoch;
    const State& entry_j2000 = entry.j2000;
    const BPlane& bplane = entry.bplane;
    const double fpa_inertial = entry.fpa_inertial;
    const Mat3 c_entry = c_pci(entry_epoch);
    const State entry_pci = patch::rotate_state(c_entry, entry_j2000);
    const Mat3 to_j2000 = c_entry.transpose();
    // Progress never goes back: the embedded optimisation ends at 0.9, so the two passes take
    // 0.9 .. 0.95 and the patching and result document the rest.
    const SimulationResult rg = fly(ga);
    ctx.report(0.92);
    const SimulationResult ra = fly(aga);
    ctx.report(0.95);

    // 4. Out: V-infinity after, patched at the planet or propagated to the sphere of influence.
    const Heliocentric before_h = [&] {
        Heliocentric h;
        if (p.patching == "planet") {
            const State pl = planet(body_id, t_ca, epoch_field);
            h.j2000 = pl;
            h.j2000.tail<3>() += v_inf;
        } else {
            const double tin =
                patch::hyperbolic_time_from_periapsis(mu, bplane.v_inf, bplane.periapsis_radius_m, soi, true);
            const State rel = patch::propagate_kepler(entry_j2000, mu, (t_ca + tin) - entry_epoch);
            h.j2000 = planet(body_id, t_ca + tin, "spec.patching") + rel;
        }
        h.ecl = patch::rotate_state(ecl, h.j2000);
        return h;
    }();
    struct After {
        bool ok = false;
        Vec3 v_inf_j2000;
        Heliocentric h;
        double epoch = NAN;
    };
    auto after = [&](const SimulationResult& res) {
        After o;
        const Conic& c = res.summary.conic_out;
        if (!c.hyperbolic() || res.summary.exit_reason == ExitReason::impact) return o;
        o.ok = true;
        o.v_inf_j2000 = to_j2000 * (c.v_inf_mps * outgoing_asymptote(c));
        const double t_end = entry_epoch + res.summary.duration_s;
        if (p.patching == "planet") {
            // Zero-radius patch at the same planet state as the arrival, so that the difference
            // between GA and AGA is the atmosphere's alone.
            o.epoch = t_ca;
            o.h.j2000 = planet(body_id, t_ca, epoch_field);
            o.h.j2000.tail<3>() += o.v_inf_j2000;
        } else {
            const State fin = patch::rotate_state(to_j2000, res.final_state);
            const double r0 = fin.head<3>().norm();
            double dt = 0.0;
            if (r0 < soi) {
                const double rp = c.periapsis_radius_m;
                dt = patch::hyperbolic_time_from_periapsis(mu, c.v_inf_mps, rp, soi, false) -
                     patch::hyperbolic_time_from_periapsis(mu, c.v_inf_mps, rp, std::max(r0, rp),
                                                           fin.head<3>().dot(fin.tail<3>()) < 0);
            }
            const State rel = patch::propagate_kepler(fin, mu, dt);
            o.epoch = t_end + dt;
            o.h.j2000 = planet(body_id, o.epoch, "spec.patching") + rel;
        }
        o.h.ecl = patch::rotate_state(ecl, o.h.j2000);
        return o;
    };
    const After ag = after(rg), aa = after(ra);

    auto cal = [&](double et) {
        return eph::format_calendar(eph::j2000_seconds_to_calendar(et), 3) + " TDB";
    };
    // 4b. Onward: each heliocentric state after the swing-by, as a conic about the Sun, against the
    // next body's ephemeris.
    json onward_j;
    if (p.onward.enabled) {
        int next_id = 0;
        try {
            next_id = e.body_id(p.onward.body);
        } catch (const eph::EphemerisError& ex) {
            throw ValidationError("spec.onward.body", ex.what());
        }
        const auto next_const = builtin_body(p.onward.body);
        if (!next_const)
            throw ValidationError("spec.onward.body", "'spec.onward.body' = '" + p.onward.body +
                                                          "': no gravitational parameter known for it");
        onward_j = {{"body", p.onward.body},
                    {"propagated", "two-body about the Sun from the patched state (no planetary perturbations)"}};
        auto leg = [&](const After& o) -> json {
            if (!o.ok) return nullptr;
            const double t0 = o.epoch;
            auto next = [&](double t) { return planet(next_id, t0 + t, "spec.onward.max_days"); };
            const double soi_next = patch::sphere_of_influence_m(next(0.0).head<3>().norm(), next_const->mu_m3_s2, mu_sun);
            const patch::OnwardResult res =
                patch::onward_closest_approach(o.h.j2000, mu_sun, next, p.onward.max_days * 86400.0, soi_next,
                                               p.onward.samples);
            json j = {{"closest_approach_epoch_tdb_s", t0 + res.closest_time_s},
                      {"closest_approach_epoch", cal(t0 + res.closest_time_s)},
                      {"time_of_flight_days", res.closest_time_s / 86400.0},
                      {"closest_distance_m", res.closest_distance_m},
                      {"relative_speed_mps", res.relative_speed_mps},
                      {"sphere_of_influence_m", soi_next},
                      {"enters_sphere_of_influence", res.enters_soi}};
            if (res.enters_soi) {
                j["soi_entry_epoch_tdb_s"] = t0 + res.soi_entry_time_s;
                j["soi_entry_epoch"] = cal(t0 + res.soi_entry_time_s);
                j["state_at_soi_entry_j2000"] = {{"position_m", vec(res.relative_state_at_soi.head<3>())},
                                                 {"velocity_mps", vec(res.relative_state_at_soi.tail<3>())}};
            }
            return j;
        };
        onward_j["ga"] = leg(ag);
        onward_j["aga"] = leg(aa);
    }

    // 5. The result.
    const json sg = summary_json(rg.summary, body.name), sa = summary_json(ra.summary, body.name);
    const json before_j = heliocentric_json(before_h, mu_sun);
    json helio = {
        {"frame", "ECLIPJ2000"},
        {"patched",
         p.patching == "planet"
             ? "at the planet (zero-radius sphere of influence, planet state at closest approach)"
             : "propagated conically to the sphere of influence and added to the planet's state there"},
        {"before", before_j}};
    auto delta = [&](const After& o, const char* key_s, const char* key_i, const char* name) {
        if (!o.ok) {
            helio[name] = nullptr;
            helio[key_s] = nullptr;
            helio[key_i] = nullptr;
            return;
        }
        const json j = heliocentric_json(o.h, mu_sun);
        helio[name] = j;
        helio[key_s] = j["speed_mps"].get<double>() - before_j["speed_mps"].get<double>();
        helio[key_i] = j["inclination_deg"].get<double>() - before_j["inclination_deg"].get<double>();
        helio[std::string(key_i).replace(std::string(key_i).find("_deg"), 4, "_j2000_deg")] =
            j["inclination_j2000_deg"].get<double>() - before_j["inclination_j2000_deg"].get<double>();
    };
    delta(ag, "delta_speed_ga_mps", "delta_inclination_ga_deg", "after_ga");
    delta(aa, "delta_speed_aga_mps", "delta_inclination_aga_deg", "after_aga");
    // Geometric bound (issue 12): the best heliocentric speed change for each pass's V_inf+ over all
    // directions within its achieved bending of the incoming V_inf, at the planet's velocity at
    // closest approach; the sign of the achieved change says which way "best" is.
    auto bound = [&, v_planet = Vec3(planet(body_id, t_ca, epoch_field).tail<3>())](const After& o, const json& ps,
                                                                                 const char* key) {
        const std::string k = key;
        if (!o.ok || ps["velocity_bending_deg"].is_null() || helio[k].is_null()) return;
        const double change = helio[k].get<double>();
        const double b = patch::speed_change_bound_mps(v_planet, v_inf, o.v_inf_j2000.norm(),
                                                       ps["velocity_bending_deg"].get<double>() * deg, change < 0.0);
        const std::string stem = k.substr(0, k.size() - 4);  // without "_mps"
        helio[stem + "_bound_mps"] = b;
        helio[stem + "_fraction_of_bound"] = b != 0.0 ? change / b : NAN;
    };
    bound(ag, sg, "delta_speed_ga_mps");
    bound(aa, sa, "delta_speed_aga_mps");

    const FlightParameters fp_rot =
        flight_parameters(entry_pci, 0.0, body.rotation_rate_rad_s, body.radius_m);
    const FlightParameters fp_in =
        flight_parameters(entry_pci, 0.0, body.rotation_rate_rad_s, body.radius_m, VelocityFrame::inertial);
    auto fp_json = [](const FlightParameters& f) {
        return json{{"altitude_m", f.altitude_m},
                    {"latitude_deg", f.latitude_rad / deg},
                    {"longitude_deg", f.longitude_rad / deg},
                    {"velocity_mps", f.speed_mps},
                    {"flight_path_angle_deg", f.flight_path_angle_rad / deg},
                    {"heading_deg", f.heading_rad / deg}};
    };
    json summary = {
        {"body", body.name},
        {"arrival", p.arrival_type},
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
        {"v_inf_in_vector_j2000_mps", vec(v_inf)},
        {"v_inf_out_ga_vector_j2000_mps", ag.ok ? vec(ag.v_inf_j2000) : json(nullptr)},
        {"v_inf_out_aga_vector_j2000_mps", aa.ok ? vec(aa.v_inf_j2000) : json(nullptr)},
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
        {"entry",
         {{"epoch_tdb_s", entry_epoch},
          {"epoch", cal(entry_epoch)},
          {"interface_altitude_m", interface_alt},
          {"flight_path_angle_inertial_deg",
           std::isfinite(fpa_inertial) ? json(fpa_inertial / deg) : json(fp_in.flight_path_angle_rad / deg)},
          {"rotating", fp_json(fp_rot)},
          {"inertial", fp_json(fp_in)},
          {"state_planetocentric_inertial",
           {{"position_m", vec(entry_pci.head<3>())}, {"velocity_mps", vec(entry_pci.tail<3>())}}},
          {"state_j2000",
           {{"position_m", vec(entry_j2000.head<3>())}, {"velocity_mps", vec(entry_j2000.tail<3>())}}}}},
        {"closest_approach_epoch_tdb_s", t_ca},
        {"closest_approach_epoch", cal(t_ca)},
        {"sphere_of_influence_m", soi},
        {"heliocentric", helio},
        {"ephemeris", sources.empty() ? json("builtin") : json(sources)},
    };
    for (const char* k : {"delta_speed_ga_mps", "delta_speed_aga_mps", "delta_inclination_ga_deg",
                          "delta_inclination_aga_deg"})
        summary[k] = helio[k];
    for (const char* k : {"delta_speed_ga_bound_mps", "delta_speed_ga_fraction_of_bound", "delta_speed_aga_bound_mps",
                          "delta_speed_aga_fraction_of_bound"})
        if (helio.contains(k)) summary[k] = finite_or_null(helio[k].get<double>());
    // CONTRACT: velocity_bending_deg and v_inf_in_mps "for GA and AGA": the two pass summaries
    // (also at the top of the result, as `compare` has them).
    if (!onward_j.is_null()) summary["onward"] = onward_j;
    if (arrival_out.contains("lambert")) summary["window"] = launch_window_json(arrival_out["lambert"], summary);
    summary["ga"] = sg;
    summary["aga"] = sa;
    JobOutput out;
    out.result = {{"summary", summary}, {"ga", sg}, {"aga", sa}, {"spec", spec}};
    if (!arrival_out.empty()) out.result["arrival"] = arrival_out;
    if (!optimisation.is_null()) {
        const PassSummary& ps = ra.summary;
        optimisation["feasible"] = ps.exit_reason == ExitReason::exited_atmosphere &&
                                   ps.conic_out.hyperbolic() && ps.max_g_load <= p.optimize.max_g_load &&
                                   ps.max_heat_flux_w_m2 <= p.optimize.max_heat_flux_w_m2;
        out.result["optimisation"] = optimisation;
        out.result["summary"]["optimised"] = true;
    }

    // 6. Exports of the AGA pass (planetocentric, J2000 axes, TDB).
    if (p.oem || p.spk) {
        std::vector<eph::StateSample> samples;
        for (const auto& s : ra.samples) {
            const double et = entry_epoch + s.time_s;
            if (!samples.empty() && et <= samples.back().et_tdb_s) continue;
            const State j = patch::rotate_state(to_j2000, s.state);
            samples.push_back({et, j.head<3>(), j.tail<3>()});
        }
        json outputs = json::object();
        if (samples.size() >= 8) {
            if (p.oem) outputs["oem"] = oem_kvn(samples, body.name, p.spk_id);
            if (p.spk) {
                const auto path = std::filesystem::temp_directory_path() /
                                  ("aga_patch_" + std::to_string(reinterpret_cast<std::uintptr_t>(&samples)) +
                                   "_" + std::to_string(static_cast<long long>(entry_epoch)) + ".bsp");
                eph::SpkSegmentSpec seg;
                seg.target = p.spk_id;
                seg.center = body_id;
                seg.frame = 1;
                seg.type = 13;
                seg.degree = 7;
                seg.name = "AGA " + body.name + " pass";
                seg.samples = samples;
                eph::write_spk(path.string(), {seg}, "AGA PATCH", "aga patch job: AGA pass");
                std::ifstream in(path, std::ios::binary);
                std::ostringstream os;
                os << in.rdbuf();
                in.close();
                std::filesystem::remove(path);
                outputs["spk_base64"] = b64(os.str());
                outputs["spk_target"] = p.spk_id;
                outputs["spk_center"] = body_id;
            }
        } else {
            outputs["error"] = "too few trajectory samples to export (lower integrator.output_interval_s)";
        }
        out.result["outputs"] = outputs;
    }
    out.trajectory = trajectory_table(ra.samples);
    ctx.report(1.0);
    return out;
}

}  // namespace

JobType make_patch_job() {
    JobType t;
    t.name = "patch";
    t.description =
        "leg patching: an arrival targeted into the atmosphere, AGA and GA passes, heliocentric before/after";
    t.validate = [](const json& spec) { return validate_patch(spec); };
    t.run = [](const json& spec, const JobContext& ctx) { return run_patch(spec, ctx); };
    return t;
}

}  // namespace aga::api
