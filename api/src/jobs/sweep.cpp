// `sweep`: one base job of any other type run over axes of values, one task per case.
//
//   {"base": {"type": T, "spec": {...}},
//    "axes": [{"path": "initial_state.velocity_mps", "values": [9000, 10000]}
//           | {"path": P, "from": a, "to": b, "count": n}        (n values, ends included)
//           | {"path": P, "from": a, "to": b, "step": s}],       (a, a+s, ... up to b)
//    "combine": "grid" | "zip",                                   (default grid)
//    "outputs": ["summary.velocity_bending_deg", ...]}            (dotted paths into each result)
//
// `from`/`to` may be epoch strings (e.g. "2004-03-02T00:00:00 UTC"); the values are then
// written as TDB calendar strings and `step` is in days. Paths are dotted keys into the base
// job's spec (a number selects a list element). Grid: the first axis varies slowest.
//
// The case is the unit of work: `tasks` expands the validated spec into one job document per
// case, which the daemon stores and leases like any other task, and `aggregate` tabulates the
// outcomes in case order. Every case is validated at submission, so a bad case is a 400 naming
// the case and the field, never a surprise half-way through the sweep.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>

#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/executor.hpp"

namespace aga::api {

namespace {

using Path = std::vector<std::string>;

Path split_path(const std::string& text, const std::string& field) {
    Path p;
    std::string seg;
    for (std::size_t i = 0; i <= text.size(); ++i) {
        if (i == text.size() || text[i] == '.') {
            if (seg.empty())
                throw ValidationError(
                    field,
                    "'" + text + "' is not a dotted path (empty segment); e.g. 'initial_state.velocity_mps'");
            p.push_back(seg);
            seg.clear();
        } else {
            seg += text[i];
        }
    }
    return p;
}

bool is_index(const std::string& s) {
    return !s.empty() && s.size() < 10 &&
           std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

const json* resolve(const json& doc, const Path& p) {
    const json* node = &doc;
    for (const auto& seg : p) {
        if (node->is_object()) {
            const auto it = node->find(seg);
            if (it == node->end()) return nullptr;
            node = &*it;
        } else if (node->is_array() && is_index(seg)) {
            const std::size_t i = std::stoul(seg);
            if (i >= node->size()) return nullptr;
            node = &(*node)[i];
        } else {
            return nullptr;
        }
    }
    return node;
}

// Sets the value at `p`, creating the objects on the way (the path was checked against the
// normalised base spec, where defaults exist that the spec as written may omit).
void assign(json& doc, const Path& p, const json& value) {
    json* node = &doc;
    for (std::size_t k = 0; k < p.size(); ++k) {
        const bool last = k + 1 == p.size();
        if (node->is_array() && is_index(p[k]) && std::stoul(p[k]) < node->size()) {
            node = &(*node)[std::stoul(p[k])];
        } else {
            if (!node->is_object()) *node = json::object();
            node = &(*node)[p[k]];
        }
        if (last) *node = value;
    }
}

// TDB seconds past J2000 as "YYYY-MM-DDTHH:MM:SS.sss TDB", which parse_epoch_tdb reads back.
// Days to the proleptic Gregorian calendar: H. Hinnant's civil_from_days algorithm.
std::string tdb_calendar(double tdb_s) {
    const long long ms = std::llround(tdb_s * 1000.0) + 43200000LL;  // since 2000-01-01T00:00 TDB
    long long day = ms / 86400000LL;
    long long in_day = ms % 86400000LL;
    if (in_day < 0) {
        in_day += 86400000LL;
        --day;
    }
    long long z = day + 10957 + 719468;  // 1970-01-01 is 10957 days before 2000-01-01
    const long long era = (z >= 0 ? z : z - 146096) / 146097;
    const long long doe = z - era * 146097;
    const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    long long y = yoe + era * 400;
    const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    const long long mp = (5 * doy + 2) / 153;
    const long long d = doy - (153 * mp + 2) / 5 + 1;
    const long long m = mp < 10 ? mp + 3 : mp - 9;
    if (m <= 2) ++y;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld.%03lld TDB", y, m, d,
                  in_day / 3600000, (in_day / 60000) % 60, (in_day / 1000) % 60, in_day % 1000);
    return buf;
}

struct Axis {
    std::string path_text;
    Path path;
    json values;  // an array
};

struct Sweep {
    json normalized;
    json base;  // {"type", "spec"} as given
    std::vector<Axis> axes;
    bool zip = false;
    std::vector<std::pair<std::string, Path>> outputs;
    std::size_t cases = 0;
};

double epoch_seconds(const json& v, const std::string& field) {
    try {
        return builtin_ephemeris().parse_epoch(v.get<std::string>());
    } catch (const std::exception& e) {
        throw ValidationError(field, "'" + v.get<std::string>() + "' is not an epoch: " + e.what());
    }
}

json axis_values(const Reader& a, std::size_t max_cases) {
    const bool has_values = a.has("values"), has_count = a.has("count"), has_step = a.has("step");
    if (has_values + has_count + has_step != 1 || (has_values && (a.has("from") || a.has("to"))))
        a.fail("values", "an axis has either 'values' (a list) or 'from', 'to' and one of 'count' or 'step'");
    if (has_values) {
        a.allow_only({"path", "values"});
        const json& v = a.raw("values");
        if (!v.is_array()) a.fail("values", "'" + a.field("values") + "' must be a list");
        if (v.empty())
            a.fail("values", "'" + a.field("values") + "' is empty; an axis needs at least one value");
        if (v.size() > max_cases)
            a.fail("values", "'" + a.field("values") + "' has " + std::to_string(v.size()) +
                                 " values; a sweep has at most " + std::to_string(max_cases) + " cases");
        for (std::size_t i = 0; i < v.size(); ++i)
            if (v[i].is_null())
                throw ValidationError(a.field("values") + "[" + std::to_string(i) + "]",
                                      "an axis value must not be null");
        return v;
    }
    a.allow_only({"path", "from", "to", "count", "step"});
    const json& from = a.raw("from");
    const json& to = a.raw("to");
    const bool epochs = from.is_string() && to.is_string();
    if (!epochs && !(from.is_number() && to.is_number()))
        a.fail("from", "'from' and '" + a.field("to") + "' must both be numbers or both epoch strings");
    const double lo = epochs ? epoch_seconds(from, a.field("from")) : from.get<double>();
    const double hi = epochs ? epoch_seconds(to, a.field("to")) : to.get<double>();
    std::vector<double> xs;
    if (has_count) {
        const std::size_t n = a.whole("count", 0, Range::closed(1, static_cast<double>(max_cases)));
        for (std::size_t i = 0; i < n; ++i)
            xs.push_back(n == 1 ? lo : lo + (hi - lo) * static_cast<double>(i) / static_cast<double>(n - 1));
        if (n > 1) xs.back() = hi;  // exactly the end the user gave
    } else {
        const double step = a.number("step", Range::positive()) * (epochs ? 86400.0 : 1.0);
        const double span = std::abs(hi - lo);
        // A small relative slack, so that an end reached by whole steps is not lost to rounding.
        const double n = std::floor(span / step * (1.0 + 1e-12) + 1e-9) + 1.0;
        if (n > static_cast<double>(max_cases))
            a.fail("step", "'" + a.field("step") + "' gives " + std::to_string(static_cast<long long>(n)) +
                               " values; a sweep has at most " + std::to_string(max_cases) + " cases");
        const double dir = hi >= lo ? 1.0 : -1.0;
        for (long long i = 0; i < static_cast<long long>(n); ++i)
            xs.push_back(lo + dir * step * static_cast<double>(i));
    }
    json out = json::array();
    for (double x : xs) out.push_back(epochs ? json(tdb_calendar(x)) : json(x));
    return out;
}

std::string describe_case(const Sweep& s, const std::vector<std::size_t>& at) {
    std::string d;
    for (std::size_t i = 0; i < s.axes.size(); ++i)
        d += (i ? ", " : "") + s.axes[i].path_text + " = " + s.axes[i].values[at[i]].dump();
    return d;
}

// The value index of each axis for case k.
std::vector<std::size_t> case_indices(const Sweep& s, std::size_t k) {
    std::vector<std::size_t> at(s.axes.size());
    if (s.zip) {
        std::fill(at.begin(), at.end(), k);
        return at;
    }
    for (std::size_t i = s.axes.size(); i-- > 0;) {
        const std::size_t n = s.axes[i].values.size();
        at[i] = k % n;
        k /= n;
    }
    return at;
}

// Writes case k's axis values into a job document that holds the base.
void assign_case(json& job, const Sweep& s, std::size_t k) {
    const auto at = case_indices(s, k);
    for (std::size_t i = 0; i < s.axes.size(); ++i)
        assign(job["spec"], s.axes[i].path, s.axes[i].values[at[i]]);
}

json case_job(const Sweep& s, std::size_t k) {
    json job = {{"type", s.base["type"]}, {"spec", s.base["spec"]}};
    assign_case(job, s, k);
    return job;
}

// True when assign() of the path into the document only replaces or adds its leaf: every step
// before it is a key of an object or an index inside an array, and the leaf's parent is an
// object or an array holding that index (anything else would make assign turn a node into an
// object, an edit that later cases would see).
bool assigns_only_the_leaf(const json& doc, const Path& p) {
    const json* node = &doc;
    for (std::size_t k = 0; k < p.size(); ++k) {
        const bool last = k + 1 == p.size();
        if (node->is_array() && is_index(p[k]) && std::stoul(p[k]) < node->size())
            node = &(*node)[std::stoul(p[k])];
        else if (node->is_object() && (last || node->contains(p[k])))
            node = last ? node : &(*node)[p[k]];
        else
            return false;
    }
    return true;
}

// True when one document can be rewritten from case to case and still equal, case by case, the
// copy of the base that case_job makes: every case then writes the same leaves and nothing else.
// That needs every path to touch only its leaf in the base, and no path to run through another's
// value (a.b beside a.b.c).
bool cases_share_one_document(const Sweep& s) {
    for (const auto& a : s.axes) {
        if (!assigns_only_the_leaf(s.base["spec"], a.path)) return false;
        for (const auto& b : s.axes)
            if (&a != &b && a.path.size() <= b.path.size() &&
                std::equal(a.path.begin(), a.path.end(), b.path.begin()))
                return false;
    }
    return true;
}

// Reads a sweep spec; its cases are validated by check_cases, at submission only.
Sweep read_sweep(const json& spec, const ValidationContext& vc) {
    const Reader r(spec, "spec", vc);
    r.allow_only({"base", "axes", "combine", "outputs"});
    const std::size_t max_cases = vc.limits.max_sweep_cases;
    Sweep s;
    const Reader b = r.object("base");
    b.allow_only({"type", "name", "spec"});
    const std::string type = b.string("type");
    if (type == "sweep") b.fail("type", "a sweep's base cannot be another sweep; give several axes instead");
    if (!find_job_type(type)) b.fail("type", "unknown job type '" + type + "'");
    if (!b.raw("spec").is_object()) b.fail("spec", "'spec.base.spec' must be an object");
    s.base = {{"type", type}};
    s.base["spec"] = b.raw("spec");
    // The base itself must be a valid job: its errors name spec.base.spec.*.
    json base_norm;
    try {
        base_norm = validate_job(s.base, vc.nested());
    } catch (const ValidationError& e) {
        throw ValidationError("spec.base" + (e.field().empty() ? "" : "." + e.field()), e.what());
    }

    const json& axes = r.raw("axes");
    if (!axes.is_array() || axes.empty())
        r.fail("axes",
               "'spec.axes' must be a non-empty list of {\"path\", \"values\" | \"from\", \"to\", \"count\" "
               "| \"step\"}");
    for (std::size_t i = 0; i < axes.size(); ++i) {
        const std::string field = "spec.axes[" + std::to_string(i) + "]";
        if (!axes[i].is_object()) throw ValidationError(field, "'" + field + "' must be an object");
        const Reader a = r.reader(axes[i], field);
        Axis ax;
        ax.path_text = a.string("path");
        ax.path = split_path(ax.path_text, a.field("path"));
        if (!resolve(s.base["spec"], ax.path) && !resolve(base_norm["spec"], ax.path))
            a.fail("path", "'" + ax.path_text + "' is not a key of the base " + type +
                               " spec (give a dotted path such as 'initial_state.velocity_mps')");
        for (const auto& other : s.axes)
            if (other.path_text == ax.path_text) a.fail("path", "two axes vary '" + ax.path_text + "'");
        ax.values = axis_values(a, max_cases);
        s.axes.push_back(std::move(ax));
    }
    s.zip = r.choice("combine", "grid", {"grid", "zip"}) == "zip";
    long double cases = 1;
    for (const auto& ax : s.axes) {
        if (s.zip && ax.values.size() != s.axes.front().values.size())
            r.fail("axes", "with \"combine\": \"zip\" every axis needs the same number of values ('" +
                               ax.path_text + "' has " + std::to_string(ax.values.size()) + ", '" +
                               s.axes.front().path_text + "' has " +
                               std::to_string(s.axes.front().values.size()) + ")");
        cases = s.zip ? static_cast<long double>(ax.values.size())
                      : cases * static_cast<long double>(ax.values.size());
    }
    if (cases > static_cast<long double>(max_cases))
        r.fail("axes", "the sweep has " + std::to_string(static_cast<long long>(cases)) +
                           " cases; this agad allows at most " + std::to_string(max_cases) +
                           " (--max-sweep-cases)");
    s.cases = static_cast<std::size_t>(cases);

    json outputs = json::array();
    if (r.has("outputs")) {
        const json& o = r.raw("outputs");
        if (!o.is_array()) r.fail("outputs", "'spec.outputs' must be a list of dotted result paths");
        for (std::size_t i = 0; i < o.size(); ++i) {
            const std::string field = "spec.outputs[" + std::to_string(i) + "]";
            if (!o[i].is_string())
                throw ValidationError(field,
                                      "an output must be a dotted path string, e.g. 'summary.max_g_load'");
            s.outputs.emplace_back(o[i].get<std::string>(), split_path(o[i].get<std::string>(), field));
            outputs.push_back(o[i]);
        }
    }

    json n = json::object();
    n["base"] = s.base;
    if (b.has("name")) n["base"]["name"] = b.raw("name");
    n["axes"] = json::array();
    for (const auto& ax : s.axes) n["axes"].push_back({{"path", ax.path_text}, {"values", ax.values}});
    n["combine"] = s.zip ? "zip" : "grid";
    n["outputs"] = outputs;
    s.normalized = std::move(n);
    return s;
}

// At submission: every case must be a valid job, so that a bad case is a 400 naming the case
// and the field, not a failed case half-way through the sweep.
// The work is bounded as a product: the passes of every case together (10,000 cases of an
// optimize each within --max-evaluations would be 10,000 times that limit) against the same
// --max-evaluations a single job's evaluations are held to.
void check_cases(const Sweep& s, const ValidationContext& vc) {
    double passes = 0.0;
    // One document rewritten case by case instead of a copy of the base for each (6 % of the
    // instructions of checking a 1,000-case sweep of a patch job).
    const bool reuse = cases_share_one_document(s);
    json job = reuse ? case_job(s, 0) : json();
    for (std::size_t k = 0; k < s.cases; ++k) {
        try {
            if (reuse)
                assign_case(job, s, k);
            else
                job = case_job(s, k);
            passes += check_job_passes(job, vc.nested());
        } catch (const ValidationError& e) {
            throw ValidationError("spec.base" + (e.field().empty() ? "" : "." + e.field()),
                                  "case " + std::to_string(k) + " of " + std::to_string(s.cases) + " (" +
                                      describe_case(s, case_indices(s, k)) + "): " + e.what());
        }
        if (passes > vc.limits.max_evaluations) {
            const double per_case = passes / static_cast<double>(k + 1);
            auto whole = [](double v) { return std::to_string(static_cast<long long>(std::llround(v))); };
            throw ValidationError(
                "spec.axes", "the sweep's " + std::to_string(s.cases) + " cases fly about " +
                                 whole(per_case * static_cast<double>(s.cases)) + " passes in all (cases x " +
                                 whole(per_case) + " passes per " + s.base["type"].get<std::string>() +
                                 " case), more than this service allows (" +
                                 whole(vc.limits.max_evaluations) +
                                 "; agad --max-evaluations raises it): fewer cases or a smaller base job");
        }
    }
}

std::vector<json> case_jobs(const Sweep& s, const ValidationContext&) {
    std::vector<json> tasks;
    tasks.reserve(s.cases);
    for (std::size_t k = 0; k < s.cases; ++k) tasks.push_back(case_job(s, k));
    return tasks;
}

JobOutput tabulate(const Sweep& s, const std::vector<TaskResult>& results, const JobContext&) {
    json columns = json::array();
    for (const auto& ax : s.axes) columns.push_back(ax.path_text);
    for (const auto& o : s.outputs) columns.push_back(o.first);
    columns.push_back("status");
    columns.push_back("error");
    json rows = json::array();
    std::size_t ok = 0;
    for (std::size_t k = 0; k < s.cases; ++k) {
        const auto at = case_indices(s, k);
        json row = json::array();
        for (std::size_t i = 0; i < s.axes.size(); ++i) row.push_back(s.axes[i].values[at[i]]);
        const TaskResult* r = k < results.size() ? &results[k] : nullptr;
        for (const auto& o : s.outputs) {
            const json* v = r && r->succeeded ? resolve(r->result, o.second) : nullptr;
            row.push_back(v ? *v : json(nullptr));
        }
        const bool succeeded = r && r->succeeded;
        ok += succeeded;
        row.push_back(succeeded ? "succeeded" : "failed");
        row.push_back(succeeded ? json(nullptr)
                                : json(r ? r->error : std::string("the case has no outcome")));
        rows.push_back(std::move(row));
    }
    JobOutput out;
    out.result = {{"summary", {{"cases", s.cases}, {"succeeded", ok}, {"failed", s.cases - ok}}},
                  {"table", {{"columns", columns}, {"rows", rows}}},
                  {"spec", s.normalized}};
    out.result["headline"] =
        json::array({headline_item("cases", "cases", s.cases), headline_item("succeeded", "succeeded", ok),
                     headline_item("failed", "failed", s.cases - ok)});
    return out;
}

}  // namespace

JobType make_sweep_job() {
    JobDef<Sweep> t;
    t.name = "sweep";
    t.description = "a base job over axes of values (grid or zip), one case per combination, tabulated";
    t.read = read_sweep;
    t.normalised = [](const Sweep& s) { return s.normalized; };
    t.check = check_cases;
    t.tasks = case_jobs;
    t.aggregate = tabulate;
    // In-process (`aga run`): the same tasks on threads, the same table.
    t.run = [](const Sweep& s, const JobContext& ctx) -> JobOutput {
        const std::vector<json> jobs = case_jobs(s, ctx.validation());
        std::vector<TaskResult> results(jobs.size());
        std::atomic<std::size_t> done{0};
        std::atomic<bool> cancelled{false};  // seen by one case: the cases running stop too
        std::mutex progress_mutex;
        JobContext inner = ctx;
        inner.progress = {};
        inner.cancelled = [&] { return cancelled.load() || (ctx.cancelled && ctx.cancelled()); };
        // run_task turns every failure of a case into its outcome; only Cancelled comes out, and
        // the executor then starts no further case and rethrows it.
        parallel_for(
            jobs.size(),
            [&](std::size_t k) {
                try {
                    results[k] = run_task(jobs[k], inner);
                } catch (const Cancelled&) {
                    cancelled = true;
                    throw;
                }
                const std::size_t n = ++done;
                std::lock_guard lock(progress_mutex);
                ctx.report(static_cast<double>(n) / static_cast<double>(jobs.size()));
                ctx.report_detail({{"cases_done", n}, {"cases", jobs.size()}});
            },
            with_threads(ctx.threads));
        return tabulate(s, results, ctx);
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
