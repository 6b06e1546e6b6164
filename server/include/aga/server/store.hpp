#pragma once
// The job store interface: jobs, their results (JSON documents plus indexed summary columns)
// and trajectories (compressed blobs), with numbered schema migrations.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "aga/server/status.hpp"

namespace aga::server {

using json = nlohmann::json;

// Raised for database failures; its text is for logs, never for HTTP bodies.
class StoreError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// The store cannot be reached or written: PostgreSQL down or cut off, the SQLite file removed
// or replaced under agad, the disk full. An outage, not a bug: agad answers 503
// store_unavailable with Retry-After and reports it on GET /v1/ready (docs/reliability.md).
class StoreUnavailable : public StoreError {
public:
    using StoreError::StoreError;
};

struct JobRecord {
    std::string id;
    std::string type;
    std::optional<std::string> name;
    Status status = Status::queued;
    double progress = 0.0;
    long long created_at_ms = 0;
    std::optional<long long> started_at_ms;
    std::optional<long long> finished_at_ms;
    int attempts = 0;                    // runs started (an interrupted-by-shutdown run is given back)
    std::optional<std::string> host_id;  // the host running it (or that ran it last)
    std::optional<long long> lease_expires_at_ms;  // while running
    std::optional<std::string> error_code;
    std::optional<std::string> error_message;
    json job;  // the validated job {"type", "name", "spec"}
    // Who runs the job's tasks: none for agad's own workers; "slurm" for a Slurm job array
    // (agad --executor slurm), whose id is executor_ref once sbatch has answered.
    std::optional<std::string> executor;
    std::optional<std::string> executor_ref;
};

struct JobFilter {
    std::optional<std::string> status;  // a Status's name (status.hpp)
    std::optional<std::string> type;
    int limit = 100;
};

struct ResultFilter {
    std::optional<std::string> type;
    std::optional<std::string> body;
    std::optional<std::string> name;
    std::optional<std::string> exit_reason;
    int limit = 100;
    std::optional<std::string> outcome;      // of the AGA pass: flyby, captured, impact, time_limit
    std::optional<std::string> name_prefix;  // names starting with it (byte-wise, no wildcards)
    std::optional<long long> before_seq;     // the next page: rows older than ResultRow::seq
};

// The columns a result row carries besides its document; `summary` is the document's summary
// (or {"ga", "aga"} for compare).
struct ResultRow {
    std::string job_id;
    std::string type;
    std::optional<std::string> name;
    std::optional<std::string> body;
    long long finished_at_ms = 0;
    json columns;  // the indexed summary columns that are not null
    json summary;
    std::optional<std::string> outcome;
    long long seq = 0;  // the job's submission order: results are newest (highest) first
};

struct SubmitOutcome {
    enum class Kind { created, existing, queue_full, key_conflict } kind;
    std::string id;
};

enum class CancelOutcome { cancelled, already_cancelled, finished, not_found };

// ---- tasks of fanned-out jobs ----
// A job whose type declares tasks (a sweep) is stored with N task rows, each a job document
// {"type", "spec"} of its own; workers lease tasks one at a time, and the job's result is built
// by its type's aggregate once the last task is stored.

// One job to submit, with its tasks (empty for a plain job).
struct SubmitRequest {
    json job;
    std::optional<std::string> idempotency_key;
    std::string request_hash;
    std::vector<json> tasks;
    // What the POST's 202 tells the client of the input (docs/api.md, "Warnings"); not stored.
    json warnings = json::array();
    // The executor of its tasks (JobRecord::executor); none: agad's own workers.
    std::optional<std::string> executor = std::nullopt;
};

// A leased task: the job's id and attempt, the task's index, its attempt, its document.
struct TaskRecord {
    std::string job_id;
    std::string job_type;
    int index = 0;
    int attempt = 0;
    json task;
};

struct TaskInfo {
    int index = 0;
    Status status = Status::queued;  // never cancelled (its job is)
    int attempt = 0;
    std::optional<long long> started_at_ms, finished_at_ms;
    std::optional<std::string> result;  // the document (only when asked for)
    std::optional<std::string> error;
};

enum class TaskFinish { stale, more, last };

// A task this host holds, as renew_tasks() is told about it.
struct HeldTask {
    std::string job_id;
    int index = 0;
    int attempt = 0;
    bool operator==(const HeldTask&) const = default;
};

struct StoreOptions {
    int busy_timeout_ms = 5000;
    int readers = 4;
    // Stop migrating at this version (tests build old databases with it); 0 = latest.
    int migrate_to = 0;
    // Who claims: recorded on the job and its run (agad --host-id; default hostname-pid).
    std::string host_id = "local";
    // How long a claim holds a job without renewal before any host may take it over.
    int lease_ms = 30000;
};

// A run this host holds, as renew() is told about it.
struct HeldRun {
    std::string id;
    int attempt = 0;
};

// The job store behind agad. One implementation, SqlStore (sql_store.hpp): the state machine
// written once over a port for the SQL dialect, opened as SqliteStore (sqlite_store.hpp), the
// embedded single-host default, or PgStore (pg_store.hpp), which several agad hosts share
// (tests/server/test_store_conformance.cpp runs one suite on both). Every state transition is
// one transaction; the finish calls
// are fenced by attempt number so a run whose job was cancelled, purged or taken over by
// another host never overwrites the newer state.
class Store {
public:
    virtual ~Store() = default;
    Store() = default;
    Store(const Store&) = delete;
    Store& operator=(const Store&) = delete;

    // The newest schema version this agad knows (the same number on every store kind).
    static int latest_schema_version();
    virtual int schema_version() = 0;
    // "sqlite" or "postgresql".
    virtual std::string kind() const = 0;

    // How the store's last call went: {"status": "ok"}, or {"status": "unavailable", "since",
    // "since_ms", "reason", "failures"} from the first failed call of an outage until a call
    // succeeds again. Costs no round trip.
    virtual json availability() const { return {{"status", "ok"}}; }
    // Whether availability() is {"status": "ok"}, for a caller that needs no more (one atomic load).
    virtual bool available() const { return true; }
    // Asks the store now (one round trip) and throws StoreUnavailable when it cannot answer.
    virtual void probe() {}

    // Commits a new queued job, unless the idempotency key names an existing one (returned as
    // `existing`, or `key_conflict` when the request differs) or max_queue jobs already wait.
    virtual SubmitOutcome submit(const json& job, const std::optional<std::string>& idempotency_key,
                                 const std::string& request_hash, std::size_t max_queue) = 0;

    virtual std::optional<JobRecord> get(const std::string& id) = 0;
    virtual std::vector<JobRecord> list(const JobFilter& filter) = 0;
    virtual std::vector<ResultRow> results(const ResultFilter& filter) = 0;
    virtual std::optional<std::string> result_document(const std::string& id) = 0;
    // pass "aga": the job's trajectory; "ga": the gravity-assist pass of compare and optimize
    // (the viewer's second track). Any other pass name has no trajectory.
    virtual std::optional<std::string> trajectory_blob(const std::string& id,
                                                       const std::string& pass = "aga") = 0;

    // Moves the oldest queued job to running (attempts + 1, a run recorded) under a lease of
    // options.lease_ms held by options.host_id, and returns it.
    virtual std::optional<JobRecord> claim_next() = 0;
    // The heartbeat of a host: extends the leases of the runs it holds that are still running
    // the same attempt, and returns the ids of those that are not (cancelled, purged, or taken
    // over after the lease expired), which the host must stop.
    virtual std::vector<std::string> renew(const std::vector<HeldRun>& held) = 0;
    // Jobs whose lease expired (their host died or lost the database) go back to queued with
    // the attempt counted, or fail once started max_attempts times. Any host may call it at any
    // time. Returns {requeued, failed}.
    virtual std::pair<int, int> expire_leases(int max_attempts) = 0;
    virtual void set_progress(const std::string& id, int attempt, double progress) = 0;
    // The finish calls apply only while the job is still running the same attempt, so a job
    // cancelled, purged or re-queued meanwhile is not overwritten. They return whether they did.
    // ga_trajectory_blob: the GA pass's trajectory of compare and optimize, kept beside the
    // job's own (pass "aga") in pass_trajectories.
    virtual bool finish_succeeded(const std::string& id, int attempt, const json& result,
                                  const std::optional<std::string>& trajectory_blob,
                                  const std::optional<std::string>& ga_trajectory_blob = std::nullopt) = 0;
    virtual bool finish_failed(const std::string& id, int attempt, const std::string& code,
                               const std::string& message) = 0;
    // Shutdown: back to queued, the interrupted run not counted against max attempts.
    virtual bool requeue(const std::string& id, int attempt) = 0;

    virtual CancelOutcome cancel(const std::string& id) = 0;
    virtual bool purge(const std::string& id) = 0;

    // Start-up recovery: jobs left running by a crash go back to queued, or fail once they
    // have been started max_attempts times. Returns {requeued, failed}. SQLite has one host
    // (the lock file), so every running job is an orphan; PostgreSQL has several, so only
    // expired leases and runs held under this host id are.
    virtual std::pair<int, int> recover(int max_attempts) = 0;

    virtual std::size_t count_status(Status status) = 0;
    // By the status's name (docs/api.md); an unknown name counts no job.
    std::size_t count_status(std::string_view name) {
        const auto status = parse_status(name);
        return status ? count_status(*status) : 0;
    }
    // {type: {status: count}}
    virtual json counts_by_type_and_status() = 0;
    // Runs of a job as recorded: [{"attempt", "outcome", "host", "started_at_ms", "ended_at_ms"}].
    virtual json runs(const std::string& id) = 0;
    // {host: {"running": n, "succeeded": n, "failed": n, ...}}: jobs running under each host's
    // lease now, and finished runs by outcome per host.
    virtual json counts_by_host() = 0;

    // ---- tasks ----
    // A job with tasks is never claimed or leased whole: each task is, like a job (host id,
    // lease expiry, renewed by the heartbeat, an expired lease re-queues the task with its
    // attempt counted), and every task write is fenced by the task's attempt.

    // Commits every request or none (a batch): each entry's outcome in order. Queue-full counts
    // the whole batch against max_queue.
    virtual std::vector<SubmitOutcome> submit_many(const std::vector<SubmitRequest>& requests,
                                                   std::size_t max_queue) = 0;
    // The oldest queued task of a queued or running job, leased to options.host_id (the job
    // becomes running, attempt 1, at its first task's claim). With `job_id`, of that job only
    // (whatever its executor); without, of the jobs agad's own workers run (no executor).
    virtual std::optional<TaskRecord> claim_task(const std::optional<std::string>& job_id = std::nullopt) = 0;
    // Claims whichever is older: a plain queued job or a queued task of a job without executor.
    virtual std::optional<std::variant<JobRecord, TaskRecord>> claim_work() = 0;
    // Stores a task's outcome (result document or error) while it is still running that attempt
    // and its job not cancelled; `last` when no task of the job is left unfinished.
    virtual TaskFinish finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                                   const std::string& result_or_error) = 0;
    // Shutdown: back to queued, the interrupted attempt not counted.
    virtual bool requeue_task(const std::string& job_id, int index, int attempt) = 0;
    // The heartbeat for tasks: extends the leases of the held tasks still running that attempt
    // here, and returns those that are not (job cancelled or purged, lease taken over).
    virtual std::vector<HeldTask> renew_tasks(const std::vector<HeldTask>& held) = 0;
    // Tasks whose lease expired go back to queued with the attempt counted, or fail once started
    // max_attempts times. Returns {requeued, failed}.
    virtual std::pair<int, int> expire_task_leases(int max_attempts) = 0;
    // Every task of a job in index order; with documents when `with_results`.
    virtual std::vector<TaskInfo> tasks(const std::string& job_id, bool with_results) = 0;
    virtual std::optional<TaskInfo> task(const std::string& job_id, int index) = 0;
    // Jobs with tasks, all of them finished, still queued or running: a crash (or a last task
    // failed by an expired lease) came between the last task and the aggregation.
    virtual std::vector<std::string> jobs_to_aggregate() = 0;

    // ---- external executors (agad --executor slurm) ----
    // Queued jobs of `executor` not handed to it yet (no executor_ref, or `mark`: this host's
    // claim of a hand-over it did not finish), oldest first.
    virtual std::vector<JobRecord> jobs_to_hand_over(const std::string& executor,
                                                     const std::string& mark) = 0;
    // Queued or running jobs of `executor`, oldest first.
    virtual std::vector<JobRecord> unfinished_jobs_of(const std::string& executor) = 0;
    // Records what the executor calls the job (the Slurm job id); with `expected`, only while
    // the job's executor_ref is that (none: not set yet), so that of several agad hosts on one
    // store exactly one hands a job over. False when it did not (the job is gone, or another
    // host got there first).
    virtual bool set_executor_ref(const std::string& id, const std::string& ref,
                                  const std::optional<std::string>& expected) = 0;
    // Fails a job that is not finished (queued or running, whatever its attempt): the executor
    // refused it. False when it had finished (or is gone).
    virtual bool fail_unfinished(const std::string& id, const std::string& code,
                                 const std::string& message) = 0;
};

// True when `db` is a libpq connection URI (postgresql:// or postgres://), which selects the
// PostgreSQL store; anything else is a SQLite file path.
bool is_postgres_uri(const std::string& db);

// Opens the store `db` names (see is_postgres_uri), migrated to the latest schema version.
std::unique_ptr<Store> open_store(const std::string& db, StoreOptions options = {});

}  // namespace aga::server
