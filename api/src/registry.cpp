#include <algorithm>
#include <charconv>
#include <cmath>
#include <iomanip>
#include <mutex>
#include <sstream>

#include "aga/api/errors.hpp"
#include "aga/api/failure.hpp"
#include "aga/api/job.hpp"
#include "aga/api/jobs.hpp"
#include "aga/computation_error.hpp"
#include "aga/ephemeris/errors.hpp"

namespace aga::api {

namespace {

// The job boundary: the expected failures of the layers below become RunError with
// the same message (errors.hpp); everything else goes on as it is (ValidationError, Cancelled,
// RunError, and the bugs, which the callers report as internal errors).
template <class F>
auto reporting_run_errors(F&& f) -> decltype(f()) {
    try {
        return f();
    } catch (const aga::ComputationError& e) {
        throw RunError(e.what());
    } catch (const aga::ephemeris::EphemerisError& e) {
        throw RunError(e.what());
    }
}

// Every result carries `warnings` (docs/api.md): the input's, then the run's own.
void with_warnings(JobOutput& out, const ParsedSpec& spec) {
    if (!out.result.is_object()) return;
    json all = warnings_json(spec.warnings());
    if (const auto it = out.result.find("warnings"); it != out.result.end() && it->is_array())
        for (const auto& w : *it) all.push_back(w);
    out.result["warnings"] = std::move(all);
}

JobType with_run_errors(JobType type) {
    type.run = [run = std::move(type.run)](const ParsedSpec& spec, const JobContext& ctx) {
        JobOutput out = reporting_run_errors([&] { return run(spec, ctx); });
        with_warnings(out, spec);
        return out;
    };
    if (type.aggregate)
        type.aggregate = [aggregate = std::move(type.aggregate)](const ParsedSpec& spec,
                                                                 const std::vector<TaskResult>& results,
                                                                 const JobContext& ctx) {
            JobOutput out = reporting_run_errors([&] { return aggregate(spec, results, ctx); });
            with_warnings(out, spec);
            return out;
        };
    return type;
}

// The one table of job types. A new type is one file in api/src/jobs/ plus one line here.
const std::vector<JobType>& registry() {
    static const std::vector<JobType> types = [] {
        // The types whose spec flies a control (a simulate or patch spec) accept a drag-tracking
        // reference by optimize job id (docs/service.md, "References by job id").
        const auto flies_control = [](JobType type) {
            type.resolve_references = resolve_control_reference;
            return type;
        };
        const auto task_of_a_fan_out = [](JobType type) {
            type.internal = true;
            return type;
        };
        std::vector<JobType> t;
        t.push_back(flies_control(make_simulate_job()));
        t.push_back(flies_control(make_compare_job()));
        t.push_back(make_sleep_job());
        t.push_back(make_aerodb_job());
        t.push_back(flies_control(make_optimize_job()));
        t.push_back(task_of_a_fan_out(make_optimize_island_job()));
        t.push_back(flies_control(make_montecarlo_job()));
        t.push_back(task_of_a_fan_out(make_montecarlo_chunk_job()));
        t.push_back(flies_control(make_patch_job()));
        t.push_back(task_of_a_fan_out(make_patch_island_job()));
        t.push_back(make_sweep_job());
        t.push_back(flies_control(make_corridor_job()));
        for (auto& type : t) type = with_run_errors(std::move(type));
        return t;
    }();
    return types;
}

}  // namespace

json warnings_json(const std::vector<Warning>& warnings) {
    json out = json::array();
    for (const auto& w : warnings)
        out.push_back({{"code", w.code}, {"field", w.field}, {"message", w.message}});
    return out;
}

const JobType* find_job_type(std::string_view name) {
    for (const auto& t : registry())
        if (t.name == name) return &t;
    return nullptr;
}

std::vector<std::string> job_type_names() {
    std::vector<std::string> names;
    for (const auto& t : registry()) names.push_back(t.name);
    return names;
}

namespace {

// The job document's own keys checked: its type, and {"type", "name"} as the normalised job has
// them; the spec is the type's to read.
const JobType& job_header(const json& job, json& out) {
    if (!job.is_object())
        throw ValidationError("", "a job must be a JSON object {\"type\", \"name\", \"spec\"}");
    for (auto it = job.begin(); it != job.end(); ++it) {
        if (it.key() != "type" && it.key() != "name" && it.key() != "spec")
            throw ValidationError(it.key(),
                                  "unknown key '" + it.key() + "'; a job has 'type', 'name' and 'spec'");
    }
    if (!job.contains("type") || !job["type"].is_string())
        throw ValidationError("type", "missing or non-string 'type'");
    const auto type = job["type"].get<std::string>();
    const JobType* jt = find_job_type(type);
    if (!jt) {
        std::string known;
        for (const auto& n : job_type_names()) known += (known.empty() ? "" : ", ") + n;
        throw ValidationError("type", "unknown job type '" + type + "'; known types: " + known);
    }
    out["type"] = type;
    if (job.contains("name")) {
        if (!job["name"].is_string()) throw ValidationError("name", "'name' must be a string");
        // Characters are Unicode code points: the parser has checked the UTF-8, so each code
        // point is one byte that is not a continuation byte (10xxxxxx, RFC 3629 section 3).
        const std::string& name = job["name"].get_ref<const std::string&>();
        const auto characters = std::count_if(name.begin(), name.end(), [](char ch) {
            return (static_cast<unsigned char>(ch) & 0xC0) != 0x80;
        });
        if (characters > 200)
            throw ValidationError(
                "name", "'name' is longer than 200 characters (" + std::to_string(characters) + ")");
        out["name"] = job["name"];
    }
    if (!job.contains("spec") || !job["spec"].is_object())
        throw ValidationError("spec", "missing 'spec' object");
    return *jt;
}

}  // namespace

ParsedJob parse_job(const json& job, const ValidationContext& ctx) {
    ParsedJob parsed;
    json out = json::object();
    const JobType& jt = job_header(job, out);
    parsed.type = &jt;
    parsed.spec = jt.read(job["spec"], ctx);
    if (jt.check) jt.check(parsed.spec, ctx);
    out["spec"] = parsed.spec.normalised();
    parsed.job = std::move(out);
    return parsed;
}

double check_job_passes(const json& job, const ValidationContext& ctx) {
    json out = json::object();
    const JobType& jt = job_header(job, out);
    const ParsedSpec spec = jt.read(job["spec"], ctx);
    if (jt.check) jt.check(spec, ctx);
    return jt.passes ? jt.passes(spec) : 1.0;
}

void check_job(const json& job, const ValidationContext& ctx) { check_job_passes(job, ctx); }

json validate_job(const json& job, const ValidationContext& ctx) { return parse_job(job, ctx).job; }

json validate_job(const json& job, const FilePolicy& files, const JobLimits& limits,
                  const aga::ephemeris::Ephemeris* eph) {
    ValidationContext ctx;
    ctx.files = files;
    ctx.limits = limits;
    ctx.ephemeris = eph;
    return validate_job(job, ctx);
}

JobOutput run_job(const json& job, const JobContext& ctx) {
    // A model built while validating (a waverider of a simulate spec) can be cancelled; its
    // progress is not reported (the run's own progress starts after it).
    // The spec is read once: the settings read from the job as given are the ones run (a
    // normalised spec reads to the same settings, which is what the daemon's worker reads).
    const ParsedJob parsed = parse_job(job, ctx.validation());
    return parsed.type->run(parsed.spec, ctx);
}

std::string TrajectoryTable::to_csv() const {
    // std::to_chars without a precision writes the shortest text that parses back to the same
    // double (C++17 [charconv.to.chars]); setprecision(17) wrote 162545.60000000009 for 162545.6.
    std::string out;
    for (std::size_t i = 0; i < columns.size(); ++i) out += (i ? "," : "") + columns[i];
    out += '\n';
    char buf[32];
    for (const auto& row : rows) {
        for (std::size_t i = 0; i < row.size(); ++i) {
            if (i) out += ',';
            if (!std::isfinite(row[i])) continue;
            const auto r = std::to_chars(buf, buf + sizeof buf, row[i]);
            out.append(buf, r.ptr);
        }
        out += '\n';
    }
    return out;
}

json TrajectoryTable::to_table_json() const {
    json rs = json::array();
    for (const auto& row : rows) {
        json r = json::array();
        for (double v : row) r.push_back(std::isfinite(v) ? json(v) : json(nullptr));
        rs.push_back(std::move(r));
    }
    return {{"columns", columns}, {"rows", std::move(rs)}};
}

json TrajectoryTable::to_json() const {
    json arr = json::array();
    for (const auto& row : rows) {
        json o = json::object();
        for (std::size_t i = 0; i < columns.size() && i < row.size(); ++i)
            o[columns[i]] = std::isfinite(row[i]) ? json(row[i]) : json(nullptr);
        arr.push_back(std::move(o));
    }
    return arr;
}

// ---- tasks of fanned-out jobs ----

TaskResult run_task(const json& task, const JobContext& ctx) {
    TaskResult r;
    try {
        JobOutput out = run_job(task, ctx);
        r.succeeded = true;
        r.result = std::move(out.result);
    } catch (...) {
        // A case's failure is recorded as agad records a job's (classify_failure); only a bug
        // keeps its text, for the log.
        const Failure f = classify_failure(std::current_exception(), internal_task_error);
        if (f.kind == Failure::Kind::cancelled) throw;
        r.error = f.message_with_field();
        if (f.kind == Failure::Kind::internal) r.internal_detail = f.detail;
    }
    return r;
}

void throw_task_failure(const TaskResult& r) {
    // The fixed text of an internal failure is all the store keeps of it, so it is recognised by
    // that text: the job then fails as internal too, not as run_failed with a generic message.
    if (r.error == internal_task_error)
        throw std::logic_error("a task of the job failed with an internal error");
    throw RunError(r.error);
}

namespace {
std::string csv_field(const json& v) {
    if (v.is_null()) return "";
    std::string text;
    if (v.is_number_float()) {
        std::ostringstream os;
        os << std::setprecision(17) << v.get<double>();
        text = os.str();
    } else if (v.is_string()) {
        text = v.get<std::string>();
    } else {
        text = v.dump();
    }
    if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
    std::string q = "\"";
    for (char c : text) {
        if (c == '"') q += '"';
        q += c;
    }
    return q + "\"";
}
}  // namespace

std::string table_to_csv(const json& table) {
    std::string out;
    const json& columns = table.at("columns");
    for (std::size_t i = 0; i < columns.size(); ++i) out += (i ? "," : "") + csv_field(columns[i]);
    out += '\n';
    for (const auto& row : table.at("rows")) {
        for (std::size_t i = 0; i < row.size(); ++i) out += (i ? "," : "") + csv_field(row[i]);
        out += '\n';
    }
    return out;
}

}  // namespace aga::api
