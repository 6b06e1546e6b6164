#include "migrations.hpp"

#include <nlohmann/json.hpp>

namespace aga::server {

using json = nlohmann::json;

const Dialect k_sqlite_dialect{
    "INTEGER PRIMARY KEY AUTOINCREMENT",
    "INTEGER",
    "REAL",
    "BLOB",
    "body",
    "",
    "",
    "",
    "max",
    "r.body = $2 COLLATE NOCASE",
    "substr(CAST(r.name AS BLOB), 1, length(CAST($7 AS BLOB))) = CAST($7 AS BLOB)"};
const Dialect k_postgresql_dialect{"BIGSERIAL PRIMARY KEY",
                                   "BIGINT",
                                   "DOUBLE PRECISION",
                                   "BYTEA",
                                   "lower(body)",
                                   " FOR UPDATE",
                                   " FOR UPDATE SKIP LOCKED",
                                   " FOR UPDATE OF t SKIP LOCKED",
                                   "GREATEST",
                                   "lower(r.body) = lower($2)",
                                   "left(r.name, length($7)) = $7"};

std::string Dialect::sql(const std::string& text) const {
    const std::pair<const char*, const char*> names[] = {{"{serial_key}", serial_key},
                                                         {"{millis}", millis},
                                                         {"{real}", real},
                                                         {"{blob}", blob},
                                                         {"{body_key}", body_key},
                                                         {"{for_update}", for_update},
                                                         {"{skip_locked}", skip_locked},
                                                         {"{skip_locked_t}", skip_locked_t},
                                                         {"{greatest}", greatest},
                                                         {"{body_matches}", body_matches},
                                                         {"{name_has_prefix}", name_has_prefix}};
    std::string out;
    out.reserve(text.size());
    for (std::size_t i = 0; i < text.size();) {
        bool replaced = false;
        if (text[i] == '{') {
            for (const auto& [name, value] : names) {
                if (text.compare(i, std::char_traits<char>::length(name), name) == 0) {
                    out += value;
                    i += std::char_traits<char>::length(name);
                    replaced = true;
                    break;
                }
            }
        }
        if (!replaced) out += text[i++];
    }
    return out;
}

namespace {

// Back-fills one result at a time, so memory stays flat on a large store. A document that does
// not parse is left alone; the job type's index hook reads the rest (aga/api/job_index.hpp).
template <class F>
void for_each_result(MigrationDb& db, F&& f) {
    for (const auto& id : db.result_ids()) {
        const auto row = db.result_row(id);
        if (!row) continue;
        const json job = json::parse(row->first, nullptr, false);
        const json doc = json::parse(row->second, nullptr, false);
        if (doc.is_discarded()) continue;
        f(id, aga::api::index_result(job.is_discarded() ? json() : job, doc));
    }
}

}  // namespace

const std::vector<Migration>& migrations() {
    static const std::vector<Migration> steps = {
        {1, "jobs, results and trajectories",
         [](MigrationDb& db) {
             db.exec(db.dialect().sql(R"sql(
CREATE TABLE jobs (
    seq {serial_key},
    id TEXT NOT NULL UNIQUE,
    type TEXT NOT NULL,
    name TEXT,
    job TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    progress {real} NOT NULL DEFAULT 0,
    created_at {millis} NOT NULL,
    started_at {millis},
    finished_at {millis},
    attempts INTEGER NOT NULL DEFAULT 0,
    error_code TEXT,
    error_message TEXT,
    idempotency_key TEXT UNIQUE,
    request_hash TEXT
);
CREATE INDEX jobs_status ON jobs (status, seq);
CREATE INDEX jobs_type ON jobs (type, seq);
CREATE TABLE results (
    job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    type TEXT NOT NULL,
    name TEXT,
    body TEXT,
    finished_at {millis} NOT NULL,
    document TEXT NOT NULL
);
CREATE INDEX results_type ON results (type, finished_at);
CREATE INDEX results_body ON results ({body_key}, finished_at);
CREATE INDEX results_name ON results (name, finished_at);
CREATE TABLE trajectories (
    job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    encoding TEXT NOT NULL,
    points INTEGER NOT NULL,
    data {blob} NOT NULL
);
)sql"));
         }},
        {2, "summary columns on results (flight and heliocentric), back-filled from the documents",
         [](MigrationDb& db) {
             db.exec("ALTER TABLE results ADD COLUMN summary TEXT");
             for (const auto& c : aga::api::indexed_result_columns())
                 db.exec("ALTER TABLE results ADD COLUMN " + c.name + " " +
                         (c.text ? std::string("TEXT") : std::string(db.dialect().real)));
             db.exec("CREATE INDEX results_exit_reason ON results (exit_reason)");
             db.exec("CREATE INDEX results_delta_speed_ga ON results (delta_speed_ga_mps)");
             db.exec("CREATE INDEX results_delta_speed_aga ON results (delta_speed_aga_mps)");
             for_each_result(db, [&](const std::string& id, const aga::api::ResultIndex& index) {
                 db.write_index(id, index);
             });
         }},
        {3, "job_runs: one row per started run, to audit recovery",
         [](MigrationDb& db) {
             db.exec(db.dialect().sql(R"sql(
CREATE TABLE job_runs (
    run {serial_key},
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    attempt INTEGER NOT NULL,
    started_at {millis} NOT NULL,
    ended_at {millis},
    outcome TEXT
);
CREATE INDEX job_runs_job ON job_runs (job_id);
)sql"));
         }},
        // Jobs left running by an agad without leases get an expired one: any host may take
        // them back, as start-up recovery did.
        {4, "leases: the host running a job and its lease expiry; the host of each run",
         [](MigrationDb& db) {
             db.exec(db.dialect().sql(R"sql(
ALTER TABLE jobs ADD COLUMN host_id TEXT;
ALTER TABLE jobs ADD COLUMN lease_expires_at {millis};
ALTER TABLE job_runs ADD COLUMN host_id TEXT;
CREATE INDEX jobs_lease ON jobs (status, lease_expires_at);
UPDATE jobs SET lease_expires_at = 0 WHERE status = 'running';
)sql"));
         }},
        // The viewer's second track (the GA pass's trajectory) and the outcome column.
        {5, "pass_trajectories (the GA pass of compare/optimize) and results.outcome, back-filled",
         [](MigrationDb& db) {
             db.exec(db.dialect().sql(R"sql(
CREATE TABLE pass_trajectories (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    pass TEXT NOT NULL,
    encoding TEXT NOT NULL,
    data {blob} NOT NULL,
    PRIMARY KEY (job_id, pass)
);
ALTER TABLE results ADD COLUMN outcome TEXT;
CREATE INDEX results_outcome ON results (outcome);
)sql"));
             for_each_result(db, [&](const std::string& id, const aga::api::ResultIndex& index) {
                 if (index.outcome) db.write_outcome(id, *index.outcome);
             });
         }},
        // Tasks of fanned-out jobs (a sweep's cases), each leased (host, expiry),
        // retried and stored on its own, so that a restart resumes with the unfinished ones only.
        {6,
         "tasks: the cases of fanned-out jobs (sweep), each with its status, attempt, lease, result or error",
         [](MigrationDb& db) {
             db.exec(db.dialect().sql(R"sql(
ALTER TABLE jobs ADD COLUMN task_count INTEGER NOT NULL DEFAULT 0;
CREATE TABLE tasks (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    spec TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed')),
    attempt INTEGER NOT NULL DEFAULT 0,
    started_at {millis},
    finished_at {millis},
    result TEXT,
    error TEXT,
    host_id TEXT,
    lease_expires_at {millis},
    PRIMARY KEY (job_id, idx)
);
CREATE INDEX tasks_status ON tasks (status, job_id, idx);
CREATE INDEX tasks_lease ON tasks (status, lease_expires_at);
)sql"));
         }},
        // A fan-out job's tasks run by a batch scheduler (agad --executor slurm) rather than by
        // agad's workers: which one, and its name for the work (the Slurm job id).
        {7, "jobs.executor and jobs.executor_ref: the external executor of a job's tasks",
         [](MigrationDb& db) {
             db.exec(R"sql(
ALTER TABLE jobs ADD COLUMN executor TEXT;
ALTER TABLE jobs ADD COLUMN executor_ref TEXT;
)sql");
         }},
    };
    return steps;
}

}  // namespace aga::server
