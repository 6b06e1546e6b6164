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
    std::optional<std::string> outcome;  // of the AGA pass: flyby, captured, impact, time_limit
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
};

struct SubmitOutcome {
    enum class Kind { created, existing, queue_full, key_conflict } kind;
    std::string id;
};

enum class CancelOutcome { cancelled, already_cancelled, finished, not_found };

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
    // pass "aga": the job's trajectory; "ga": the gravity-assist pass of compare and optimize.
    std::optional<std::string> trajectory_blob(const std::string& id, const std::string& pass = "aga");

    // Moves the oldest queued job to running (attempts + 1, a run recorded) and returns it.
    std::optional<JobRecord> claim_next();
    void set_progress(const std::string& id, int attempt, double progress);
    // The finish calls apply only while the job is still running the same attempt, so a job
    // cancelled, purged or re-queued meanwhile is not overwritten. They return whether they did.
    bool finish_succeeded(const std::string& id, int attempt, const json& result,
                          const std::optional<std::string>& trajectory_blob,
                          const std::optional<std::string>& ga_trajectory_blob = std::nullopt);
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
