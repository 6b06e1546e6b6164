#include "aga/server/pg_store.hpp"

#include <libpq-fe.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <random>

#include "aga/server/log.hpp"
#include "migrations.hpp"

namespace aga::server {

namespace {

// A failed statement; `sqlstate` tells a unique violation (23505) from a lost connection.
class PgError : public StoreError {
public:
    PgError(const std::string& what, std::string sqlstate)
        : StoreError(what), sqlstate(std::move(sqlstate)) {}
    std::string sqlstate;
};

// A task's claim locks the task row and then its job's row, a task's finish the job's row and then
// the task's: under concurrent claims and finishes of one job PostgreSQL can find a deadlock
// (40P01) and abort one of them (found by StoreConformance.ConcurrentTaskClaimsAndFinishes...
// on a fresh clone). Each is one transaction that rolled back whole, so it is safe to run again,
// as PostgreSQL's documentation advises for deadlocks and serialization failures (40001).
template <class F>
auto retry_on_conflict(F&& f) -> decltype(f()) {
    for (int tries = 1;; ++tries) {
        try {
            return f();
        } catch (const PgError& e) {
            if ((e.sqlstate != "40P01" && e.sqlstate != "40001") || tries >= 8) throw;
        }
    }
}

// A statement parameter in text form (or raw bytes for bytea); nullopt is SQL NULL.
struct Param {
    std::optional<std::string> value;
    bool binary = false;
};

Param p(const std::string& v) { return {v}; }
Param p(const char* v) { return {std::string(v)}; }
Param p(const std::optional<std::string>& v) { return {v}; }
Param p(long long v) { return {std::to_string(v)}; }
Param p(int v) { return {std::to_string(v)}; }
Param p(double v) {
    // Shortest text that reads back to the same double, so a stored number is exact.
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return {std::string(buf, r.ptr)};
}
Param bytes(const std::string& v) { return {v, true}; }
const Param k_null{};

class Res {
public:
    explicit Res(PGresult* r) : m_r(r) {}
    ~Res() { PQclear(m_r); }
    Res(Res&& o) noexcept : m_r(o.m_r) { o.m_r = nullptr; }
    Res(const Res&) = delete;
    Res& operator=(const Res&) = delete;
    int rows() const { return PQntuples(m_r); }
    long long affected() const {
        const char* n = PQcmdTuples(m_r);
        return n && *n ? std::atoll(n) : 0;
    }
    bool is_null(int row, int c) const { return PQgetisnull(m_r, row, c); }
    std::string text(int row, int c) const {
        return std::string(PQgetvalue(m_r, row, c), static_cast<std::size_t>(PQgetlength(m_r, row, c)));
    }
    std::optional<std::string> opt_text(int row, int c) const {
        if (is_null(row, c)) return std::nullopt;
        return text(row, c);
    }
    long long int64(int row, int c) const { return std::atoll(PQgetvalue(m_r, row, c)); }
    std::optional<long long> opt_int64(int row, int c) const {
        if (is_null(row, c)) return std::nullopt;
        return int64(row, c);
    }
    double real(int row, int c) const { return std::strtod(PQgetvalue(m_r, row, c), nullptr); }

private:
    PGresult* m_r;
};

// Runs one statement with its parameters; a failure throws PgError with its SQLSTATE.
Res q(PGconn* c, const std::string& sql, const std::vector<Param>& params = {}, bool binary_result = false) {
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    for (const auto& prm : params) {
        values.push_back(prm.value ? prm.value->data() : nullptr);
        lengths.push_back(prm.value ? static_cast<int>(prm.value->size()) : 0);
        formats.push_back(prm.binary ? 1 : 0);
    }
    PGresult* r = PQexecParams(c, sql.c_str(), static_cast<int>(params.size()), nullptr, values.data(),
                               lengths.data(), formats.data(), binary_result ? 1 : 0);
    const ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
        const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
        std::string msg = r ? PQresultErrorMessage(r) : PQerrorMessage(c);
        std::string code = state ? state : "";
        PQclear(r);
        while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
        throw PgError("postgresql '" + sql.substr(0, 80) + "': " + msg, code);
    }
    return Res(r);
}

void exec(PGconn* c, const std::string& sql) {
    PGresult* r = PQexec(c, sql.c_str());
    const ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
        std::string msg = r ? PQresultErrorMessage(r) : PQerrorMessage(c);
        const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
        std::string code = state ? state : "";
        PQclear(r);
        throw PgError("postgresql '" + sql.substr(0, 80) + "': " + msg, code);
    }
    PQclear(r);
}

// READ COMMITTED: every statement sees the latest committed rows; the row locks taken by
// UPDATE and SELECT ... FOR UPDATE serialise the transitions of one job between hosts.
class Tx {
public:
    // `relaxed`: the commit does not wait for the WAL to reach the disk (synchronous_commit off
    // for this transaction only, set in the same round trip as BEGIN). Issue 17, a case's finish:
    // a PostgreSQL crash can lose the last such commits, never a part of one, and never one
    // without those before it (the WAL is replayed in order up to what was flushed), so the case
    // is found running and re-run (lease expiry); every other commit still waits (docs/reliability.md).
    explicit Tx(PGconn* c, bool relaxed = false) : m_c(c) {
        exec(c, relaxed ? "BEGIN; SET LOCAL synchronous_commit = off" : "BEGIN");
    }
    ~Tx() {
        if (!m_done) PQclear(PQexec(m_c, "ROLLBACK"));
    }
    void commit() {
        exec(m_c, "COMMIT");
        m_done = true;
    }

private:
    PGconn* m_c;
    bool m_done = false;
};

// The database's clock in ms: leases are compared on one clock, whatever the hosts' skew.
const char* k_db_now = "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::bigint";

std::string new_job_id() {
    static std::mutex mutex;
    static std::mt19937_64 rng{std::random_device{}()};
    std::lock_guard lock(mutex);
    static const char* hex = "0123456789abcdef";
    std::string id;
    for (int w = 0; w < 2; ++w) {
        std::uint64_t v = rng();
        for (int i = 0; i < 16; ++i, v >>= 4) id.push_back(hex[v & 0xf]);
    }
    return id;
}

const char* k_job_columns =
    "id, type, name, status, progress, created_at, started_at, finished_at, attempts, error_code, "
    "error_message, job, host_id, lease_expires_at";

JobRecord read_job(const Res& r, int row, bool with_document) {
    JobRecord j;
    j.id = r.text(row, 0);
    j.type = r.text(row, 1);
    j.name = r.opt_text(row, 2);
    j.status = r.text(row, 3);
    j.progress = r.real(row, 4);
    j.created_at_ms = r.int64(row, 5);
    j.started_at_ms = r.opt_int64(row, 6);
    j.finished_at_ms = r.opt_int64(row, 7);
    j.attempts = static_cast<int>(r.int64(row, 8));
    j.error_code = r.opt_text(row, 9);
    j.error_message = r.opt_text(row, 10);
    if (with_document) j.job = json::parse(r.text(row, 11));
    j.host_id = r.opt_text(row, 12);
    j.lease_expires_at_ms = r.opt_int64(row, 13);
    return j;
}

// The results table's summary and indexed columns (aga/api/job_index.hpp: the job type says what
// they hold; the store only writes them).
void write_summary_columns(PGconn* c, const std::string& job_id, const aga::api::ResultIndex& index) {
    const auto& columns = aga::api::indexed_result_columns();
    std::string sql = "UPDATE results SET summary = $1";
    for (std::size_t i = 0; i < columns.size(); ++i)
        sql += ", " + columns[i].name + " = $" + std::to_string(i + 2);
    sql += " WHERE job_id = $" + std::to_string(columns.size() + 2);
    std::vector<Param> params;
    params.push_back(index.summary.is_null() ? k_null : p(index.summary.dump()));
    for (const auto& col : columns) {
        const auto it = index.columns.find(col.name);
        if (it == index.columns.end() || it->is_null())
            params.push_back(k_null);
        else if (it->is_string())
            params.push_back(p(it->get<std::string>()));
        else
            params.push_back(p(it->get<double>()));
    }
    params.push_back(p(job_id));
    q(c, sql, params);
}

void close_run(PGconn* c, const std::string& id, const std::string& outcome) {
    q(c, "UPDATE job_runs SET ended_at = $1, outcome = $2 WHERE job_id = $3 AND ended_at IS NULL",
      {p(now_ms()), p(outcome), p(id)});
}

// The shared migration steps (migrations.hpp) on a PostgreSQL connection.
class PgMigrationDb final : public MigrationDb {
public:
    explicit PgMigrationDb(PGconn* c) : m_c(c) {}
    const Dialect& dialect() const override { return k_postgresql_dialect; }
    void exec(const std::string& sql) override { aga::server::exec(m_c, sql); }
    std::vector<std::string> result_ids() override {
        std::vector<std::string> ids;
        const Res r = q(m_c, "SELECT job_id FROM results");
        for (int i = 0; i < r.rows(); ++i) ids.push_back(r.text(i, 0));
        return ids;
    }
    std::optional<std::pair<std::string, std::string>> result_row(const std::string& job_id) override {
        const Res r = q(
            m_c, "SELECT j.job, r.document FROM results r JOIN jobs j ON j.id = r.job_id WHERE r.job_id = $1",
            {p(job_id)});
        if (!r.rows()) return std::nullopt;
        return std::pair{r.text(0, 0), r.text(0, 1)};
    }
    void write_index(const std::string& job_id, const aga::api::ResultIndex& index) override {
        write_summary_columns(m_c, job_id, index);
    }
    void write_outcome(const std::string& job_id, const std::string& outcome) override {
        q(m_c, "UPDATE results SET outcome = $1 WHERE job_id = $2", {p(outcome), p(job_id)});
    }

private:
    PGconn* m_c;
};

// The key of the advisory lock that serialises migrations between hosts ("agamigr" in ASCII).
constexpr long long k_migration_lock = 0x6167616d696772LL;

std::string int_array(const std::vector<HeldRun>& held, bool ids) {
    std::string out = "{";
    for (std::size_t i = 0; i < held.size(); ++i) {
        if (i) out += ",";
        // Job ids are 32 hex digits (the service checks the shape), so no quoting is needed.
        out += ids ? held[i].id : std::to_string(held[i].attempt);
    }
    return out + "}";
}

}  // namespace

// A pooled connection for the length of one call; a connection found broken is dropped and
// the next call opens a fresh one, so a database restart or a network cut heals by itself.
class PgStore::Lease {
public:
    explicit Lease(PgStore& s) : m_s(s), m_c(s.acquire()) {}
    ~Lease() { m_s.release(m_c, PQstatus(m_c) != CONNECTION_OK); }
    PGconn* get() const { return m_c; }

private:
    PgStore& m_s;
    PGconn* m_c;
};

PgStore::PgStore(const std::string& uri, StoreOptions options) : m_uri(uri), m_options(std::move(options)) {
    migrate(m_options.migrate_to > 0 ? m_options.migrate_to : latest_schema_version());
}

PgStore::~PgStore() {
    for (PGconn* c : m_idle) PQfinish(c);
}

pg_conn* PgStore::connect() {
    // Defaults first, the URI last: libpq keeps the last value of a keyword, so whatever the
    // URI sets wins. The timeouts bound how long a call can hang on a cut network (the worker
    // pool then retries), and keepalives notice a dead peer on an idle connection.
    const char* keys[] = {"connect_timeout",
                          "tcp_user_timeout",
                          "keepalives",
                          "keepalives_idle",
                          "keepalives_interval",
                          "keepalives_count",
                          "application_name",
                          "dbname",
                          nullptr};
    const char* values[] = {"5", "5000", "1", "5", "2", "2", "agad", m_uri.c_str(), nullptr};
    PGconn* c = PQconnectdbParams(keys, values, 1);
    if (!c || PQstatus(c) != CONNECTION_OK) {
        std::string msg = c ? PQerrorMessage(c) : "out of memory";
        PQfinish(c);
        while (!msg.empty() && msg.back() == '\n') msg.pop_back();
        throw StoreError("cannot connect to the PostgreSQL store: " + msg);
    }
    PQclear(PQexec(c, "SET client_min_messages = warning"));
    return c;
}

pg_conn* PgStore::acquire() {
    std::unique_lock lock(m_mutex);
    for (;;) {
        if (!m_idle.empty()) {
            PGconn* c = m_idle.back();
            m_idle.pop_back();
            return c;
        }
        if (m_open < std::max(1, m_options.readers)) {
            ++m_open;
            lock.unlock();
            try {
                return connect();
            } catch (...) {
                lock.lock();
                --m_open;
                m_cv.notify_one();
                throw;
            }
        }
        m_cv.wait(lock);
    }
}

void PgStore::release(pg_conn* c, bool broken) {
    {
        std::lock_guard lock(m_mutex);
        if (broken) {
            PQfinish(c);
            --m_open;
        } else {
            m_idle.push_back(c);
        }
    }
    m_cv.notify_one();
}

int PgStore::schema_version() {
    Lease c(*this);
    const Res r = q(c.get(), "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
    return static_cast<int>(r.int64(0, 0));
}

void PgStore::migrate(int target) {
    Lease lease(*this);
    PGconn* c = lease.get();
    // Session-level advisory lock: a second host starting at the same moment waits here and
    // then finds the schema current.
    q(c, "SELECT pg_advisory_lock($1)", {p(k_migration_lock)});
    struct Unlock {
        PGconn* c;
        ~Unlock() {
            try {
                q(c, "SELECT pg_advisory_unlock($1)", {p(k_migration_lock)});
            } catch (...) {
            }
        }
    } unlock{c};
    exec(c,
         "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, description TEXT NOT "
         "NULL, applied_at BIGINT NOT NULL)");
    const int current =
        static_cast<int>(q(c, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations").int64(0, 0));
    if (current > latest_schema_version())
        throw StoreError("database schema version " + std::to_string(current) + " is newer than this agad (" +
                         std::to_string(latest_schema_version()) + ")");
    for (const auto& m : migrations()) {
        if (m.version <= current || m.version > target) continue;
        Tx tx(c);
        PgMigrationDb db(c);
        m.apply(db);
        q(c, "INSERT INTO schema_migrations (version, description, applied_at) VALUES ($1, $2, $3)",
          {p(m.version), p(m.description), p(now_ms())});
        tx.commit();
        log_event("store.migrated",
                  {{"version", m.version}, {"description", m.description}, {"kind", "postgresql"}});
    }
}

SubmitOutcome PgStore::submit(const json& job, const std::optional<std::string>& idempotency_key,
                              const std::string& request_hash, std::size_t max_queue) {
    Lease lease(*this);
    PGconn* c = lease.get();
    std::optional<std::string> name;
    if (job.contains("name") && job["name"].is_string()) name = job["name"].get<std::string>();
    if (!idempotency_key) {
        // One statement: the queue bound and the insert. The bound is per store, counted at
        // submission (hosts submitting at the same instant may overshoot it by their number).
        const std::string id = new_job_id();
        const Res r =
            q(c,
              "INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, request_hash) "
              "SELECT $1, $2, $3, $4, 'queued', 0, $5, 0, $6 WHERE (SELECT COUNT(*) FROM jobs WHERE status = "
              "'queued') < $7 RETURNING id",
              {p(id), p(job.at("type").get<std::string>()), p(name), p(job.dump()), p(now_ms()),
               p(request_hash), p(static_cast<long long>(std::min<std::size_t>(max_queue, 1LL << 62)))});
        if (!r.rows()) return {SubmitOutcome::Kind::queue_full, {}};
        return {SubmitOutcome::Kind::created, id};
    }
    // Two hosts may take the same new key at once: the loser's INSERT hits the unique index,
    // and the retry finds the winner's job.
    for (int tries = 0;; ++tries) {
        try {
            Tx tx(c);
            if (idempotency_key) {
                const Res r = q(c, "SELECT id, request_hash FROM jobs WHERE idempotency_key = $1",
                                {p(*idempotency_key)});
                if (r.rows()) {
                    const bool same = r.opt_text(0, 1).value_or("") == request_hash;
                    return {same ? SubmitOutcome::Kind::existing : SubmitOutcome::Kind::key_conflict,
                            r.text(0, 0)};
                }
            }
            // The queue bound is per store, counted at submission (hosts submitting at the same
            // instant may overshoot it by their number, never more).
            if (static_cast<std::size_t>(
                    q(c, "SELECT COUNT(*) FROM jobs WHERE status = 'queued'").int64(0, 0)) >= max_queue)
                return {SubmitOutcome::Kind::queue_full, {}};
            const std::string id = new_job_id();
            q(c,
              "INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, "
              "idempotency_key, "
              "request_hash) VALUES ($1, $2, $3, $4, 'queued', 0, $5, 0, $6, $7)",
              {p(id), p(job.at("type").get<std::string>()), p(name), p(job.dump()), p(now_ms()),
               p(idempotency_key), p(request_hash)});
            tx.commit();
            return {SubmitOutcome::Kind::created, id};
        } catch (const PgError& e) {
            if (e.sqlstate != "23505" || tries > 2) throw;
        }
    }
}

std::optional<JobRecord> PgStore::get(const std::string& id) {
    Lease c(*this);
    const Res r = q(c.get(), std::string("SELECT ") + k_job_columns + " FROM jobs WHERE id = $1", {p(id)});
    if (!r.rows()) return std::nullopt;
    return read_job(r, 0, true);
}

std::vector<JobRecord> PgStore::list(const JobFilter& f) {
    Lease c(*this);
    const Res r =
        q(c.get(),
          std::string("SELECT ") + k_job_columns +
              " FROM jobs WHERE ($1::text IS NULL OR status = $1) AND ($2::text IS NULL OR type = $2) "
              "ORDER BY seq DESC LIMIT $3",
          {p(f.status), p(f.type), p(f.limit)});
    std::vector<JobRecord> out;
    for (int i = 0; i < r.rows(); ++i) out.push_back(read_job(r, i, false));
    return out;
}

std::vector<ResultRow> PgStore::results(const ResultFilter& f) {
    Lease c(*this);
    std::string sql = "SELECT r.job_id, r.type, r.name, r.body, r.finished_at, r.summary";
    const auto& columns = aga::api::indexed_result_columns();
    for (const auto& col : columns) sql += ", r." + col.name;
    sql += ", r.outcome, j.seq";  // viewer (issue 16): the last columns
    // lower() = lower() is SQLite's COLLATE NOCASE for the ASCII body names; the prefix is
    // compared with left(), not LIKE, so '%' and '_' in a name are plain characters.
    sql +=
        " FROM results r JOIN jobs j ON j.id = r.job_id"
        " WHERE ($1::text IS NULL OR r.type = $1) AND ($2::text IS NULL OR lower(r.body) = lower($2))"
        " AND ($3::text IS NULL OR r.name = $3) AND ($4::text IS NULL OR r.exit_reason = $4)"
        " AND ($6::text IS NULL OR r.outcome = $6)"  // viewer (issue 16)
        " AND ($7::text IS NULL OR left(r.name, length($7::text)) = $7::text)"
        " AND ($8::bigint IS NULL OR j.seq < $8::bigint)"
        " ORDER BY j.seq DESC LIMIT $5";
    const std::optional<std::string> before =
        f.before_seq ? std::optional<std::string>(std::to_string(*f.before_seq)) : std::nullopt;
    const Res r = q(c.get(), sql,
                    {p(f.type), p(f.body), p(f.name), p(f.exit_reason), p(f.limit), p(f.outcome),
                     p(f.name_prefix), p(before)});
    std::vector<ResultRow> out;
    for (int i = 0; i < r.rows(); ++i) {
        ResultRow row;
        row.job_id = r.text(i, 0);
        row.type = r.text(i, 1);
        row.name = r.opt_text(i, 2);
        row.body = r.opt_text(i, 3);
        row.finished_at_ms = r.int64(i, 4);
        row.summary = r.is_null(i, 5) ? json() : json::parse(r.text(i, 5), nullptr, false);
        row.columns = json::object();
        for (std::size_t k = 0; k < columns.size(); ++k) {
            const int col = static_cast<int>(6 + k);
            if (r.is_null(i, col)) continue;
            if (columns[k].text)
                row.columns[columns[k].name] = r.text(i, col);
            else
                row.columns[columns[k].name] = r.real(i, col);
        }
        if (const int col = static_cast<int>(6 + columns.size()); !r.is_null(i, col))
            row.outcome = r.text(i, col);
        row.seq = r.int64(i, static_cast<int>(7 + columns.size()));
        out.push_back(std::move(row));
    }
    return out;
}

std::optional<std::string> PgStore::result_document(const std::string& id) {
    Lease c(*this);
    const Res r = q(c.get(), "SELECT document FROM results WHERE job_id = $1", {p(id)});
    if (!r.rows()) return std::nullopt;
    return r.text(0, 0);
}

std::optional<std::string> PgStore::trajectory_blob(const std::string& id, const std::string& pass) {
    Lease c(*this);
    if (pass != "aga") {  // viewer (issue 16): the other passes live in pass_trajectories
        const Res r = q(c.get(), "SELECT data FROM pass_trajectories WHERE job_id = $1 AND pass = $2",
                        {p(id), p(pass)}, true);
        if (!r.rows()) return std::nullopt;
        return r.text(0, 0);
    }
    // Binary result format: the bytea arrives as its raw bytes, no hex decoding.
    const Res r = q(c.get(), "SELECT data FROM trajectories WHERE job_id = $1", {p(id)}, true);
    if (!r.rows()) return std::nullopt;
    return r.text(0, 0);
}

std::optional<JobRecord> PgStore::claim_next() {
    Lease c(*this);
    // One statement, so one round trip and atomic by itself: the claim and its run row. SKIP
    // LOCKED: a row another host is claiming right now is passed over, not waited for, so N
    // hosts claim N different jobs in parallel.
    const Res r =
        q(c.get(),
          std::string("WITH c AS (UPDATE jobs SET status = 'running', started_at = $1, attempts = attempts "
                      "+ 1, progress = 0, host_id = $2, lease_expires_at = ") +
              k_db_now +
              " + $3 WHERE seq = (SELECT seq FROM jobs WHERE status = 'queued' AND task_count = 0 ORDER BY "
              "seq LIMIT 1 "
              "FOR UPDATE SKIP LOCKED) RETURNING " +
              k_job_columns +
              "), r AS (INSERT INTO job_runs (job_id, attempt, started_at, host_id) SELECT id, attempts, "
              "started_at, host_id FROM c) SELECT " +
              k_job_columns + " FROM c",
          {p(now_ms()), p(m_options.host_id), p(m_options.lease_ms)});
    if (!r.rows()) return std::nullopt;
    return read_job(r, 0, true);
}

std::vector<std::string> PgStore::renew(const std::vector<HeldRun>& held) {
    if (held.empty()) return {};
    Lease c(*this);
    const Res r =
        q(c.get(),
          std::string("UPDATE jobs SET lease_expires_at = ") + k_db_now +
              " + $1 FROM unnest($2::text[], $3::int[]) AS h(id, attempt) WHERE jobs.id = h.id AND "
              "jobs.attempts = h.attempt AND jobs.status = 'running' AND jobs.host_id = $4 RETURNING "
              "jobs.id",
          {p(m_options.lease_ms), p(int_array(held, true)), p(int_array(held, false)), p(m_options.host_id)});
    std::vector<std::string> kept, lost;
    for (int i = 0; i < r.rows(); ++i) kept.push_back(r.text(i, 0));
    for (const auto& h : held)
        if (std::find(kept.begin(), kept.end(), h.id) == kept.end()) lost.push_back(h.id);
    return lost;
}

namespace {
// Requeues (attempt counted) or fails the running jobs `where` selects, locked FOR UPDATE
// SKIP LOCKED so two hosts expiring at once never handle the same job twice.
std::pair<int, int> orphan_jobs(PGconn* c, const std::string& where, const std::vector<Param>& params,
                                int max_attempts, const char* outcome, const char* reason) {
    Tx tx(c);
    const Res r = q(c,
                    "SELECT id, attempts FROM jobs WHERE status = 'running' AND task_count = 0 AND " + where +
                        " FOR UPDATE SKIP LOCKED",
                    params);
    int requeued = 0, failed = 0;
    for (int i = 0; i < r.rows(); ++i) {
        const std::string id = r.text(i, 0);
        const int attempts = static_cast<int>(r.int64(i, 1));
        close_run(c, id, outcome);
        if (attempts >= max_attempts) {
            q(c,
              "UPDATE jobs SET status = 'failed', finished_at = $1, error_code = 'max_attempts', "
              "error_message = $2, "
              "lease_expires_at = NULL WHERE id = $3",
              {p(now_ms()),
               p("the host running it stopped or lost the store during each of the " +
                 std::to_string(attempts) + " runs of this job"),
               p(id)});
            ++failed;
            log_event("job.failed", {{"id", id}, {"reason", "max_attempts"}, {"attempts", attempts}});
        } else {
            q(c,
              "UPDATE jobs SET status = 'queued', progress = 0, started_at = NULL, lease_expires_at = NULL "
              "WHERE "
              "id = $1",
              {p(id)});
            ++requeued;
            log_event("job.requeued", {{"id", id}, {"reason", reason}, {"attempts", attempts}});
        }
    }
    tx.commit();
    return {requeued, failed};
}
}  // namespace

// Issue 14: tasks `where` selects among the running ones go back to the queue with their attempt
// counted, or fail once started max_attempts times. Only task rows are locked here (SKIP LOCKED:
// a task being finished is left alone); the jobs' progress is refreshed in its own statement
// afterwards, so this never waits on a job row that a finish_task holds while it waits on a task.
static std::pair<int, int> orphan_tasks(PGconn* c, const std::string& where, const std::vector<Param>& params,
                                        int max_attempts, const char* reason) {
    std::vector<Param> all = params;
    all.push_back(p(max_attempts));
    all.push_back(p(now_ms()));
    const std::string n = std::to_string(params.size());
    const std::string sel =
        "SELECT job_id, idx FROM tasks WHERE status = 'running' AND " + where + " FOR UPDATE SKIP LOCKED";
    const Res r =
        q(c,
          "WITH s AS (" + sel + "), u AS (UPDATE tasks SET status = CASE WHEN tasks.attempt >= $" +
              std::to_string(params.size() + 1) +
              " THEN 'failed' ELSE 'queued' END, started_at = CASE WHEN tasks.attempt >= $" +
              std::to_string(params.size() + 1) +
              " THEN tasks.started_at END, finished_at = CASE WHEN "
              "tasks.attempt >= $" +
              std::to_string(params.size() + 1) + " THEN $" + std::to_string(params.size() + 2) +
              "::bigint END, error = CASE WHEN tasks.attempt >= $" + std::to_string(params.size() + 1) +
              " THEN 'the host running it stopped or lost the store during each of the ' || tasks.attempt "
              "|| ' runs of this case' END, lease_expires_at = NULL FROM s WHERE tasks.job_id = s.job_id AND "
              "tasks.idx = s.idx RETURNING tasks.job_id, tasks.status) SELECT COUNT(*) FILTER (WHERE status "
              "= 'queued'), COUNT(*) FILTER (WHERE status = 'failed') FROM u",
          all);
    (void)n;
    const int requeued = static_cast<int>(r.int64(0, 0)), failed = static_cast<int>(r.int64(0, 1));
    if (requeued) log_event("task.requeued", {{"reason", reason}, {"tasks", requeued}});
    if (failed) {
        log_event("task.failed", {{"reason", "max_attempts"}, {"tasks", failed}});
        q(c,
          "UPDATE jobs SET progress = GREATEST(progress, (SELECT COUNT(*)::double precision FROM tasks t "
          "WHERE "
          "t.job_id = jobs.id AND t.status IN ('succeeded', 'failed')) / task_count) WHERE task_count > 0 "
          "AND "
          "status = 'running'");
    }
    return {requeued, failed};
}

std::pair<int, int> PgStore::expire_leases(int max_attempts) {
    Lease c(*this);
    return orphan_jobs(c.get(), std::string("lease_expires_at < ") + k_db_now, {}, max_attempts,
                       "lease_expired", "lease_expired");
}

std::pair<int, int> PgStore::recover(int max_attempts) {
    // Runs held under this host id are from an earlier life of this host (a fixed --host-id
    // restarted after a crash): nobody renews them. Other hosts' runs are theirs until their
    // leases expire.
    std::pair<int, int> own;
    {
        Lease c(*this);
        own =
            orphan_jobs(c.get(), "host_id = $1", {p(m_options.host_id)}, max_attempts, "crashed", "recovery");
    }
    const auto expired = expire_leases(max_attempts);
    {
        Lease c(*this);
        orphan_tasks(c.get(), "host_id = $1", {p(m_options.host_id)}, max_attempts, "recovery");
    }
    expire_task_leases(max_attempts);
    return {own.first + expired.first, own.second + expired.second};
}

void PgStore::set_progress(const std::string& id, int attempt, double progress) {
    // The same safety net as the SQLite store: never back within a run, always in [0, 1].
    if (!std::isfinite(progress)) return;
    progress = std::clamp(progress, 0.0, 1.0);
    Lease c(*this);
    q(c.get(),
      "UPDATE jobs SET progress = GREATEST(progress, $1) WHERE id = $2 AND status = 'running' AND attempts = "
      "$3",
      {p(progress), p(id), p(attempt)});
}

namespace {
// Locks the job's row while it is still running `attempt`, so a cancel or an expiry on another
// host waits for this transaction or is seen by it.
std::optional<json> lock_running(PGconn* c, const std::string& id, int attempt) {
    const Res r =
        q(c, "SELECT job FROM jobs WHERE id = $1 AND status = 'running' AND attempts = $2 FOR UPDATE",
          {p(id), p(attempt)});
    if (!r.rows()) return std::nullopt;
    return json::parse(r.text(0, 0));
}
}  // namespace

bool PgStore::finish_succeeded(const std::string& id, int attempt, const json& result,
                               const std::optional<std::string>& trajectory,
                               const std::optional<std::string>& ga_trajectory) {
    const std::string document = result.dump();
    Lease lease(*this);
    PGconn* c = lease.get();
    // The job document never changes after submission, so it is read outside the transition.
    json job;
    {
        const Res r = q(c, "SELECT job FROM jobs WHERE id = $1 AND status = 'running' AND attempts = $2",
                        {p(id), p(attempt)});
        if (!r.rows()) return false;
        job = json::parse(r.text(0, 0));
    }
    const long long now = now_ms();
    std::optional<std::string> name;
    if (job.contains("name") && job["name"].is_string()) name = job["name"].get<std::string>();
    const aga::api::ResultIndex index = aga::api::index_result(job, result);
    // One statement: the fenced UPDATE (still running this attempt; a concurrent cancel or
    // expiry on another host holds the row lock and is re-checked after it) and, only when it
    // matched, the result, the trajectory and the run's end. A plain INSERT: a second result
    // for one job is a constraint error, never an overwrite.
    std::vector<Param> params = {p(id),   p(attempt),    p(now),     p(job.at("type").get<std::string>()),
                                 p(name), p(index.body), p(document)};
    params.push_back(index.summary.is_null() ? k_null : p(index.summary.dump()));
    std::string names = "summary", values = "$8";
    for (const auto& col : aga::api::indexed_result_columns()) {
        const auto it = index.columns.find(col.name);
        if (it == index.columns.end() || it->is_null())
            params.push_back(k_null);
        else if (it->is_string())
            params.push_back(p(it->get<std::string>()));
        else
            params.push_back(p(it->get<double>()));
        names += ", " + col.name;
        values += ", $" + std::to_string(params.size()) + (col.text ? "::text" : "::double precision");
    }
    // --- viewer (issue 16): the outcome column, in the same INSERT.
    params.push_back(p(index.outcome));
    names += ", outcome";
    values += ", $" + std::to_string(params.size()) + "::text";
    // --- end viewer
    std::string sql =
        "WITH u AS (UPDATE jobs SET status = 'succeeded', progress = 1, finished_at = $3, lease_expires_at = "
        "NULL "
        "WHERE id = $1 AND status = 'running' AND attempts = $2 RETURNING id), "
        "r AS (INSERT INTO results (job_id, type, name, body, finished_at, document, " +
        names + ") SELECT id, $4, $5, $6, $3, $7, " + values +
        " FROM u), "
        "e AS (UPDATE job_runs SET ended_at = $3, outcome = 'succeeded' WHERE job_id IN (SELECT id FROM u) "
        "AND "
        "ended_at IS NULL)";
    if (trajectory) {
        params.push_back(bytes(*trajectory));
        sql +=
            ", t AS (INSERT INTO trajectories (job_id, encoding, points, data) SELECT id, "
            "'aga-table-v1+zlib', 0, $" +
            std::to_string(params.size()) + "::bytea FROM u)";
    }
    if (ga_trajectory) {  // viewer (issue 16)
        params.push_back(bytes(*ga_trajectory));
        sql +=
            ", g AS (INSERT INTO pass_trajectories (job_id, pass, encoding, data) SELECT id, 'ga', "
            "'aga-table-v1+zlib', $" +
            std::to_string(params.size()) + "::bytea FROM u)";
    }
    sql += " SELECT COUNT(*) FROM u";
    return q(c, sql, params).int64(0, 0) == 1;
}

bool PgStore::finish_failed(const std::string& id, int attempt, const std::string& code,
                            const std::string& message) {
    Lease c(*this);
    const bool cancelled = code == "cancelled";
    const std::string status = cancelled ? "cancelled" : "failed";
    // One fenced statement: the job's end and its run's, or nothing.
    return q(c.get(),
             "WITH u AS (UPDATE jobs SET status = $3, finished_at = $4, error_code = $5, error_message = $6, "
             "lease_expires_at = NULL WHERE id = $1 AND status = 'running' AND attempts = $2 RETURNING id), "
             "e AS (UPDATE job_runs SET ended_at = $4, outcome = $3 WHERE job_id IN (SELECT id FROM u) AND "
             "ended_at "
             "IS NULL) SELECT COUNT(*) FROM u",
             {p(id), p(attempt), p(status), p(now_ms()), p(code), p(message)})
               .int64(0, 0) == 1;
}

bool PgStore::requeue(const std::string& id, int attempt) {
    Lease lease(*this);
    PGconn* c = lease.get();
    Tx tx(c);
    if (!lock_running(c, id, attempt)) return false;
    q(c,
      "UPDATE jobs SET status = 'queued', progress = 0, started_at = NULL, attempts = attempts - 1, "
      "lease_expires_at = NULL WHERE id = $1",
      {p(id)});
    close_run(c, id, "interrupted");
    tx.commit();
    return true;
}

CancelOutcome PgStore::cancel(const std::string& id) {
    Lease lease(*this);
    PGconn* c = lease.get();
    Tx tx(c);
    const Res r = q(c, "SELECT status FROM jobs WHERE id = $1 FOR UPDATE", {p(id)});
    if (!r.rows()) return CancelOutcome::not_found;
    const std::string status = r.text(0, 0);
    if (status == "cancelled") return CancelOutcome::already_cancelled;
    if (status == "succeeded" || status == "failed") return CancelOutcome::finished;
    q(c,
      "UPDATE jobs SET status = 'cancelled', finished_at = $1, error_code = 'cancelled', error_message = "
      "'cancelled by request', lease_expires_at = NULL WHERE id = $2",
      {p(now_ms()), p(id)});
    close_run(c, id, "cancelled");
    tx.commit();
    return CancelOutcome::cancelled;
}

bool PgStore::purge(const std::string& id) {
    Lease c(*this);
    return q(c.get(), "DELETE FROM jobs WHERE id = $1", {p(id)}).affected() > 0;
}

std::size_t PgStore::count_status(const std::string& status) {
    Lease c(*this);
    return static_cast<std::size_t>(
        q(c.get(), "SELECT COUNT(*) FROM jobs WHERE status = $1", {p(status)}).int64(0, 0));
}

json PgStore::counts_by_type_and_status() {
    Lease c(*this);
    const Res r = q(c.get(), "SELECT type, status, COUNT(*) FROM jobs GROUP BY type, status");
    json out = json::object();
    for (int i = 0; i < r.rows(); ++i) out[r.text(i, 0)][r.text(i, 1)] = r.int64(i, 2);
    return out;
}

json PgStore::runs(const std::string& id) {
    Lease c(*this);
    const Res r = q(
        c.get(),
        "SELECT attempt, outcome, started_at, ended_at, host_id FROM job_runs WHERE job_id = $1 ORDER BY run",
        {p(id)});
    json out = json::array();
    for (int i = 0; i < r.rows(); ++i) {
        json run = {{"attempt", r.int64(i, 0)}, {"started_at_ms", r.int64(i, 2)}};
        run["outcome"] = r.is_null(i, 1) ? json() : json(r.text(i, 1));
        run["ended_at_ms"] = r.is_null(i, 3) ? json() : json(r.int64(i, 3));
        run["host"] = r.is_null(i, 4) ? json() : json(r.text(i, 4));
        out.push_back(std::move(run));
    }
    return out;
}

json PgStore::counts_by_host() {
    Lease c(*this);
    const Res r =
        q(c.get(),
          "SELECT COALESCE(host_id, ''), 'running', COUNT(*) FROM jobs WHERE status = 'running' GROUP BY 1 "
          "UNION ALL SELECT COALESCE(host_id, ''), outcome, COUNT(*) FROM job_runs WHERE outcome IS NOT "
          "NULL GROUP BY 1, 2");
    json out = json::object();
    for (int i = 0; i < r.rows(); ++i) out[r.text(i, 0)][r.text(i, 1)] = r.int64(i, 2);
    return out;
}

// ---- tasks of fanned-out jobs (issue 14) ----

std::vector<SubmitOutcome> PgStore::submit_many(const std::vector<SubmitRequest>& requests,
                                                std::size_t max_queue) {
    Lease lease(*this);
    PGconn* c = lease.get();
    // Two hosts may take the same new key at once: the loser's INSERT hits the unique index and
    // the retry finds the winner's job (as submit does).
    for (int tries = 0;; ++tries) {
        try {
            Tx tx(c);
            std::vector<SubmitOutcome> out(requests.size(), SubmitOutcome{SubmitOutcome::Kind::created, {}});
            std::size_t fresh = 0;
            bool refused = false;
            for (std::size_t i = 0; i < requests.size(); ++i) {
                const auto& r = requests[i];
                if (!r.idempotency_key) {
                    ++fresh;
                    continue;
                }
                const Res k = q(c, "SELECT id, request_hash FROM jobs WHERE idempotency_key = $1",
                                {p(*r.idempotency_key)});
                if (k.rows()) {
                    const bool same = k.opt_text(0, 1).value_or("") == r.request_hash;
                    out[i] = {same ? SubmitOutcome::Kind::existing : SubmitOutcome::Kind::key_conflict,
                              k.text(0, 0)};
                    refused |= !same;
                } else {
                    ++fresh;
                }
            }
            const auto queued = static_cast<std::size_t>(
                q(c, "SELECT COUNT(*) FROM jobs WHERE status = 'queued'").int64(0, 0));
            if (fresh > 0 && queued + fresh > max_queue) {
                for (auto& o : out)
                    if (o.kind == SubmitOutcome::Kind::created) o = {SubmitOutcome::Kind::queue_full, {}};
                return out;  // nothing committed
            }
            if (refused) return out;  // all or nothing
            const long long now = now_ms();
            for (std::size_t i = 0; i < requests.size(); ++i) {
                if (out[i].kind != SubmitOutcome::Kind::created) continue;
                const auto& r = requests[i];
                const std::string id = new_job_id();
                std::optional<std::string> name;
                if (r.job.contains("name") && r.job["name"].is_string())
                    name = r.job["name"].get<std::string>();
                q(c,
                  "INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, "
                  "idempotency_key, "
                  "request_hash, task_count) VALUES ($1, $2, $3, $4, 'queued', 0, $5, 0, $6, $7, $8)",
                  {p(id), p(r.job.at("type").get<std::string>()), p(name), p(r.job.dump()), p(now),
                   p(r.idempotency_key), p(r.request_hash), p(static_cast<long long>(r.tasks.size()))});
                if (!r.tasks.empty()) {
                    // One statement for all the cases: json (not jsonb) keeps each element's text.
                    const json all = r.tasks;
                    q(c,
                      "INSERT INTO tasks (job_id, idx, spec, status) SELECT $1, (e.ord - 1)::int, "
                      "e.val::text, "
                      "'queued' FROM json_array_elements($2::json) WITH ORDINALITY AS e(val, ord)",
                      {p(id), p(all.dump())});
                }
                out[i].id = id;
            }
            tx.commit();
            return out;
        } catch (const PgError& e) {
            if (e.sqlstate != "23505" || tries > 2) throw;
        }
    }
}

std::optional<TaskRecord> PgStore::claim_task() {
    return retry_on_conflict([&] { return claim_task_once(); });
}

std::optional<TaskRecord> PgStore::claim_task_once() {
    Lease lease(*this);
    PGconn* c = lease.get();
    // Issue 17: the claim does not wait for the WAL flush (Tx's `relaxed`), at the price of one
    // round trip more (the COMMIT; BEGIN goes with the SET): a flush was ~10-20 ms of wall per
    // task on a loaded disk, a round trip ~0.1 ms.
    Tx tx(c, true);
    // One statement, so one round trip (issue 15: the store's cost per task): the task's claim
    // with SKIP LOCKED as for jobs (hosts claim different cases in parallel), and its job marked
    // running from its first case on (attempt 1, one run row). A second host's first case waits
    // for the job's row lock in `j` and then finds it running, as in a transaction of its own.
    const Res r = q(
        c,
        std::string("WITH s AS (SELECT t.job_id, t.idx FROM tasks t JOIN jobs j ON j.id = t.job_id WHERE "
                    "t.status = 'queued' AND j.status IN ('queued', 'running') ORDER BY j.seq, t.idx "
                    "LIMIT 1 FOR UPDATE OF t SKIP LOCKED), u AS (UPDATE tasks SET status = 'running', "
                    "attempt = tasks.attempt + 1, started_at = $1, host_id = $2, lease_expires_at = ") +
            k_db_now +
            " + $3 FROM s WHERE tasks.job_id = s.job_id AND tasks.idx = s.idx RETURNING tasks.job_id, "
            "tasks.idx, tasks.attempt, tasks.spec), j AS (UPDATE jobs SET status = 'running', started_at = "
            "$1, attempts = attempts + 1 WHERE id IN (SELECT job_id FROM u) AND status = 'queued' RETURNING "
            "id, attempts), r AS (INSERT INTO job_runs (job_id, attempt, started_at, host_id) SELECT id, "
            "attempts, $1, $2 FROM j) SELECT u.job_id, u.idx, u.attempt, u.spec, jobs.type FROM u JOIN jobs "
            "ON jobs.id = u.job_id",
        {p(now_ms()), p(m_options.host_id), p(m_options.lease_ms)});
    if (!r.rows()) return std::nullopt;
    TaskRecord rec;
    rec.job_id = r.text(0, 0);
    rec.index = static_cast<int>(r.int64(0, 1));
    rec.attempt = static_cast<int>(r.int64(0, 2));
    rec.task = json::parse(r.text(0, 3));
    rec.job_type = r.text(0, 4);
    tx.commit();
    return rec;
}

std::optional<std::variant<JobRecord, TaskRecord>> PgStore::claim_work() {
    std::optional<long long> job_seq, task_seq;
    {
        Lease c(*this);
        const Res r =
            q(c.get(),
              "SELECT (SELECT seq FROM jobs WHERE status = 'queued' AND task_count = 0 ORDER BY seq LIMIT "
              "1), (SELECT j.seq FROM tasks t JOIN jobs j ON j.id = t.job_id WHERE t.status = 'queued' AND "
              "j.status IN ('queued', 'running') ORDER BY j.seq LIMIT 1)");
        job_seq = r.opt_int64(0, 0);
        task_seq = r.opt_int64(0, 1);
    }
    if (!job_seq && !task_seq) return std::nullopt;
    // Another host may take the chosen one in between; the claim then returns the next or none.
    if (task_seq && (!job_seq || *task_seq < *job_seq)) {
        if (auto t = claim_task()) return std::variant<JobRecord, TaskRecord>(std::move(*t));
    }
    if (auto j = claim_next()) return std::variant<JobRecord, TaskRecord>(std::move(*j));
    if (auto t = claim_task()) return std::variant<JobRecord, TaskRecord>(std::move(*t));
    return std::nullopt;
}

TaskFinish PgStore::finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                                const std::string& result_or_error) {
    return retry_on_conflict(
        [&] { return finish_task_once(job_id, index, attempt, succeeded, result_or_error); });
}

TaskFinish PgStore::finish_task_once(const std::string& job_id, int index, int attempt, bool succeeded,
                                     const std::string& result_or_error) {
    Lease lease(*this);
    PGconn* c = lease.get();
    Tx tx(c, true);
    // The job's row first: the finishes of one job's cases are serialised, so exactly one of
    // them counts no case left and returns `last` (READ COMMITTED alone would let two
    // concurrent last finishes each see the other's case still running).
    if (!q(c, "SELECT 1 FROM jobs WHERE id = $1 AND status = 'running' FOR UPDATE", {p(job_id)}).rows())
        return TaskFinish::stale;
    // Fenced by attempt: a host whose lease was taken over finds another attempt (or queued).
    // One statement with the count of the job's other unfinished cases and the progress (one
    // round trip less per task); it starts after the job's lock above, so its snapshot holds
    // every other finish of this job that committed first.
    const Res n =
        q(c,
          "WITH u AS (UPDATE tasks SET status = $1, finished_at = $2, result = $3, error = $4, "
          "lease_expires_at = NULL WHERE job_id = $5 AND idx = $6 AND status = 'running' AND attempt = $7 "
          "RETURNING idx), n AS (SELECT COUNT(*) AS k FROM tasks WHERE job_id = $5 AND idx <> $6 AND status "
          "IN ('queued', 'running')), g AS (UPDATE jobs SET progress = GREATEST(progress, (task_count - "
          "(SELECT k FROM n))::double precision / task_count) WHERE id = $5 AND task_count > 0 AND EXISTS "
          "(SELECT 1 FROM u)) SELECT (SELECT k FROM n) FROM u",
          {p(succeeded ? "succeeded" : "failed"), p(now_ms()), succeeded ? p(result_or_error) : k_null,
           succeeded ? k_null : p(result_or_error), p(job_id), p(index), p(attempt)});
    if (!n.rows()) return TaskFinish::stale;
    const long long unfinished = n.int64(0, 0);
    tx.commit();
    return unfinished == 0 ? TaskFinish::last : TaskFinish::more;
}

bool PgStore::requeue_task(const std::string& job_id, int index, int attempt) {
    Lease c(*this);
    return q(c.get(),
             "UPDATE tasks SET status = 'queued', attempt = attempt - 1, started_at = NULL, lease_expires_at "
             "= NULL "
             "WHERE job_id = $1 AND idx = $2 AND status = 'running' AND attempt = $3",
             {p(job_id), p(index), p(attempt)})
               .affected() > 0;
}

std::vector<HeldTask> PgStore::renew_tasks(const std::vector<HeldTask>& held) {
    std::vector<HeldTask> lost;
    if (held.empty()) return lost;
    std::string ids = "{", idx = "{", att = "{";
    for (std::size_t i = 0; i < held.size(); ++i) {
        const char* sep = i ? "," : "";
        ids += sep + held[i].job_id;  // 32 hex digits: no quoting needed
        idx += sep + std::to_string(held[i].index);
        att += sep + std::to_string(held[i].attempt);
    }
    Lease c(*this);
    Tx tx(c.get(), true);  // issue 17, as a task's claim: a lost renewal only shortens the lease
    const Res r =
        q(c.get(),
          std::string("UPDATE tasks SET lease_expires_at = ") + k_db_now +
              " + $1 FROM unnest($2::text[], $3::int[], $4::int[]) AS h(job_id, idx, attempt) WHERE "
              "tasks.job_id = h.job_id AND tasks.idx = h.idx AND tasks.attempt = h.attempt AND "
              "tasks.status = 'running' AND tasks.host_id = $5 AND EXISTS (SELECT 1 FROM jobs j WHERE j.id "
              "= tasks.job_id AND j.status = 'running') RETURNING tasks.job_id, tasks.idx",
          {p(m_options.lease_ms), p(ids + "}"), p(idx + "}"), p(att + "}"), p(m_options.host_id)});
    for (const auto& h : held) {
        bool kept = false;
        for (int i = 0; i < r.rows() && !kept; ++i)
            kept = r.text(i, 0) == h.job_id && r.int64(i, 1) == h.index;
        if (!kept) lost.push_back(h);
    }
    tx.commit();
    return lost;
}

std::pair<int, int> PgStore::expire_task_leases(int max_attempts) {
    Lease c(*this);
    return orphan_tasks(c.get(), std::string("lease_expires_at < ") + k_db_now, {}, max_attempts,
                        "lease_expired");
}

namespace {
TaskInfo read_task(const Res& r, int row, bool with_result) {
    TaskInfo t;
    t.index = static_cast<int>(r.int64(row, 0));
    t.status = r.text(row, 1);
    t.attempt = static_cast<int>(r.int64(row, 2));
    t.started_at_ms = r.opt_int64(row, 3);
    t.finished_at_ms = r.opt_int64(row, 4);
    t.error = r.opt_text(row, 5);
    if (with_result) t.result = r.opt_text(row, 6);
    return t;
}
}  // namespace

std::vector<TaskInfo> PgStore::tasks(const std::string& job_id, bool with_results) {
    Lease c(*this);
    const Res r =
        q(c.get(),
          with_results ? "SELECT idx, status, attempt, started_at, finished_at, error, result FROM tasks "
                         "WHERE job_id = $1 ORDER BY idx"
                       : "SELECT idx, status, attempt, started_at, finished_at, error FROM tasks WHERE "
                         "job_id = $1 ORDER BY idx",
          {p(job_id)});
    std::vector<TaskInfo> out;
    for (int i = 0; i < r.rows(); ++i) out.push_back(read_task(r, i, with_results));
    return out;
}

std::optional<TaskInfo> PgStore::task(const std::string& job_id, int index) {
    Lease c(*this);
    const Res r =
        q(c.get(),
          "SELECT idx, status, attempt, started_at, finished_at, error, result FROM tasks WHERE job_id = $1 "
          "AND idx = $2",
          {p(job_id), p(index)});
    if (!r.rows()) return std::nullopt;
    return read_task(r, 0, true);
}

std::vector<std::string> PgStore::jobs_to_aggregate() {
    Lease c(*this);
    const Res r =
        q(c.get(),
          "SELECT id FROM jobs j WHERE task_count > 0 AND status IN ('queued', 'running') AND NOT EXISTS "
          "(SELECT 1 FROM tasks t WHERE t.job_id = j.id AND t.status IN ('queued', 'running')) ORDER BY seq");
    std::vector<std::string> out;
    for (int i = 0; i < r.rows(); ++i) out.push_back(r.text(i, 0));
    return out;
}

}  // namespace aga::server
