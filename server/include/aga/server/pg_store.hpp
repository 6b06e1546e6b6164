#pragma once
// The PostgreSQL job store, shared by several agad hosts. A small pool of libpq connections
// serves every call (each call takes one for its transaction and gives it back); claims use
// SELECT ... FOR UPDATE SKIP LOCKED so hosts never wait on each other's claims, and the same
// numbered migrations as SqliteStore are applied under pg_advisory_lock by whichever host
// starts first.
#include <condition_variable>
#include <mutex>
#include <string>
#include <vector>

#include "aga/server/store.hpp"

struct pg_conn;

namespace aga::server {

class PgStore final : public Store {
public:
    // `uri` is a libpq connection URI (postgresql://user@host:port/db?...).
    explicit PgStore(const std::string& uri, StoreOptions options = {});
    ~PgStore() override;

    int schema_version() override;
    std::string kind() const override { return "postgresql"; }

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

    std::size_t count_status(const std::string& status) override;
    json counts_by_type_and_status() override;
    json runs(const std::string& id) override;
    json counts_by_host() override;

    std::vector<SubmitOutcome> submit_many(const std::vector<SubmitRequest>& requests,
                                           std::size_t max_queue) override;
    std::optional<TaskRecord> claim_task() override;
    std::optional<std::variant<JobRecord, TaskRecord>> claim_work() override;
    TaskFinish finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                           const std::string& result_or_error) override;
    bool requeue_task(const std::string& job_id, int index, int attempt) override;
    std::vector<HeldTask> renew_tasks(const std::vector<HeldTask>& held) override;
    std::pair<int, int> expire_task_leases(int max_attempts) override;
    std::vector<TaskInfo> tasks(const std::string& job_id, bool with_results) override;
    std::optional<TaskInfo> task(const std::string& job_id, int index) override;
    std::vector<std::string> jobs_to_aggregate() override;

    class Conn;  // one pooled connection (pg_store.cpp)

private:
    // One attempt each; the overrides run them again after a deadlock or serialization failure.
    std::optional<TaskRecord> claim_task_once();
    TaskFinish finish_task_once(const std::string& job_id, int index, int attempt, bool succeeded,
                                const std::string& result_or_error);
    class Lease;
    pg_conn* connect();
    void migrate(int target);
    pg_conn* acquire();
    void release(pg_conn* c, bool broken);

    std::string m_uri;
    StoreOptions m_options;
    std::mutex m_mutex;
    std::condition_variable m_cv;
    std::vector<pg_conn*> m_idle;
    int m_open = 0;
};

}  // namespace aga::server
