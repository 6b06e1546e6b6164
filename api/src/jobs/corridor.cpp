// `corridor`: the entry flight-path angles of one arrival where the pass's outcome
// changes or a limit starts or stops being exceeded, for the spec's control law.
//
//   a simulate spec (entry state) or a patch spec (arrival and targeting), plus
//   "corridor": {"flight_path_angle_bounds_deg": [lo, hi],           (required, in (-90, 0))
//                "max_g_load", "max_heat_flux_w_cm2", "max_heat_load_j_cm2",   (optional)
//                "goal": "flyby" | "capture" | "success",   (default flyby: the AGA leaves on a hyperbola)
//                "success": {...},                (goal success: the target and its tolerances)
//                "coarse_count": 21, "tolerance_deg": 0.001,
//                "v_inf_mps": [...]}              (patch with targeting only: one corridor each)
//
// A coarse scan brackets every change between neighbouring angles and bisection refines each
// bracket to tolerance_deg (not a fine blind grid). Outcomes, shallow to steep as a rule:
// "miss" (the atmosphere changes almost nothing: peak load below 1e-3 g), "skip-out" (leaves on
// a hyperbola), "capture" (leaves on an ellipse, or is trapped), "impact". A boundary between
// two outcomes is named after the side that defeats the goal (AMAT's overshoot boundary of an
// aerocapture corridor is "skip-out"; an AGA's is "capture" or "impact"); a limit's boundary is
// "g", "q" or "heat_load". The feasible band is the widest run of angles that reach the goal
// inside every limit: summary.feasible_deg = [steep, shallow], summary.width_deg.
//
// With goal "success" a pass counts only when it also hits a target, the criteria of a Monte
// Carlo sample's success (docs/guidance.md): it leaves on a hyperbola inside every limit with its
// velocity bending angle and outgoing inclination (and |V-inf out| when a tolerance is given)
// within tolerances of the target. So the band of a closed-loop law is the band of entry angles
// its guidance recovers (Hess, "Aerogravity assists", Section 9.3.3: the allowable entry
// flight-path-angle offset), not merely those that leave.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>

#include "aga/api/errors.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/executor.hpp"

namespace aga::api {

namespace {

struct CorridorSpec {
    std::string base_type;  // simulate or patch
    json base_spec;         // without "corridor"
    std::vector<std::string> fpa_path;
    double lo = -12.0, hi = -8.0;
    std::optional<double> max_g, max_q, max_heat;
    bool capture_goal = false;
    bool success_goal = false;
    // goal success: what a pass must hit. The target figures come from `target_*`, else the pass
    // of `reference` (a control flown at the spec's own entry), else a predictor-corrector
    // control's own targets (its inclination by default the one each pass starts with, as the law
    // targets it).
    struct Success {
        double bending_tol_deg = 0.1, inclination_tol_deg = 0.1;
        std::optional<double> v_inf_tol_mps;
        std::optional<double> bending_deg, inclination_deg, v_inf_mps;
        bool inclination_from_entry = false;
        json reference;  // null: none
        std::string from;
    } success;
    std::size_t coarse = 21;
    double tol = 1e-3;
    std::vector<double> v_inf;
    json spec;  // as given: the base job's own defaults are filled in by each pass
};

struct Eval {
    std::string outcome;
    bool g = false, q = false, heat = false;
    bool missed = false;  // goal success: left on a hyperbola but off the target
    double max_g_load = NAN, max_q = NAN, heat_load = NAN;
    double bending_deg = NAN, inclination_deg = NAN, v_inf_mps = NAN;
};

// The pass summary of a simulate or patch result (a patch's is its AGA pass).
const json& pass_of(const json& result) { return result.contains("aga") ? result["aga"] : result["summary"]; }

double number_in(const json& p, const char* key) {
    return p.contains(key) && p[key].is_number() ? p[key].get<double>() : NAN;
}

// A field of the reference's own validation renamed to where the corridor spec gives it.
ValidationError as_reference_error(const ValidationError& e) {
    std::string f = e.field();
    if (f.rfind("spec.control", 0) == 0) f = "spec.corridor.success.reference" + f.substr(12);
    return ValidationError(f, e.what());
}

json reference_job(const CorridorSpec& c) {
    json spec = c.spec;
    spec.erase("corridor");
    spec["control"] = c.success.reference;
    return {{"type", c.base_type}, {"spec", spec}};
}

void assign(json& doc, const std::vector<std::string>& path, double value) {
    json* node = &doc;
    for (const auto& k : path) node = &(*node)[k];
    *node = value;
}

json case_job(const CorridorSpec& c, double fpa_deg, std::optional<double> v_inf) {
    json job = {{"type", c.base_type}, {"spec", c.base_spec}};
    assign(job["spec"], c.fpa_path, fpa_deg);
    if (v_inf) job["spec"]["targeting"]["v_inf_mps"] = *v_inf;
    return job;
}

CorridorSpec read_corridor(const json& spec, const ValidationContext& vc) {
    CorridorSpec c;
    c.spec = spec;
    const Reader r(spec, "spec", vc);
    const Reader k = r.object("corridor");
    k.allow_only({"flight_path_angle_bounds_deg", "max_g_load", "max_heat_flux_w_cm2", "max_heat_load_j_cm2",
                  "goal", "success", "coarse_count", "tolerance_deg", "v_inf_mps"});
    const auto bounds = k.interval("flight_path_angle_bounds_deg", Range{-90.0, 0.0, false, false});
    if (!bounds)
        k.fail("flight_path_angle_bounds_deg",
               "'spec.corridor.flight_path_angle_bounds_deg' = [lo, hi] is required");
    c.lo = (*bounds)[0];
    c.hi = (*bounds)[1];
    c.max_g = k.optional_number("max_g_load", Range::positive());
    c.max_q = k.optional_number("max_heat_flux_w_cm2", Range::positive());
    c.max_heat = k.optional_number("max_heat_load_j_cm2", Range::positive());
    const std::string goal = k.choice("goal", "flyby", {"flyby", "capture", "success"});
    c.capture_goal = goal == "capture";
    c.success_goal = goal == "success";
    if (k.has("success") && !c.success_goal)
        k.fail("success", "'spec.corridor.success' needs \"goal\": \"success\"");
    if (c.success_goal) {
        static const json empty = json::object();
        const Reader sr = k.reader(k.has("success") ? k.raw("success") : empty, "spec.corridor.success");
        sr.allow_only({"bending_tolerance_deg", "inclination_tolerance_deg", "v_inf_tolerance_mps",
                       "target_bending_deg", "target_inclination_deg", "target_v_inf_mps", "reference"});
        auto& su = c.success;
        su.bending_tol_deg = sr.number("bending_tolerance_deg", 0.1, Range::positive());
        su.inclination_tol_deg = sr.number("inclination_tolerance_deg", 0.1, Range::positive());
        su.v_inf_tol_mps = sr.optional_number("v_inf_tolerance_mps", Range::positive());
        su.bending_deg = sr.optional_number("target_bending_deg", Range{0.0, 180.0, false, false});
        su.inclination_deg = sr.optional_number("target_inclination_deg", Range::closed(0.0, 180.0));
        su.v_inf_mps = sr.optional_number("target_v_inf_mps", Range::positive());
        if (sr.has("reference")) {
            if (!sr.raw("reference").is_object())
                sr.fail("reference", "'spec.corridor.success.reference' must be a control object");
            su.reference = sr.raw("reference");
            su.from = "success.reference";
        }
        // A predictor-corrector's own targets (and limits, as a Monte Carlo's success takes them).
        const json* control =
            spec.contains("control") && spec["control"].is_object() ? &spec["control"] : nullptr;
        const bool pc = control && control->value("type", "") == "predictor_corrector";
        if (su.reference.is_null()) {
            // The control's own reader checks these keys; here only a number is taken.
            const auto law_number = [&](const char* key) -> std::optional<double> {
                if (!control->contains(key) || !control->at(key).is_number()) return std::nullopt;
                return control->at(key).get<double>();
            };
            if (pc && !su.bending_deg) su.bending_deg = law_number("target_bending_deg");
            if (pc && !su.inclination_deg) {
                su.inclination_deg = law_number("target_inclination_deg");
                su.inclination_from_entry = !su.inclination_deg;
            }
            if (!su.bending_deg)
                sr.fail(
                    "target_bending_deg",
                    "'spec.corridor.success.target_bending_deg' is required (or a 'reference' control, or a "
                    "predictor_corrector control whose targets are used)");
            if (!su.inclination_deg && !su.inclination_from_entry)
                sr.fail(
                    "target_inclination_deg",
                    "'spec.corridor.success.target_inclination_deg' is required (or a 'reference' control, "
                    "or a predictor_corrector control whose targets are used)");
            if (su.v_inf_tol_mps && !su.v_inf_mps)
                sr.fail("target_v_inf_mps",
                        "'spec.corridor.success.target_v_inf_mps' is required with v_inf_tolerance_mps (or a "
                        "'reference' control)");
            su.from = pc ? "control" : "success";
        }
        const auto law_limit = [&](const char* key) -> std::optional<double> {
            if (!pc || !control->contains(key) || !control->at(key).is_number()) return std::nullopt;
            const double v = control->at(key).get<double>();
            return v > 0.0 ? std::optional<double>(v) : std::nullopt;
        };
        if (!c.max_g) c.max_g = law_limit("max_g_load");
        if (!c.max_q) c.max_q = law_limit("max_heat_flux_w_cm2");
    }
    c.coarse = k.whole("coarse_count", 21, Range::closed(3, 2000));
    c.tol = k.number("tolerance_deg", 1e-3, Range::closed(1e-6, 1.0));
    c.base_spec = spec;
    c.base_spec.erase("corridor");
    const bool patch = spec.contains("arrival");
    c.base_type = patch ? "patch" : "simulate";
    if (!patch) {
        c.fpa_path = {"initial_state", "flight_path_angle_deg"};
    } else if (spec["arrival"].is_object() && spec["arrival"].contains("type") &&
               spec["arrival"]["type"] == "entry_state") {
        c.fpa_path = {"arrival", "initial_state", "flight_path_angle_deg"};
    } else {
        c.fpa_path = {"targeting", "flight_path_angle_deg"};
        if (c.base_spec.contains("targeting") && c.base_spec["targeting"].is_object())
            c.base_spec["targeting"].erase("periapsis_altitude_m");  // the angle is what varies
    }
    // The varied angle is written into the base spec at fpa_path: every object on the way must
    // be one (a number there would be an internal error, not a 400).
    {
        const json* node = &c.base_spec;
        std::string field = "spec";
        for (std::size_t i = 0; i + 1 < c.fpa_path.size(); ++i) {
            field += "." + c.fpa_path[i];
            if (!node->contains(c.fpa_path[i])) break;
            node = &(*node)[c.fpa_path[i]];
            if (!node->is_object()) throw ValidationError(field, "'" + field + "' must be an object");
        }
    }
    if (k.has("v_inf_mps")) {
        if (c.fpa_path.front() != "targeting")
            k.fail("v_inf_mps",
                   "'spec.corridor.v_inf_mps' needs a patch spec with targeting (not an entry state); "
                   "sweep a corridor over initial_state.velocity_mps instead");
        c.v_inf = k.numbers("v_inf_mps", 1, Range::positive());
    }
    // The scan is the work a spec asks for: coarse_count passes per V-infinity (the bisections
    // add a few per boundary), counted against the same limit as a sweep's cases.
    const double scans = static_cast<double>(std::max<std::size_t>(1, c.v_inf.size()));
    check_limit(k, c.v_inf.empty() ? "coarse_count" : "v_inf_mps", scans * static_cast<double>(c.coarse),
                static_cast<double>(vc.limits.max_sweep_cases),
                "passes of the scan, coarse_count x the number of v_inf_mps; agad --max-sweep-cases");
    return c;
}

// At submission: both ends through the base job's own validation, its errors naming the spec's
// fields.
void check_ends(const CorridorSpec& c, const ValidationContext& vc) {
    for (double f : {c.lo, c.hi})
        check_job(case_job(c, f, c.v_inf.empty() ? std::nullopt : std::optional(c.v_inf.front())),
                  vc.nested());
    if (!c.success.reference.is_null()) {
        try {
            check_job(reference_job(c), vc.nested());
        } catch (const ValidationError& e) {
            throw as_reference_error(e);
        }
    }
}

// goal success: the target figures, the reference pass flown when the target is its pass.
CorridorSpec::Success resolve_target(const CorridorSpec& c, const JobContext& ctx) {
    CorridorSpec::Success su = c.success;
    if (su.reference.is_null()) return su;
    JobOutput out;
    try {
        out = run_job(reference_job(c), ctx);
    } catch (const ValidationError& e) {
        throw as_reference_error(e);
    }
    const json& p = pass_of(out.result);
    if (p.value("exit_reason", "") != "exited_atmosphere" || !(number_in(p, "eccentricity_out") > 1.0))
        throw RunError("spec.corridor.success.reference: the target pass does not leave on a hyperbola (" +
                       p.value("exit_reason", std::string("unknown")) + ")");
    if (!su.bending_deg) su.bending_deg = number_in(p, "velocity_bending_deg");
    if (!su.inclination_deg) su.inclination_deg = number_in(p, "inclination_out_deg");
    if (!su.v_inf_mps) su.v_inf_mps = number_in(p, "v_inf_out_mps");
    return su;
}

Eval classify(const CorridorSpec& c, const CorridorSpec::Success& su, const json& result) {
    const json& p = pass_of(result);
    Eval e;
    const std::string reason = p.value("exit_reason", "");
    const auto num = [&](const char* key) { return number_in(p, key); };
    e.max_g_load = num("max_g_load");
    e.max_q = num("max_heat_flux_w_cm2");
    e.heat_load = num("heat_load_j_cm2");
    if (reason == "impact")
        e.outcome = "impact";
    else if (reason == "exited_atmosphere" && num("eccentricity_out") >= 1.0)
        e.outcome = e.max_g_load < 1e-3 ? "miss" : "skip-out";
    else
        e.outcome = "capture";  // exited on an ellipse, captured, or trapped until the time limit
    e.g = c.max_g && !(e.max_g_load <= *c.max_g);
    e.q = c.max_q && !(e.max_q <= *c.max_q);
    e.heat = c.max_heat && !(e.heat_load <= *c.max_heat);
    if (c.success_goal) {
        e.bending_deg = num("velocity_bending_deg");
        e.inclination_deg = num("inclination_out_deg");
        e.v_inf_mps = num("v_inf_out_mps");
        const double i_target = su.inclination_from_entry ? num("inclination_in_deg") : *su.inclination_deg;
        // A miss is judged on passes that leave on a hyperbola (the others are their outcome's);
        // NaN compares false, so an undefined figure is off the target.
        bool on = std::abs(e.bending_deg - *su.bending_deg) <= su.bending_tol_deg &&
                  std::abs(e.inclination_deg - i_target) <= su.inclination_tol_deg;
        if (su.v_inf_tol_mps) on = on && std::abs(e.v_inf_mps - *su.v_inf_mps) <= *su.v_inf_tol_mps;
        e.missed = e.outcome == "skip-out" && !on;
    }
    return e;
}

bool feasible(const CorridorSpec& c, const Eval& e) {
    return e.outcome == (c.capture_goal ? "capture" : "skip-out") && !e.g && !e.q && !e.heat && !e.missed;
}

// A boundary as the result lists it: a limit's or the target's with the side beyond it, an
// outcome change with the outcomes on either side (shallow, steep).
json boundary_json(double fpa, const std::string& cause, const std::string& shallow,
                   const std::string& steep) {
    json d = {{"flight_path_angle_deg", fpa}, {"cause", cause}};
    if (cause == "g" || cause == "q" || cause == "heat_load")
        d["exceeded"] = steep == "1" ? "steeper" : "shallower";
    else if (cause == "target")
        d["missed"] = steep == "1" ? "steeper" : "shallower";
    else
        d["outcomes"] = {shallow, steep};
    return d;
}

// The passes flown, shallow to steep, as the result's table (goal success: with the figures the
// target is judged by).
json scan_table(const CorridorSpec& c, const std::vector<std::pair<double, Eval>>& pts) {
    json scan = json::array();
    for (const auto& [x, e] : pts) {
        json row = {x,
                    e.outcome,
                    finite_or_null(e.max_g_load),
                    finite_or_null(e.max_q),
                    finite_or_null(e.heat_load),
                    feasible(c, e)};
        if (c.success_goal) {
            row.push_back(finite_or_null(e.bending_deg));
            row.push_back(finite_or_null(e.inclination_deg));
            row.push_back(finite_or_null(e.v_inf_mps));
        }
        scan.push_back(std::move(row));
    }
    json columns = {"flight_path_angle_deg", "outcome",         "max_g_load",
                    "max_heat_flux_w_cm2",   "heat_load_j_cm2", "feasible"};
    if (c.success_goal)
        for (const char* k : {"velocity_bending_deg", "inclination_out_deg", "v_inf_out_mps"})
            columns.push_back(k);
    return {{"columns", columns}, {"rows", scan}};
}

json corridor_of(const CorridorSpec& c, const CorridorSpec::Success& su, std::optional<double> v_inf,
                 const JobContext& ctx, unsigned threads, double progress_lo, double progress_hi) {
    std::map<double, Eval> cache;  // fpa -> evaluation
    std::mutex mutex;
    const auto eval = [&](double fpa) -> Eval {
        {
            std::lock_guard lock(mutex);
            if (auto it = cache.find(fpa); it != cache.end()) return it->second;
        }
        ctx.check_cancel();
        JobContext inner;
        inner.cancelled = ctx.cancelled;
        inner.ephemeris = ctx.ephemeris;
        inner.files = ctx.files;
        inner.limits = ctx.limits;
        Eval e;
        try {
            const JobOutput out = run_job(case_job(c, fpa, v_inf), inner);
            e = classify(c, su, out.result);
        } catch (const ValidationError& err) {
            // A predictor-corrector whose target no bank in its range reaches from this entry
            // (checked before the pass is flown): the guidance cannot recover it.
            if (err.field() != "spec.control.target_bending_deg") throw;
            e.outcome = "unreachable";
        }
        std::lock_guard lock(mutex);
        cache[fpa] = e;
        return e;
    };
    // The attributes whose changes are boundaries: the outcome, then each limit given.
    struct Attr {
        const char* cause;
        std::function<std::string(const Eval&)> value;
    };
    std::vector<Attr> attrs = {
        {"outcome", [](const Eval& e) { return e.outcome; }},
        {"g", [](const Eval& e) { return std::string(e.g ? "1" : "0"); }},
        {"q", [](const Eval& e) { return std::string(e.q ? "1" : "0"); }},
        {"heat_load", [](const Eval& e) { return std::string(e.heat ? "1" : "0"); }},
    };
    if (c.success_goal)
        attrs.push_back({"target", [](const Eval& e) { return std::string(e.missed ? "1" : "0"); }});

    // 1. Coarse scan, shallow to steep.
    std::vector<double> xs(c.coarse);
    for (std::size_t i = 0; i < c.coarse; ++i)
        xs[i] = c.hi + (c.lo - c.hi) * static_cast<double>(i) / static_cast<double>(c.coarse - 1);
    xs.back() = c.lo;
    std::atomic<std::size_t> scanned{0};
    // The first failure by index is rethrown (aga/executor.hpp), the one a plain loop would meet.
    const ParallelOptions on_threads = with_threads(threads);
    parallel_for(
        xs.size(),
        [&](std::size_t i) {
            eval(xs[i]);
            const double f = static_cast<double>(++scanned) / static_cast<double>(xs.size());
            std::lock_guard lock(mutex);
            ctx.report(progress_lo + 0.5 * f * (progress_hi - progress_lo));
        },
        on_threads);

    // 2. Each change between neighbours refined by bisection; a bracket holding two changes of
    // the same attribute (e.g. skip-out | capture | impact) is split again after the first.
    struct Boundary {
        double fpa;
        std::string cause, shallow, steep;
    };
    std::vector<Boundary> found;
    std::function<void(double, double, const Attr&)> refine = [&](double a, double b, const Attr& at) {
        const std::string va = at.value(eval(a)), vb = at.value(eval(b));
        if (va == vb) return;
        double s = a, t = b;  // attr(s) == va, attr(t) != va
        while (s - t > c.tol) {
            const double m = 0.5 * (s + t);
            if (at.value(eval(m)) == va)
                s = m;
            else
                t = m;
        }
        const std::string vt = at.value(eval(t));
        Boundary bd{0.5 * (s + t), at.cause, va, vt};
        if (std::string(at.cause) == "outcome") {
            const std::string goal = c.capture_goal ? "capture" : "skip-out";
            bd.cause = va == goal ? vt : vt == goal ? va : vt;
        }
        {
            std::lock_guard lock(mutex);
            found.push_back(bd);
        }
        if (vt != vb) refine(t, b, at);
    };
    std::vector<std::pair<std::size_t, const Attr*>> brackets;
    for (std::size_t i = 0; i + 1 < xs.size(); ++i)
        for (const auto& at : attrs) brackets.emplace_back(i, &at);
    std::atomic<std::size_t> refined{0};
    parallel_for(
        brackets.size(),
        [&](std::size_t j) {
            refine(xs[brackets[j].first], xs[brackets[j].first + 1], *brackets[j].second);
            const double f = static_cast<double>(++refined) / static_cast<double>(brackets.size());
            std::lock_guard lock(mutex);
            ctx.report(progress_lo + (0.5 + 0.5 * f) * (progress_hi - progress_lo));
        },
        on_threads);
    // Shallow to steep; boundaries at the same angle (an impact that also exceeds the loads) in
    // a fixed order, whatever order the threads found them in.
    std::sort(found.begin(), found.end(), [](const Boundary& x, const Boundary& y) {
        return x.fpa != y.fpa ? x.fpa > y.fpa : x.cause < y.cause;
    });

    // 3. The feasible band: runs of feasible evaluations, edged by the midpoints to their
    // neighbours (which the bisection put within the tolerance of the boundary).
    std::vector<std::pair<double, Eval>> pts(cache.rbegin(), cache.rend());  // shallow to steep
    json band = nullptr;
    double width = 0.0;
    json bands = json::array();
    for (std::size_t i = 0; i < pts.size();) {
        if (!feasible(c, pts[i].second)) {
            ++i;
            continue;
        }
        std::size_t j = i;
        while (j + 1 < pts.size() && feasible(c, pts[j + 1].second)) ++j;
        const double shallow = i == 0 ? c.hi : 0.5 * (pts[i - 1].first + pts[i].first);
        const double steep = j + 1 == pts.size() ? c.lo : 0.5 * (pts[j].first + pts[j + 1].first);
        bands.push_back({steep, shallow});
        if (shallow - steep > width) {
            width = shallow - steep;
            band = {steep, shallow};
        }
        i = j + 1;
    }
    json boundaries = json::array();
    for (const auto& b : found) boundaries.push_back(boundary_json(b.fpa, b.cause, b.shallow, b.steep));
    json out = {{"boundaries", boundaries},
                {"feasible_deg", band},
                {"width_deg", width},
                {"feasible_bands_deg", bands},
                // Distinct entry angles flown: two threads bisecting neighbouring brackets may fly
                // the same angle at once, so a count of runs would depend on the scheduling.
                {"passes", pts.size()},
                {"scan", scan_table(c, pts)}};
    if (v_inf) out["v_inf_mps"] = *v_inf;
    return out;
}

}  // namespace

JobType make_corridor_job() {
    JobDef<CorridorSpec> t;
    t.name = "corridor";
    t.description =
        "entry flight-path angles where the pass's outcome or a limit changes, and the feasible band";
    t.read = read_corridor;
    t.normalised = [](const CorridorSpec& c) { return c.spec; };
    t.check = check_ends;
    // The coarse scan's passes (the bisections add a few per boundary found).
    t.passes = [](const CorridorSpec& c) {
        return static_cast<double>(std::max<std::size_t>(1, c.v_inf.size())) * static_cast<double>(c.coarse);
    };
    t.run = [](const CorridorSpec& c, const JobContext& ctx) -> JobOutput {
        const json& spec = c.spec;
        const unsigned threads = resolve_threads(ctx.threads);
        const std::string goal = c.success_goal ? "success" : c.capture_goal ? "capture" : "flyby";
        const CorridorSpec::Success su = c.success_goal ? resolve_target(c, ctx) : c.success;
        // What a pass was judged by (goal success), as a Monte Carlo's summary.success.criteria.
        json criteria = nullptr;
        if (c.success_goal) {
            const auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
            criteria = {{"bending_tolerance_deg", su.bending_tol_deg},
                        {"inclination_tolerance_deg", su.inclination_tol_deg},
                        {"v_inf_tolerance_mps", opt(su.v_inf_tol_mps)},
                        {"max_g_load", opt(c.max_g)},
                        {"max_heat_flux_w_cm2", opt(c.max_q)},
                        {"max_heat_load_j_cm2", opt(c.max_heat)},
                        {"velocity_bending_deg", finite_or_null(su.bending_deg.value_or(NAN))},
                        {"inclination_out_deg", su.inclination_from_entry
                                                    ? json("inclination_in_deg")
                                                    : finite_or_null(su.inclination_deg.value_or(NAN))},
                        {"v_inf_out_mps", finite_or_null(su.v_inf_mps.value_or(NAN))},
                        {"target_from", su.from}};
        }
        JobOutput out;
        if (c.v_inf.empty()) {
            json s = corridor_of(c, su, std::nullopt, ctx, threads, 0.0, 1.0);
            json table = s["scan"];
            s.erase("scan");
            s["goal"] = goal;
            s["flight_path_angle_bounds_deg"] = {c.lo, c.hi};
            if (c.success_goal) s["success"] = criteria;
            const json& band = s["feasible_deg"];
            out.result = {{"summary", s}, {"table", table}, {"spec", spec}};
            out.result["headline"] =
                json::array({headline_item("feasible_steep_deg", "steepest feasible entry angle",
                                           band.is_array() ? band[0] : json(nullptr), "deg"),
                             headline_item("feasible_shallow_deg", "shallowest feasible entry angle",
                                           band.is_array() ? band[1] : json(nullptr), "deg"),
                             headline_item("width_deg", "corridor width", s["width_deg"], "deg"),
                             headline_item("passes", "passes flown", s.value("passes", json()))});
        } else {
            json corridors = json::array(), rows = json::array();
            for (std::size_t i = 0; i < c.v_inf.size(); ++i) {
                const double n = static_cast<double>(c.v_inf.size());
                json s = corridor_of(c, su, c.v_inf[i], ctx, threads, i / n, (i + 1) / n);
                rows.push_back(
                    {c.v_inf[i], s["feasible_deg"].is_null() ? json(nullptr) : s["feasible_deg"][0],
                     s["feasible_deg"].is_null() ? json(nullptr) : s["feasible_deg"][1], s["width_deg"]});
                corridors.push_back(std::move(s));
            }
            json summary = {
                {"goal", goal}, {"flight_path_angle_bounds_deg", {c.lo, c.hi}}, {"corridors", corridors}};
            if (c.success_goal) summary["success"] = criteria;
            out.result = {
                {"summary", summary},
                {"table",
                 {{"columns", {"v_inf_mps", "feasible_steep_deg", "feasible_shallow_deg", "width_deg"}},
                  {"rows", rows}}},
                {"spec", spec}};
            // The chart's answer: how many V-infinities have a corridor, and the widest.
            std::size_t with_band = 0;
            json widest = nullptr, widest_v_inf = nullptr;
            for (const auto& row : rows) {
                if (!row[3].is_number() || !(row[3].get<double>() > 0.0)) continue;
                ++with_band;
                if (widest.is_null() || row[3].get<double>() > widest.get<double>()) {
                    widest = row[3];
                    widest_v_inf = row[0];
                }
            }
            out.result["headline"] =
                json::array({headline_item("v_inf_count", "V-infinities scanned", c.v_inf.size()),
                             headline_item("with_corridor", "with a feasible corridor", with_band),
                             headline_item("widest_width_deg", "widest corridor", widest, "deg"),
                             headline_item("widest_v_inf_mps", "at V-infinity", widest_v_inf, "m/s")});
        }
        ctx.report(1.0);
        return out;
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
