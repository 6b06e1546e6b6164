#pragma once
// The job model shared by `aga run` and `agad`: a job is {"type", "name", "spec"}; each type
// validates its spec into settings (filling defaults) and runs it, returning a result document
// and, optionally, a trajectory table. One registry holds every type, so the daemon serves
// whatever the job layer knows.

#include <atomic>
#include <cmath>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "aga/api/context.hpp"
#include "aga/api/file_policy.hpp"
#include "aga/api/job_index.hpp"
#include "aga/api/limits.hpp"

namespace aga::ephemeris {
class Ephemeris;
}

namespace aga::api {

using json = nlohmann::json;

// Invalid input: `field` is the dotted path of the offending key (e.g.
// "spec.initial_state.velocity_mps"); the daemon answers 400, `aga` exits 2.
class ValidationError : public std::runtime_error {
public:
    ValidationError(std::string field, const std::string& message)
        : std::runtime_error(message), m_field(std::move(field)) {}
    const std::string& field() const noexcept { return m_field; }

private:
    std::string m_field;
};

// Thrown from inside a runner when JobContext::cancelled() became true at a check point.
class Cancelled : public std::runtime_error {
public:
    Cancelled() : std::runtime_error("job cancelled") {}
};

// A time series: named columns (with units in the names), one row per output point.
struct TrajectoryTable {
    std::vector<std::string> columns;
    std::vector<std::vector<double>> rows;

    // Numbers in both forms are written in the shortest text that reads back to the same double.
    std::string to_csv() const;
    json to_json() const;        // a list of {column: value} objects (keys sorted: column order lost)
    json to_table_json() const;  // {"columns": [...], "rows": [[...], ...]}: column order kept
};

// What a runner may use while it works. Both callbacks are optional.
struct JobContext {
    std::function<void(double)> progress;  // fraction done in [0, 1]
    std::function<bool()> cancelled;       // polled at check points; true -> throw Cancelled
    // What the fraction stands for, for the jobs that know (docs/api.md "progress_detail"):
    // optimize {"generation", "generations", "evaluations", "best"}, montecarlo {"samples_done",
    // "samples"} (and "phase"), patch with optimisation {"evaluations", "evaluations_total"},
    // sweep/corridor {"cases_done", "cases"}. Optional; called from the thread that reports progress.
    std::function<void(const json&)> progress_detail;
    std::size_t max_trajectory_points = 200000;
    // The kernels loaded by `agad --kernels` / `aga --kernels`; null: the built-in ephemeris.
    const aga::ephemeris::Ephemeris* ephemeris = nullptr;
    // Threads a fanned-out job (sweep) may use when it runs its tasks in-process (`aga run`);
    // 0: std::thread::hardware_concurrency(). The daemon runs tasks on its worker pool instead.
    unsigned threads = 0;
    // Which files a spec may name (aga/api/file_policy.hpp): `aga run` reads local paths, agad
    // nothing or names under --data-dir. run_job applies it for the whole run.
    FilePolicy files = FilePolicy::refuse();
    JobLimits limits;  // how much work a spec may ask for (agad's flags); run_job applies it

    void report(double fraction) const {
        if (progress) progress(fraction);
    }
    void report_detail(const json& detail) const {
        if (progress_detail) progress_detail(detail);
    }
    void check_cancel() const {
        if (cancelled && cancelled()) throw Cancelled();
    }
    // The context a runner reads a spec (or a part of one) in: this job's files, limits and
    // ephemeris.
    ValidationContext validation() const {
        ValidationContext v;
        v.files = files;
        v.limits = limits;
        v.ephemeris = ephemeris;
        return v;
    }
    // What a model build reports to: this job's cancellation (the build stops with Cancelled).
    std::function<void(double)> build_progress() const {
        return [this](double) { check_cancel(); };
    }
};

// A result number: NaN and infinities (a pass that never left, an undefined angle) become null.
inline json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// One line of a result's `headline` (docs/api.md, "Headline"): the few numbers a designer came
// for, first in the viewer. `value` is a number (null when it does not exist) or a word (an
// outcome); `limit`, when the spec set one, is what `value` must not exceed.
inline json headline_item(const std::string& name, const std::string& label, json value,
                          const std::string& unit = "", json limit = nullptr) {
    json item = {{"name", name}, {"label", label}, {"value", std::move(value)}, {"unit", unit}};
    if (!limit.is_null()) item["limit"] = std::move(limit);
    return item;
}

struct JobOutput {
    json result;  // the result document: {"summary": {...}, "spec": {...}, ...}
    std::optional<TrajectoryTable> trajectory;
    // The gravity-assist pass of the same arrival (compare, optimize, patch): served at
    // /v1/jobs/{id}/trajectory?pass=ga, so a viewer overlays GA and AGA.
    std::optional<TrajectoryTable> ga_trajectory;
};

// What one task of a fanned-out job produced (a sweep's case): the task's result document, or
// the message of its failure. A failed task does not fail the job; its aggregate says so.
struct TaskResult {
    bool succeeded = false;
    json result;        // the task's result document (null when it failed)
    std::string error;  // why it failed, for users (empty when it succeeded); internal_task_error for a bug
    // A failure that was a bug: the exception's text, for the log only (never stored, never shown).
    std::string internal_detail;
};

// The message of a task that failed with an internal error (what run_task records and the store
// keeps in place of the exception's text).
inline constexpr const char* internal_task_error = "the case failed with an internal error";

// For a job whose result needs every task (optimize's islands, Monte Carlo chunks): rethrows a
// failed task's outcome as the job's, RunError with its message, or an internal error (a
// std::logic_error, whose text goes only to the log) for a task that failed with one.
[[noreturn]] void throw_task_failure(const TaskResult& failed);

// An input that is valid but almost surely not what was meant (a speed in km/s typed as m/s, an
// entry that starts climbing), or an outcome a result should not be read without (a pass that
// ran to the time limit, a table held past its end). A value, not an error: the job runs, and
// its result, the POST's 202 and `aga validate` / `aga run` carry it (docs/api.md, "Warnings").
struct Warning {
    std::string code;     // e.g. "speed_below_circular"
    std::string field;    // the dotted path of the key it is about ("" for the run as a whole)
    std::string message;  // a sentence for a person, with the values and units
};
json warnings_json(const std::vector<Warning>& warnings);  // [{"code", "field", "message"}, ...]

// A spec read by its job type: the type's own settings (a SimulateSpec, a sweep's axes, ...)
// behind a handle, with the type's normalised() (the document with defaults filled in that the
// store keeps). Made by JobType::read, taken by the same type's run, tasks and aggregate, so
// that a spec is read once per run. Cheap to copy (the settings are shared, never modified).
class ParsedSpec {
public:
    template <class Spec>
    using Normalise = std::function<json(const Spec&)>;

    ParsedSpec() = default;
    template <class Spec>
    ParsedSpec(std::shared_ptr<const Spec> spec, std::shared_ptr<const Normalise<Spec>> normalise,
               std::vector<Warning> warnings = {})
        : m_spec(std::move(spec)),
          m_tag(&tag<Spec>),
          m_normaliser(std::move(normalise)),
          m_normalise([](const void* f, const void* s) {
              return (*static_cast<const Normalise<Spec>*>(f))(*static_cast<const Spec*>(s));
          }),
          m_warnings(std::move(warnings)) {}

    // The normalised document, written on each call (a caller that only checks a spec, such
    // as a sweep's check of its cases, never pays for it).
    json normalised() const { return m_normalise ? m_normalise(m_normaliser.get(), m_spec.get()) : json(); }
    // What the spec's input looks like it did not mean (JobDef::warnings).
    const std::vector<Warning>& warnings() const noexcept { return m_warnings; }
    // The settings, as the type that read them made them; asking for another type is a bug.
    template <class Spec>
    const Spec& get() const {
        if (m_tag != &tag<Spec> || !m_spec)
            throw std::logic_error("a parsed spec was taken as another type's");
        return *static_cast<const Spec*>(m_spec.get());
    }

private:
    template <class Spec>
    static constexpr char tag = 0;  // its address names the type
    std::shared_ptr<const void> m_spec;
    const char* m_tag = nullptr;
    std::shared_ptr<const void> m_normaliser;  // the type's JobDef::normalised
    json (*m_normalise)(const void* normaliser, const void* spec) = nullptr;
    std::vector<Warning> m_warnings;
};

// A job type as it is written (api/src/jobs/*.cpp): functions of its typed settings `Spec`.
// The registry erases the type once (erase_job below) into a JobType.
template <class Spec>
struct JobDef {
    std::string name;
    std::string description;
    // Reads and checks a spec into settings; throws ValidationError (field paths start with
    // "spec."). The context holds the file policy, limits, ephemeris, model builds and schema
    // trace (context.hpp).
    std::function<Spec(const json& spec, const ValidationContext& ctx)> read;
    // The validated spec with every default written out: what the store keeps and the result
    // echoes; reading it again gives the same settings.
    std::function<json(const Spec& spec)> normalised;
    // Optional: the input's plausibility warnings. The registry puts them in the result's
    // `warnings` ahead of those the run adds (a runner adds its own to result["warnings"]).
    std::function<std::vector<Warning>(const Spec& spec)> warnings;
    // Optional: checks made only when a job is submitted (validate_job), not each time a stored
    // spec is read to be run: a sweep validates every case, so that a bad case is a 400.
    std::function<void(const Spec& spec, const ValidationContext& ctx)> check;
    std::function<JobOutput(const Spec& spec, const JobContext& ctx)> run;
    // Optional: the most simulated passes one run flies, the unit of agad --max-evaluations.
    // A sweep bounds the sum over its cases (cases x passes per case) by the same limit.
    // Unset: one pass.
    std::function<double(const Spec& spec)> passes;

    // Optional, for a job that fans out into tasks (docs/architecture.md, "data flow of a
    // study"): `tasks` gives its task documents, in order, each a job {"type", "spec"} that
    // run_task runs; `aggregate` builds the job's result from every task's outcome in the same
    // order. The daemon stores and schedules the tasks on its workers without knowing their
    // shape; `run` of such a type does the same in-process on threads.
    std::function<std::vector<json>(const Spec& spec, const ValidationContext& ctx)> tasks;
    std::function<JobOutput(const Spec& spec, const std::vector<TaskResult>& results, const JobContext& ctx)>
        aggregate;

    // Optional hooks for the daemon's store, which knows no result shape (aga/api/job_index.hpp).
    // index_result: the results-table row of a succeeded job {"type", "name", "spec"} from its
    // result document; unset: flight_result_index, the reading every type here shares.
    std::function<ResultIndex(const json& job, const json& result)> index_result;
    // resolve_references: replaces references to other jobs in a posted spec (before it is read)
    // by what they stand for, fetching those jobs through `fetch`; throws ValidationError naming
    // the reference. Unset: a spec refers to no other job.
    std::function<void(json& spec, const FetchJob& fetch)> resolve_references;
};

// A job type with its settings type erased: what the registry holds and the daemon and `aga`
// call. Made from a JobDef by erase_job; the members mean what JobDef's do.
struct JobType {
    std::string name;
    std::string description;
    // A task type of another job's fan-out (an optimize island, a Monte Carlo chunk, a patch
    // island): valid as a job document, but not one a user writes, so `aga types` leaves it out
    // (docs/api.md, "aga"). Set in the registry's table.
    bool internal = false;
    std::function<ParsedSpec(const json& spec, const ValidationContext& ctx)> read;
    std::function<void(const ParsedSpec& spec, const ValidationContext& ctx)> check;  // may be empty
    std::function<JobOutput(const ParsedSpec& spec, const JobContext& ctx)> run;
    std::function<double(const ParsedSpec& spec)> passes;  // may be empty: one pass
    std::function<std::vector<json>(const ParsedSpec& spec, const ValidationContext& ctx)> tasks;
    std::function<JobOutput(const ParsedSpec& spec, const std::vector<TaskResult>& results,
                            const JobContext& ctx)>
        aggregate;
    std::function<ResultIndex(const json& job, const json& result)> index_result;
    std::function<void(json& spec, const FetchJob& fetch)> resolve_references;
};

template <class Spec>
JobType erase_job(JobDef<Spec> d) {
    JobType t;
    t.name = std::move(d.name);
    t.description = std::move(d.description);
    auto normalised = std::make_shared<const ParsedSpec::Normalise<Spec>>(std::move(d.normalised));
    t.read = [read = std::move(d.read), normalised, warnings = std::move(d.warnings)](
                 const json& spec, const ValidationContext& ctx) {
        auto s = std::make_shared<const Spec>(read(spec, ctx));
        std::vector<Warning> w = warnings ? warnings(*s) : std::vector<Warning>{};
        return ParsedSpec(std::move(s), normalised, std::move(w));
    };
    if (d.check)
        t.check = [check = std::move(d.check)](const ParsedSpec& p, const ValidationContext& ctx) {
            check(p.get<Spec>(), ctx);
        };
    t.run = [run = std::move(d.run)](const ParsedSpec& p, const JobContext& ctx) {
        return run(p.get<Spec>(), ctx);
    };
    if (d.passes)
        t.passes = [passes = std::move(d.passes)](const ParsedSpec& p) { return passes(p.get<Spec>()); };
    if (d.tasks)
        t.tasks = [tasks = std::move(d.tasks)](const ParsedSpec& p, const ValidationContext& ctx) {
            return tasks(p.get<Spec>(), ctx);
        };
    if (d.aggregate)
        t.aggregate = [aggregate = std::move(d.aggregate)](
                          const ParsedSpec& p, const std::vector<TaskResult>& results,
                          const JobContext& ctx) { return aggregate(p.get<Spec>(), results, ctx); };
    t.index_result = std::move(d.index_result);
    t.resolve_references = std::move(d.resolve_references);
    return t;
}

// A job document read by its type: the normalised document {"type", "name", "spec"} and the
// settings behind it.
struct ParsedJob {
    const JobType* type = nullptr;
    json job;  // normalised: what validate_job returns
    ParsedSpec spec;
};

// The registry. Types register themselves from their own translation unit (see
// api/src/jobs/*.cpp) through register_job_type, called from one table in registry.cpp.
const JobType* find_job_type(std::string_view name);
std::vector<std::string> job_type_names();

// Validates a whole job document {"type", "name" (optional), "spec"} and returns it normalised
// (spec validated, defaults filled in). Throws ValidationError with field "type", "name", "spec..".
// File-taking keys are read under ctx.files; the normalised job holds their content inline, so it
// runs without reading files again.
json validate_job(const json& job, const ValidationContext& ctx);
// The same, keeping the settings read, for a caller that goes on to run the job or make its
// tasks (one read of the spec).
ParsedJob parse_job(const json& job, const ValidationContext& ctx);
// Only whether the job is valid (throws ValidationError as validate_job does): no normalised
// document is written. A sweep checks its cases with it, a corridor the ends of its range.
void check_job(const json& job, const ValidationContext& ctx);
// check_job, returning the most simulated passes the job flies (JobDef::passes).
double check_job_passes(const json& job, const ValidationContext& ctx);
// The same with a context of these parts (models built, no schema trace).
json validate_job(const json& job, const FilePolicy& files = FilePolicy::refuse(),
                  const JobLimits& limits = {}, const aga::ephemeris::Ephemeris* eph = nullptr);

// Validates (under ctx.files) then runs. Throws ValidationError, Cancelled, RunError for a run that
// failed for a reason written for users (aga/api/errors.hpp), anything else for a bug.
JobOutput run_job(const json& job, const JobContext& ctx = {});

// Runs one task document (a job {"type", "spec"}) and returns its outcome: a failure of the task
// (invalid spec, a RunError, or internal_task_error for any other exception, its text in
// internal_detail) is a value, so that the daemon and `aga run` record the same message. Only
// Cancelled is thrown. The task's trajectory is not kept.
TaskResult run_task(const json& task, const JobContext& ctx = {});

// A result table {"columns": [...], "rows": [[...], ...]} as CSV: a header line, numbers with 17
// significant digits, null as an empty field, strings quoted when they need it (RFC 4180),
// other values as their JSON text.
std::string table_to_csv(const json& table);

}  // namespace aga::api
