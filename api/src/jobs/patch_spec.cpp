// The patch job's spec: reading and validation into typed settings (patch_spec.hpp).
#include "patch_spec.hpp"

#include "aga/api/jobs.hpp"
#include "aga/constants.hpp"
#include "aga/ephemeris/ephemeris.hpp"

namespace aga::api::patch_job {

namespace {

namespace eph = aga::ephemeris;
constexpr double deg = constants::deg;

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

}  // namespace

const char* arrival_type(const Arrival& a) {
    static const char* const names[] = {"entry_state", "heliocentric", "v_infinity", "spk", "lambert"};
    return names[a.index()];
}

const char* objective_name(Objective o) {
    switch (o) {
        case Objective::min_heliocentric_speed:
            return "min_heliocentric_speed";
        case Objective::max_heliocentric_speed:
            return "max_heliocentric_speed";
        case Objective::max_velocity_bending:
            return "max_velocity_bending";
        case Objective::max_inclination_change:
            return "max_inclination_change";
        case Objective::target_heliocentric_inclination:
            return "target_heliocentric_inclination";
    }
    return "";
}

namespace {

Arrival read_arrival(const Reader& a, const std::string& type, const eph::Ephemeris& e, json& an) {
    if (type == "entry_state") {
        a.allow_only({"type", "epoch", "initial_state"});
        a.object("initial_state");
        an["initial_state"] = a.raw("initial_state");
        return EntryStateArrival{a.raw("initial_state")};
    }
    if (type == "heliocentric") {
        a.allow_only({"type", "epoch", "frame", "position_m", "velocity_mps"});
        HeliocentricArrival h;
        an["frame"] = a.choice("frame", "ECLIPJ2000", {"ECLIPJ2000", "J2000"});
        h.ecliptic = an["frame"] == "ECLIPJ2000";
        h.position_m = vec3_of(a, "position_m");
        h.velocity_mps = vec3_of(a, "velocity_mps");
        an["position_m"] = vec(h.position_m);
        an["velocity_mps"] = vec(h.velocity_mps);
        return h;
    }
    if (type == "v_infinity") {
        a.allow_only({"type", "epoch", "frame", "v_inf_mps", "b_plane_angle_deg"});
        VInfinityArrival v;
        an["frame"] = a.choice("frame", "J2000", {"ECLIPJ2000", "J2000"});
        v.ecliptic = an["frame"] == "ECLIPJ2000";
        v.v_inf_mps = vec3_of(a, "v_inf_mps");
        an["v_inf_mps"] = vec(v.v_inf_mps);
        v.b_plane_angle_deg = a.number("b_plane_angle_deg", 0.0, Range::closed(-360.0, 360.0));
        an["b_plane_angle_deg"] = v.b_plane_angle_deg;
        return v;
    }
    if (type == "spk") {
        a.allow_only({"type", "epoch", "target"});
        const json& t = a.raw("target");
        if (!t.is_number_integer() && !t.is_string())
            a.fail("target", "'spec.arrival.target' must be a NAIF id or name");
        an["target"] = t;
        return SpkArrival{t.is_string() ? t.get<std::string>() : std::to_string(t.get<int>())};
    }
    a.allow_only(
        {"type", "epoch", "departure_body", "departure_epoch", "revolutions", "branch", "retrograde"});
    LambertArrival l;
    l.departure_body = a.string("departure_body");
    an["departure_body"] = l.departure_body;
    an["departure_epoch"] = a.raw("departure_epoch");
    const double t0 = epoch_of(a, "departure_epoch", e), t1 = epoch_of(a, "epoch", e);
    if (!(t1 > t0)) a.fail("epoch", "'spec.arrival.epoch' must be after 'spec.arrival.departure_epoch'");
    l.departure_epoch_tdb_s = t0;
    l.revolutions = static_cast<int>(a.number("revolutions", 0.0, Range::closed(0, 20)));
    an["revolutions"] = l.revolutions;
    an["branch"] = a.choice("branch", "left", {"left", "right"});
    l.right_branch = an["branch"] == "right";
    l.retrograde = a.boolean("retrograde", false);
    an["retrograde"] = l.retrograde;
    return l;
}

// spec.targeting into the settings and their normalised form.
patch::TargetingSettings read_targeting(const Reader& r, json& tn) {
    patch::TargetingSettings ts;
    tn = json::object();
    if (auto t = r.optional_object("targeting")) {
        t->allow_only({"interface_altitude_m", "v_inf_mps", "b_plane_angle_deg", "periapsis_altitude_m",
                       "flight_path_angle_deg", "velocity_frame"});
        if (auto v = t->optional_number("interface_altitude_m", Range::positive()))
            tn["interface_altitude_m"] = *v, ts.interface_altitude_m = *v;
        if (auto v = t->optional_number("v_inf_mps", Range::positive()))
            tn["v_inf_mps"] = *v, ts.v_inf_mps = *v;
        if (auto v = t->optional_number("b_plane_angle_deg", Range::closed(-360.0, 360.0)))
            tn["b_plane_angle_deg"] = *v, ts.b_plane_angle_deg = *v;
        if (t->has("periapsis_altitude_m") && t->has("flight_path_angle_deg"))
            t->fail("periapsis_altitude_m",
                    "give either 'spec.targeting.periapsis_altitude_m' or 'flight_path_angle_deg', not both");
        if (auto v = t->optional_number("periapsis_altitude_m"))
            tn["periapsis_altitude_m"] = *v, ts.periapsis_altitude_m = *v;
        if (auto v = t->optional_number("flight_path_angle_deg", Range{-90.0, 0.0, false, false})) {
            tn["flight_path_angle_deg"] = *v;
            ts.flight_path_angle_deg = *v;
            tn["velocity_frame"] = t->choice("velocity_frame", "rotating", {"rotating", "inertial"});
            ts.inertial_flight_path_angle = tn["velocity_frame"] == "inertial";
        }
    }
    return ts;
}

OptimizeSettings read_optimize(const Reader& o, json& normalized);

}  // namespace

// Structural reading of the patch-specific keys (no ephemeris look-ups beyond epoch parsing).
PatchSpec read_patch_spec(const json& spec, const eph::Ephemeris& e, const ValidationContext& vc) {
    const Reader r(spec, "spec", vc);
    r.allow_only({"body", "ephemeris", "vehicle", "atmosphere", "perturbations", "heating", "control",
                  "integrator", "arrival", "targeting", "patching", "outputs", "optimize", "onward"});
    PatchSpec p;
    const Reader a = r.object("arrival");
    const std::string arrival_type =
        a.choice("type", "", {"entry_state", "heliocentric", "v_infinity", "spk", "lambert"});
    if (arrival_type.empty())
        a.fail("type",
               "'spec.arrival.type' is required: entry_state, heliocentric, v_infinity, spk or lambert");
    json an = {{"type", arrival_type}};
    an["epoch"] = a.raw("epoch");
    p.epoch_tdb_s = epoch_of(a, "epoch", e);
    p.arrival = read_arrival(a, arrival_type, e, an);

    json tn;
    p.targeting = read_targeting(r, tn);
    if (arrival_type != "entry_state" && !tn.contains("interface_altitude_m"))
        r.fail("targeting", "'spec.targeting.interface_altitude_m' is required for a '" + arrival_type +
                                "' arrival: the altitude where the pass starts");
    const std::string patching = r.choice("patching", "planet", {"planet", "soi"});
    p.patching = patching == "planet" ? patch::Patching::planet : patch::Patching::sphere_of_influence;
    json on = {{"oem", false}, {"spk", false}, {"spk_id", -999}};
    if (auto o = r.optional_object("outputs")) {
        o->allow_only({"oem", "spk", "spk_id", "object_name", "object_id"});
        p.oem = o->boolean("oem", false);
        p.spk = o->boolean("spk", false);
        p.spk_id = static_cast<int>(o->number("spk_id", -999.0, Range::closed(-2147483648.0, -1.0)));
        on = {{"oem", p.oem}, {"spk", p.spk}, {"spk_id", p.spk_id}};
        // KVN values are one line of printable ASCII (CCSDS 502.0-B-3 sec. 7.4); kept in the
        // normalised spec only when given, so earlier documents normalise as before.
        for (const char* key : {"object_name", "object_id"}) {
            if (!o->has(key)) continue;
            const std::string v = o->string(key);
            bool printable = !v.empty() && v.size() <= 100 && v.front() != ' ' && v.back() != ' ';
            for (unsigned char c : v) printable = printable && c >= 0x20 && c < 0x7f;
            if (!printable)
                o->fail(key, "'" + o->field(key) +
                                 "' must be 1 to 100 printable ASCII characters without leading or trailing "
                                 "spaces");
            (std::string(key) == "object_name" ? p.object_name : p.object_id) = v;
            on[key] = v;
        }
    }
    if (auto o = r.optional_object("onward")) {
        o->allow_only({"body", "max_days", "samples"});
        OnwardSpec ow;
        ow.body = o->string("body");
        ow.max_days = o->number("max_days", 3650.0, Range{0.0, 36525.0, false, true});
        ow.samples = static_cast<std::size_t>(o->number("samples", 4000.0, Range::closed(100.0, 1e6)));
        p.normalized["onward"] = {{"body", ow.body}, {"max_days", ow.max_days}, {"samples", ow.samples}};
        p.onward = ow;
    }
    if (auto o = r.optional_object("optimize")) p.optimize = read_optimize(*o, p.normalized);
    json n = p.normalized.is_object() ? p.normalized : json::object();
    n["arrival"] = an;
    n["targeting"] = tn;
    n["patching"] = patching;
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

PatchJob read_patch_job(const json& spec, const ValidationContext& vc) {
    spec_reads().patch.fetch_add(1, std::memory_order_relaxed);
    if (spec.contains("ephemeris") && !spec["ephemeris"].is_string())
        throw ValidationError("spec.ephemeris",
                              "'spec.ephemeris' must be a string (\"auto\", \"builtin\" or \"kernels\")");
    PatchJob job;
    job.ephemeris = spec.value("ephemeris", std::string("auto"));
    // The epochs are parsed by the ephemeris the run uses (UTC needs its leap seconds); the
    // normalised spec keeps them as given.
    const eph::Ephemeris& e =
        (job.ephemeris != "builtin" && vc.ephemeris) ? *vc.ephemeris : builtin_ephemeris();
    job.p = read_patch_spec(spec, e, vc);
    // The pass keys through the simulate reader, from a placeholder entry far above the body
    // and with the built-in ephemeris: each pass starts where the targeting puts it, at its own
    // epoch (simulate_spec_at takes what depends on the epoch again, under the job's ephemeris).
    const auto body = spec.contains("body") && spec["body"].is_string()
                          ? builtin_body(spec["body"].get<std::string>())
                          : std::optional<BodyConstants>{};
    State dummy = State::Zero();
    dummy[0] = body ? 10.0 * body->radius_m : 1e12;
    dummy[4] = 1.0;
    ValidationContext builtin = vc;
    builtin.ephemeris = nullptr;
    job.pass =
        read_simulate_spec(simulate_spec_for(spec, 0.0, dummy, "builtin"), builtin, "spec", !job.p.optimize);
    // An entry_state arrival's initial state is read now, against the pass's body (a 400, not a
    // failed job); it does not depend on the epoch.
    if (std::holds_alternative<EntryStateArrival>(job.p.arrival))
        job.entry_state =
            read_initial_state_at(spec.at("arrival"), "spec.arrival", job.pass.settings.body, vc);
    json n = job.pass.normalized;
    n.erase("initial_state");
    n.erase("epoch");
    n["ephemeris"] = job.ephemeris;
    for (auto it = job.p.normalized.begin(); it != job.p.normalized.end(); ++it) n[it.key()] = it.value();
    job.normalized = std::move(n);
    return job;
}

namespace {

OptimizeSettings read_optimize(const Reader& o, json& normalized) {
    o.allow_only({"objective", "nodes", "population", "generations", "seed", "max_g_load",
                  "max_heat_flux_w_cm2", "reversal", "angle_of_attack_deg", "flight_path_angle_bounds_deg",
                  "theta_span_deg", "angle_of_attack_bounds_deg", "islands", "law", "altitude_bounds_m",
                  "exit_theta_bounds_deg", "modulate_alpha", "island_tasks"});
    OptimizeSettings op;
    json obj = "min_heliocentric_speed";
    if (o.has("objective") && o.raw("objective").is_object()) {
        const Reader ob = o.object("objective");
        ob.allow_only({"target_heliocentric_inclination_deg"});
        op.objective = Objective::target_heliocentric_inclination;
        op.target_inclination_rad =
            ob.number("target_heliocentric_inclination_deg", Range::closed(0.0, 180.0)) * deg;
        obj = {{"target_heliocentric_inclination_deg", op.target_inclination_rad / deg}};
    } else {
        static const Objective kinds[] = {Objective::min_heliocentric_speed,
                                          Objective::max_heliocentric_speed, Objective::max_velocity_bending,
                                          Objective::max_inclination_change};
        const std::string name = o.choice("objective", "min_heliocentric_speed",
                                          {"min_heliocentric_speed", "max_heliocentric_speed",
                                           "max_velocity_bending", "max_inclination_change"});
        for (Objective k : kinds)
            if (name == objective_name(k)) op.objective = k;
        obj = name;
    }
    op.nodes = o.whole("nodes", 5.0, Range::closed(2.0, 20.0));
    op.population = o.whole("population", 16.0, Range::closed(7.0, 1000.0));
    op.generations = o.whole("generations", 20.0, Range::closed(1.0, 10000.0));
    op.seed = static_cast<unsigned>(o.whole("seed", 1.0, Range::closed(0.0, 4294967295.0)));
    op.islands = o.whole("islands", 1.0, Range::closed(1.0, 64.0));
    check_limit(o, "islands",
                static_cast<double>(op.population) * static_cast<double>(op.generations + 1) *
                    static_cast<double>(op.islands),
                o.context().limits.max_evaluations,
                "population x (generations + 1) x islands; agad --max-evaluations");
    if (auto a = o.optional_number("angle_of_attack_deg", Range::closed(-90.0, 90.0)))
        op.alpha_rad = *a * deg;
    op.max_g_load = o.number("max_g_load", 15.0, Range::positive());
    op.max_heat_flux_w_m2 = o.number("max_heat_flux_w_cm2", 500.0, Range::positive()) * 1e4;
    json rn = json::object();
    if (auto rv = o.optional_object("reversal"))
        op.reversal = read_reversal(*rv, rn);
    else
        rn = reversal_json(op.reversal);
    normalized["optimize"] = {{"objective", obj},
                              {"nodes", op.nodes},
                              {"population", op.population},
                              {"generations", op.generations},
                              {"seed", op.seed},
                              {"islands", op.islands},
                              {"max_g_load", op.max_g_load},
                              {"max_heat_flux_w_cm2", op.max_heat_flux_w_m2 * 1e-4},
                              {"reversal", rn}};
    // Each island a task any host may lease (agad); only written when asked.
    op.island_tasks = o.boolean("island_tasks", false);
    if (op.island_tasks) normalized["optimize"]["island_tasks"] = true;
    if (op.alpha_rad) normalized["optimize"]["angle_of_attack_deg"] = *op.alpha_rad / deg;
    op.theta_span_rad = o.number("theta_span_deg", 180.0, Range{0.0, 360.0, false, true}) * deg;
    normalized["optimize"]["theta_span_deg"] = op.theta_span_rad / deg;
    auto bounds = [&](const char* k, Range each) {
        const auto v = o.interval(k, each);
        if (v) normalized["optimize"][k] = {(*v)[0], (*v)[1]};
        return v;  // as given (deg or m)
    };
    auto radians = [](std::optional<std::array<double, 2>> b) -> std::optional<std::array<double, 2>> {
        if (b) return std::array<double, 2>{(*b)[0] * deg, (*b)[1] * deg};
        return std::nullopt;
    };
    op.fpa_bounds_rad = radians(bounds("flight_path_angle_bounds_deg", Range{-90.0, 0.0, false, false}));
    op.alpha_bounds_rad = radians(bounds("angle_of_attack_bounds_deg", Range::closed(-90.0, 90.0)));
    const std::string law = o.choice("law", "nodes", {"nodes", "altitude_hold"});
    normalized["optimize"]["law"] = law;
    op.altitude_hold = law == "altitude_hold";
    if (op.altitude_hold) {
        const auto h = bounds("altitude_bounds_m", Range::positive());
        if (!h)
            o.fail("altitude_bounds_m",
                   "'spec.optimize.altitude_bounds_m' ([lowest, highest] in m) is required "
                   "with \"law\": \"altitude_hold\"");
        op.altitude_bounds_m = *h;
        if (auto t = radians(bounds("exit_theta_bounds_deg", Range::closed(0.0, 360.0))))
            op.exit_theta_bounds_rad = *t;
        else
            op.exit_theta_bounds_rad = {0.0, op.theta_span_rad};
        normalized["optimize"]["exit_theta_bounds_deg"] = {op.exit_theta_bounds_rad[0] / deg,
                                                           op.exit_theta_bounds_rad[1] / deg};
        op.modulate_alpha = o.boolean("modulate_alpha", false);
        normalized["optimize"]["modulate_alpha"] = op.modulate_alpha;
        if (op.modulate_alpha && !op.alpha_bounds_rad)
            o.fail("modulate_alpha",
                   "'spec.optimize.modulate_alpha' needs 'spec.optimize.angle_of_attack_bounds_deg' "
                   "(the range α moves in)");
    } else {
        for (const char* k : {"altitude_bounds_m", "exit_theta_bounds_deg", "modulate_alpha"})
            if (o.has(k)) o.fail(k, "'" + o.field(k) + "' applies to \"law\": \"altitude_hold\" only");
    }
    if (op.alpha_bounds_rad && op.alpha_rad)
        o.fail("angle_of_attack_bounds_deg",
               "give either 'spec.optimize.angle_of_attack_deg' or "
               "'spec.optimize.angle_of_attack_bounds_deg', not both");
    return op;
}

}  // namespace

}  // namespace aga::api::patch_job
