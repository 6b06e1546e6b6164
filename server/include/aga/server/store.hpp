#pragma once
// The SQLite job store: jobs, their results (JSON documents plus indexed summary columns) and
// trajectories (compressed blobs), with numbered schema migrations. Every write goes through
// one connection behind one mutex (the single writer path); reads use a small pool of
// connections, which WAL lets run alongside the writer.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

struct sqlite3;

namespace aga::server {

using json = nlohmann::json;

// Raised for SQLite failures; its text is for logs, never for HTTP bodies.
class StoreError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct JobRecord {
    std::string id;
    std::string type;
    std::optional<std::string> name;
    std::string status;  // queued, running, succeeded, failed, cancelled
    double progress = 0.0;
    long long created_at_ms = 0;
    std::optional<long long> started_at_ms;
    std::optional<long long> finished_at_ms;
    int attempts = 0;  // runs started (an interrupted-by-shutdown run is given back)
    std::optional<std::string> error_code;
    std::optional<std::string> error_message;
    json job;  // the validated job {"type", "name", "spec"}
};

struct JobFilter {
    std::optional<std::string> status;
    std::optional<std::string> type;
    int limit = 100;
};

struct ResultFilter {
    std::optional<std::string> type;
    std::optional<std::string> body;
    std::optional<std::string> name;
    std::optional<std::string> exit_reason;
    int limit = 100;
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
};

struct SubmitOutcome {
    enum class Kind { created, existing, queue_full, key_conflict } kind;
    std::string id;
};

enum class CancelOutcome { cancelled, already_cancelled, finished, not_found };

// ---- tasks of fanned-out jobs (issue 14) ----
// A job whose type declares tasks (a sweep) is stored with N task rows, each a job document
// {"type", "spec"} of its own; workers lease tasks one at a time, and the job's result is built
// by its type's aggregate once the last task is stored.

// One job to submit, with its tasks (empty for a plain job).
struct SubmitRequest {
    json job;
    std::optional<std::string> idempotency_key;
    std::string request_hash;
    std::vector<json> tasks;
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
    std::string status;  // queued, running, succeeded, failed
    int attempt = 0;
    std::optional<long long> started_at_ms, finished_at_ms;
    std::optional<std::string> result;  // the document (only when asked for)
    std::optional<std::string> error;
};

enum class TaskFinish { stale, more, last };

struct StoreOptions {
    int busy_timeout_ms = 5000;
    int readers = 4;
    // Stop migrating at this version (tests build old databases with it); 0 = latest.
    int migrate_to = 0;
};

class Store {
public:
    explicit Store(const std::string& path, StoreOptions options = {});
    ~Store();
    Store(const Store&) = delete;
    Store& operator=(const Store&) = delete;

    static int latest_schema_version();
    int schema_version();

    // Commits a new queued job, unless the idempotency key names an existing one (returned as
    // `existing`, or `key_conflict` when the request differs) or max_queue jobs already wait.
    SubmitOutcome submit(const json& job, const std::optional<std::string>& idempotency_key,
                         const std::string& request_hash, std::size_t max_queue);

    std::optional<JobRecord> get(const std::string& id);
    std::vector<JobRecord> list(const JobFilter& filter);
    std::vector<ResultRow> results(const ResultFilter& filter);
    std::optional<std::string> result_document(const std::string& id);
    std::optional<std::string> trajectory_blob(const std::string& id);

    // Moves the oldest queued job to running (attempts + 1, a run recorded) and returns it.
    std::optional<JobRecord> claim_next();
    void set_progress(const std::string& id, int attempt, double progress);
    // The finish calls apply only while the job is still running the same attempt, so a job
    // cancelled, purged or re-queued meanwhile is not overwritten. They return whether they did.
    bool finish_succeeded(const std::string& id, int attempt, const json& result,
                          const std::optional<std::string>& trajectory_blob);
    bool finish_failed(const std::string& id, int attempt, const std::string& code,
                       const std::string& message);
    // Shutdown: back to queued, the interrupted run not counted against max attempts.
    bool requeue(const std::string& id, int attempt);

    CancelOutcome cancel(const std::string& id);
    bool purge(const std::string& id);

    // Start-up recovery: jobs left running by a crash go back to queued, or fail once they
    // have been started max_attempts times. Returns {requeued, failed}.
    std::pair<int, int> recover(int max_attempts);

    std::size_t count_status(const std::string& status);
    // {type: {status: count}}
    json counts_by_type_and_status();
    // Runs of a job as recorded: [{"attempt", "outcome", "started_at_ms", "ended_at_ms"}].
    json runs(const std::string& id);

    // ---- tasks (issue 14) ----
    // Commits every request or none (a batch): each entry's outcome in order. Queue-full counts
    // the whole batch against max_queue.
    std::vector<SubmitOutcome> submit_many(const std::vector<SubmitRequest>& requests, std::size_t max_queue);
    // The oldest queued task of a queued or running job (the job becomes running, attempt 1, at
    // its first lease).
    std::optional<TaskRecord> claim_task();
    // Claims whichever is older: a plain queued job or a queued task.
    std::optional<std::variant<JobRecord, TaskRecord>> claim_work();
    // Stores a task's outcome (result document or error) while it is still leased with that
    // attempt and its job not cancelled; `last` when no task of the job is left unfinished.
    TaskFinish finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                           const std::string& result_or_error);
    bool requeue_task(const std::string& job_id, int index, int attempt);
    // Every task of a job in index order; with documents when `with_results`.
    std::vector<TaskInfo> tasks(const std::string& job_id, bool with_results);
    std::optional<TaskInfo> task(const std::string& job_id, int index);
    // Jobs with tasks, all of them finished, still queued or running: a crash came between the
    // last task and the aggregation.
    std::vector<std::string> jobs_to_aggregate();

private:
    class ReaderLease;
    sqlite3* open_connection(bool writer);
    void migrate(int target);
    sqlite3* acquire_reader();
    void release_reader(sqlite3* db);

    std::string m_path;
    StoreOptions m_options;
    std::mutex m_write_mutex;
    sqlite3* m_writer = nullptr;
    std::mutex m_reader_mutex;
    std::condition_variable m_reader_cv;
    std::vector<sqlite3*> m_idle_readers;
    std::vector<sqlite3*> m_all_readers;
};

// Summary columns extracted from a result document (exposed for the migration and tests).
json summary_columns(const json& result);

}  // namespace aga::server
