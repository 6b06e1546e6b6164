#pragma once
// The job store's state machine, written once: submission, claims, leases and their renewal,
// expiry, the fenced finishes, shutdown requeues, cancel, purge and start-up recovery, for jobs
// and for the tasks of fanned-out jobs, in SQL that names the dialect's differences through a
// port (server/src/sql_port.hpp). SqliteStore and PgStore are it on their ports (sqlite_store.cpp,
// pg_store.cpp).
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "aga/server/store.hpp"

namespace aga::server {

class SqlPort;
class SqlSession;
class StoreHealth;

class SqlStore : public Store {
public:
    SqlStore(std::unique_ptr<SqlPort> port, StoreOptions options);
    ~SqlStore() override;

    int schema_version() override;
    std::string kind() const override;
    json availability() const override;
    bool available() const override;
    void probe() override;

    SubmitOutcome submit(const json& job, const std::optional<std::string>& idempotency_key,
                         const std::string& request_hash, std::size_t max_queue) override;

    std::optional<JobRecord> get(const std::string& id) override;
    std::vector<JobRecord> list(const JobFilter& filter) override;
    std::vector<ResultRow> results(const ResultFilter& filter) override;
    std::optional<std::string> result_document(const std::string& id) override;
    std::optional<std::string> trajectory_blob(const std::string& id,
                                               const std::string& pass = "aga") override;

    std::optional<JobRecord> claim_next() override;
    std::vector<std::string> renew(const std::vector<HeldRun>& held) override;
    std::pair<int, int> expire_leases(int max_attempts) override;
    void set_progress(const std::string& id, int attempt, double progress) override;
    bool finish_succeeded(const std::string& id, int attempt, const json& result,
                          const std::optional<std::string>& trajectory_blob,
                          const std::optional<std::string>& ga_trajectory_blob = std::nullopt) override;
    bool finish_failed(const std::string& id, int attempt, const std::string& code,
                       const std::string& message) override;
    bool requeue(const std::string& id, int attempt) override;

    CancelOutcome cancel(const std::string& id) override;
    bool purge(const std::string& id) override;

    std::pair<int, int> recover(int max_attempts) override;

    using Store::count_status;
    std::size_t count_status(Status status) override;
    json counts_by_type_and_status() override;
    json runs(const std::string& id) override;
    json counts_by_host() override;

    std::vector<SubmitOutcome> submit_many(const std::vector<SubmitRequest>& requests,
                                           std::size_t max_queue) override;
    std::optional<TaskRecord> claim_task(const std::optional<std::string>& job_id = std::nullopt) override;
    std::optional<std::variant<JobRecord, TaskRecord>> claim_work() override;
    TaskFinish finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                           const std::string& result_or_error) override;
    bool requeue_task(const std::string& job_id, int index, int attempt) override;
    std::vector<HeldTask> renew_tasks(const std::vector<HeldTask>& held) override;
    std::pair<int, int> expire_task_leases(int max_attempts) override;
    std::vector<TaskInfo> tasks(const std::string& job_id, bool with_results) override;
    std::optional<TaskInfo> task(const std::string& job_id, int index) override;
    std::vector<std::string> jobs_to_aggregate() override;
    std::vector<JobRecord> jobs_to_hand_over(const std::string& executor, const std::string& mark) override;
    std::vector<JobRecord> unfinished_jobs_of(const std::string& executor) override;
    bool set_executor_ref(const std::string& id, const std::string& ref,
                          const std::optional<std::string>& expected) override;
    bool fail_unfinished(const std::string& id, const std::string& code, const std::string& message) override;

private:
    enum class Scope;  // which running jobs or tasks are orphans (sql_store.cpp)
    // The statement's {placeholders} (the dialect's spellings, the statuses' names, the lease
    // clock) replaced.
    std::string sql(std::string_view text) const;
    void migrate(int target);
    std::pair<int, int> orphan_jobs(Scope scope, int max_attempts, const char* outcome, const char* reason);
    std::pair<int, int> orphan_tasks(Scope scope, int max_attempts, const char* reason);

    std::unique_ptr<StoreHealth> m_health;  // before m_port, which reports to it
    std::unique_ptr<SqlPort> m_port;
    StoreOptions m_options;
};

// The SQLite store: every write goes through one connection behind one mutex (the single writer
// path); reads use a small pool of connections, which WAL lets run alongside the writer. One agad
// process owns the file (service.cpp takes an flock on DB.lock).
class SqliteStore final : public SqlStore {
public:
    explicit SqliteStore(const std::string& path, StoreOptions options = {});
};

// The PostgreSQL store, shared by several agad hosts. A small pool of libpq connections serves
// every call (each call takes one for its transaction and gives it back); claims use SELECT ...
// FOR UPDATE SKIP LOCKED so hosts never wait on each other's claims, and the numbered migrations
// are applied under pg_advisory_lock by whichever host starts first.
class PgStore final : public SqlStore {
public:
    // `uri` is a libpq connection URI (postgresql://user@host:port/db?...).
    explicit PgStore(const std::string& uri, StoreOptions options = {});
};

}  // namespace aga::server
