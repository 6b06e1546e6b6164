#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "aga/server/log.hpp"
#include "aga/server/sqlite_store.hpp"
#include "migrations.hpp"

namespace aga::server {

namespace {

[[noreturn]] void fail(sqlite3* db, const std::string& what) {
    throw StoreError(what + ": " + (db ? sqlite3_errmsg(db) : "cannot open"));
}

void exec(sqlite3* db, const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
        std::string msg = err ? err : "unknown";
        sqlite3_free(err);
        throw StoreError(std::string("sql '") + sql + "': " + msg);
    }
}

// A prepared statement; bind indices start at 1, columns at 0.
class Stmt {
public:
    Stmt(sqlite3* db, const char* sql) : m_db(db) {
        if (sqlite3_prepare_v2(db, sql, -1, &m_stmt, nullptr) != SQLITE_OK)
            fail(db, std::string("prepare '") + sql + "'");
    }
    ~Stmt() { sqlite3_finalize(m_stmt); }
    Stmt(const Stmt&) = delete;
    Stmt& operator=(const Stmt&) = delete;

    Stmt& bind(int i, const std::string& v) {
        check(sqlite3_bind_text(m_stmt, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
        return *this;
    }
    Stmt& bind(int i, const char* v) { return bind(i, std::string(v)); }
    Stmt& bind(int i, const std::optional<std::string>& v) { return v ? bind(i, *v) : bind_null(i); }
    Stmt& bind(int i, long long v) {
        check(sqlite3_bind_int64(m_stmt, i, v));
        return *this;
    }
    Stmt& bind(int i, int v) { return bind(i, static_cast<long long>(v)); }
    Stmt& bind(int i, double v) {
        check(sqlite3_bind_double(m_stmt, i, v));
        return *this;
    }
    Stmt& bind(int i, const std::optional<double>& v) { return v ? bind(i, *v) : bind_null(i); }
    Stmt& bind_blob(int i, const std::string& v) {
        check(sqlite3_bind_blob(m_stmt, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
        return *this;
    }
    Stmt& bind_null(int i) {
        check(sqlite3_bind_null(m_stmt, i));
        return *this;
    }
    // True while a row is available.
    bool step() {
        const int rc = sqlite3_step(m_stmt);
        if (rc == SQLITE_ROW) return true;
        if (rc == SQLITE_DONE) return false;
        fail(m_db, std::string("step '") + sqlite3_sql(m_stmt) + "'");
    }
    void run() {
        while (step()) {
        }
    }
    bool is_null(int c) const { return sqlite3_column_type(m_stmt, c) == SQLITE_NULL; }
    sqlite3_stmt* raw() const { return m_stmt; }
    std::string text(int c) const {
        const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(m_stmt, c));
        return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(m_stmt, c))) : std::string();
    }
    std::optional<std::string> opt_text(int c) const {
        if (is_null(c)) return std::nullopt;
        return text(c);
    }
    long long int64(int c) const { return sqlite3_column_int64(m_stmt, c); }
    std::optional<long long> opt_int64(int c) const {
        if (is_null(c)) return std::nullopt;
        return int64(c);
    }
    double real(int c) const { return sqlite3_column_double(m_stmt, c); }
    std::string blob(int c) const {
        const void* p = sqlite3_column_blob(m_stmt, c);
        return p ? std::string(static_cast<const char*>(p),
                               static_cast<std::size_t>(sqlite3_column_bytes(m_stmt, c)))
                 : std::string();
    }

private:
    void check(int rc) {
        if (rc != SQLITE_OK) fail(m_db, "bind");
    }
    sqlite3* m_db;
    sqlite3_stmt* m_stmt = nullptr;
};

// BEGIN IMMEDIATE takes the write lock up front, so a transaction never has to be retried
// half-way; the destructor rolls back anything not committed (an exception on the way).
class Transaction {
public:
    explicit Transaction(sqlite3* db) : m_db(db) { exec(db, "BEGIN IMMEDIATE"); }
    ~Transaction() {
        if (!m_done) sqlite3_exec(m_db, "ROLLBACK", nullptr, nullptr, nullptr);
    }
    void commit() {
        exec(m_db, "COMMIT");
        m_done = true;
    }

private:
    sqlite3* m_db;
    bool m_done = false;
};

// Issue 17: the transactions of a task's cycle (claim, lease renewal, finish, requeue) commit
// with synchronous = NORMAL, every other one with FULL. In WAL mode NORMAL skips the fsync at
// commit (the WAL is still synced at each checkpoint): a committed transaction survives a process
// crash or SIGKILL as with FULL (it is in the OS's page cache), and only an OS crash or power cut
// can lose the last ones; the WAL's cumulative frame checksums make recovery keep a prefix of the
// commits, so the database is consistent, and the next FULL commit (a job's submission, finish or
// its sweep's table) makes every earlier one durable. What such a loss undoes is a case's claim
// or finish, never an accepted job: the case is then `running` or `queued` again and is re-run
// (recovery at start re-queues running tasks), and its job cannot have its table yet, because
// the table is built only after every case's finish and stored with FULL. docs/reliability.md.
class RelaxedDurability {
public:
    explicit RelaxedDurability(sqlite3* db) : m_db(db) { exec(db, "PRAGMA synchronous = NORMAL"); }
    ~RelaxedDurability() { sqlite3_exec(m_db, "PRAGMA synchronous = FULL", nullptr, nullptr, nullptr); }
    RelaxedDurability(const RelaxedDurability&) = delete;
    RelaxedDurability& operator=(const RelaxedDurability&) = delete;

private:
    sqlite3* m_db;
};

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

JobRecord read_job(const Stmt& s, bool with_document) {
    JobRecord r;
    r.id = s.text(0);
    r.type = s.text(1);
    r.name = s.opt_text(2);
    r.status = s.text(3);
    r.progress = s.real(4);
    r.created_at_ms = s.int64(5);
    r.started_at_ms = s.opt_int64(6);
    r.finished_at_ms = s.opt_int64(7);
    r.attempts = static_cast<int>(s.int64(8));
    r.error_code = s.opt_text(9);
    r.error_message = s.opt_text(10);
    if (with_document) r.job = json::parse(s.text(11));
    r.host_id = s.opt_text(12);
    r.lease_expires_at_ms = s.opt_int64(13);
    return r;
}

}  // namespace

namespace {

// The results table's summary and indexed columns (aga/api/job_index.hpp: the job type says what
// they hold; the store only writes them).
void write_summary_columns(sqlite3* db, const std::string& job_id, const aga::api::ResultIndex& index) {
    const auto& columns = aga::api::indexed_result_columns();
    std::string sql = "UPDATE results SET summary = ?1";
    for (std::size_t i = 0; i < columns.size(); ++i)
        sql += ", " + columns[i].name + " = ?" + std::to_string(i + 2);
    sql += " WHERE job_id = ?" + std::to_string(columns.size() + 2);
    Stmt s(db, sql.c_str());
    if (index.summary.is_null())
        s.bind_null(1);
    else
        s.bind(1, index.summary.dump());
    for (std::size_t i = 0; i < columns.size(); ++i) {
        const int idx = static_cast<int>(i + 2);
        const auto it = index.columns.find(columns[i].name);
        if (it == index.columns.end() || it->is_null())
            s.bind_null(idx);
        else if (it->is_string())
            s.bind(idx, it->get<std::string>());
        else
            s.bind(idx, it->get<double>());
    }
    s.bind(static_cast<int>(columns.size() + 2), job_id);
    s.run();
}

}  // namespace

namespace {

// The shared migration steps (migrations.hpp) on a SQLite connection.
class SqliteMigrationDb final : public MigrationDb {
public:
    explicit SqliteMigrationDb(sqlite3* db) : m_db(db) {}
    const Dialect& dialect() const override { return k_sqlite_dialect; }
    void exec(const std::string& sql) override { aga::server::exec(m_db, sql.c_str()); }
    std::vector<std::string> result_ids() override {
        std::vector<std::string> ids;
        Stmt s(m_db, "SELECT job_id FROM results");
        while (s.step()) ids.push_back(s.text(0));
        return ids;
    }
    std::optional<std::pair<std::string, std::string>> result_row(const std::string& job_id) override {
        Stmt s(m_db,
               "SELECT j.job, r.document FROM results r JOIN jobs j ON j.id = r.job_id WHERE r.job_id = ?1");
        s.bind(1, job_id);
        if (!s.step()) return std::nullopt;
        return std::pair{s.text(0), s.text(1)};
    }
    void write_index(const std::string& job_id, const aga::api::ResultIndex& index) override {
        write_summary_columns(m_db, job_id, index);
    }
    void write_outcome(const std::string& job_id, const std::string& outcome) override {
        Stmt u(m_db, "UPDATE results SET outcome = ?1 WHERE job_id = ?2");
        u.bind(1, outcome).bind(2, job_id).run();
    }

private:
    sqlite3* m_db;
};

void close_run(sqlite3* db, const std::string& id, const std::string& outcome) {
    Stmt s(db, "UPDATE job_runs SET ended_at = ?1, outcome = ?2 WHERE job_id = ?3 AND ended_at IS NULL");
    s.bind(1, now_ms()).bind(2, outcome).bind(3, id).run();
}

}  // namespace

SqliteStore::SqliteStore(const std::string& path, StoreOptions options) : m_path(path), m_options(options) {
    m_writer = open_connection(true);
    try {
        migrate(m_options.migrate_to > 0 ? m_options.migrate_to : latest_schema_version());
    } catch (...) {
        sqlite3_close(m_writer);
        throw;
    }
}

SqliteStore::~SqliteStore() {
    for (sqlite3* db : m_all_readers) sqlite3_close(db);
    sqlite3_close(m_writer);
}

sqlite3* SqliteStore::open_connection(bool writer) {
    sqlite3* db = nullptr;
    const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
    if (sqlite3_open_v2(m_path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
        std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
        sqlite3_close(db);
        throw StoreError("cannot open " + m_path + ": " + msg);
    }
    sqlite3_busy_timeout(db, m_options.busy_timeout_ms);
    exec(db, "PRAGMA foreign_keys = ON");
    if (writer) {
        // WAL: readers never block the writer; FULL: a committed state transition survives a
        // power cut, not only a process crash (every write here is a transition or a
        // throttled progress update), except a task's cycle's (RelaxedDurability, issue 17).
        exec(db, "PRAGMA journal_mode = WAL");
        exec(db, "PRAGMA synchronous = FULL");
    }
    return db;
}

int Store::latest_schema_version() { return migrations().back().version; }

int SqliteStore::schema_version() {
    std::lock_guard lock(m_write_mutex);
    Stmt s(m_writer, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
    s.step();
    return static_cast<int>(s.int64(0));
}

void SqliteStore::migrate(int target) {
    std::lock_guard lock(m_write_mutex);
    exec(m_writer,
         "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, description TEXT NOT "
         "NULL, "
         "applied_at INTEGER NOT NULL)");
    int current = 0;
    {
        Stmt s(m_writer, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
        s.step();
        current = static_cast<int>(s.int64(0));
    }
    if (current > latest_schema_version())
        throw StoreError("database schema version " + std::to_string(current) + " is newer than this agad (" +
                         std::to_string(latest_schema_version()) + ")");
    for (const auto& m : migrations()) {
        if (m.version <= current || m.version > target) continue;
        Transaction tx(m_writer);
        SqliteMigrationDb db(m_writer);
        m.apply(db);
        Stmt s(m_writer,
               "INSERT INTO schema_migrations (version, description, applied_at) VALUES (?1, ?2, ?3)");
        s.bind(1, m.version).bind(2, m.description).bind(3, now_ms()).run();
        tx.commit();
        log_event("store.migrated", {{"version", m.version}, {"description", m.description}});
    }
}

class SqliteStore::ReaderLease {
public:
    explicit ReaderLease(SqliteStore& store) : m_store(store), m_db(store.acquire_reader()) {}
    ~ReaderLease() { m_store.release_reader(m_db); }
    sqlite3* get() const { return m_db; }

private:
    SqliteStore& m_store;
    sqlite3* m_db;
};

sqlite3* SqliteStore::acquire_reader() {
    std::unique_lock lock(m_reader_mutex);
    if (m_idle_readers.empty() && static_cast<int>(m_all_readers.size()) < m_options.readers) {
        sqlite3* db = open_connection(false);
        m_all_readers.push_back(db);
        return db;
    }
    m_reader_cv.wait(lock, [&] { return !m_idle_readers.empty(); });
    sqlite3* db = m_idle_readers.back();
    m_idle_readers.pop_back();
    return db;
}

void SqliteStore::release_reader(sqlite3* db) {
    {
        std::lock_guard lock(m_reader_mutex);
        m_idle_readers.push_back(db);
    }
    m_reader_cv.notify_one();
}

SubmitOutcome SqliteStore::submit(const json& job, const std::optional<std::string>& idempotency_key,
                                  const std::string& request_hash, std::size_t max_queue) {
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    if (idempotency_key) {
        Stmt s(m_writer, "SELECT id, request_hash FROM jobs WHERE idempotency_key = ?1");
        s.bind(1, *idempotency_key);
        if (s.step()) {
            const bool same = s.opt_text(1).value_or("") == request_hash;
            return {same ? SubmitOutcome::Kind::existing : SubmitOutcome::Kind::key_conflict, s.text(0)};
        }
    }
    {
        Stmt s(m_writer, "SELECT COUNT(*) FROM jobs WHERE status = 'queued'");
        s.step();
        if (static_cast<std::size_t>(s.int64(0)) >= max_queue) return {SubmitOutcome::Kind::queue_full, {}};
    }
    const std::string id = new_job_id();
    std::optional<std::string> name;
    if (job.contains("name") && job["name"].is_string()) name = job["name"].get<std::string>();
    Stmt s(m_writer,
           "INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, idempotency_key, "
           "request_hash) "
           "VALUES (?1, ?2, ?3, ?4, 'queued', 0, ?5, 0, ?6, ?7)");
    s.bind(1, id)
        .bind(2, job.at("type").get<std::string>())
        .bind(3, name)
        .bind(4, job.dump())
        .bind(5, now_ms());
    s.bind(6, idempotency_key).bind(7, request_hash).run();
    tx.commit();
    return {SubmitOutcome::Kind::created, id};
}

std::optional<JobRecord> SqliteStore::get(const std::string& id) {
    ReaderLease db(*this);
    Stmt s(db.get(), (std::string("SELECT ") + k_job_columns + " FROM jobs WHERE id = ?1").c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_job(s, true);
}

std::vector<JobRecord> SqliteStore::list(const JobFilter& f) {
    ReaderLease db(*this);
    Stmt s(db.get(), (std::string("SELECT ") + k_job_columns +
                      " FROM jobs WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR type = ?2) "
                      "ORDER BY seq DESC LIMIT ?3")
                         .c_str());
    s.bind(1, f.status).bind(2, f.type).bind(3, f.limit);
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(read_job(s, false));
    return out;
}

std::vector<ResultRow> SqliteStore::results(const ResultFilter& f) {
    ReaderLease db(*this);
    std::string sql = "SELECT r.job_id, r.type, r.name, r.body, r.finished_at, r.summary";
    const auto& columns = aga::api::indexed_result_columns();
    for (const auto& c : columns) sql += ", r." + c.name;
    sql += ", r.outcome, j.seq";  // viewer (issue 16): the last columns
    // The prefix is compared with substr, not LIKE, so '%' and '_' in a name are plain characters.
    sql +=
        " FROM results r JOIN jobs j ON j.id = r.job_id"
        " WHERE (?1 IS NULL OR r.type = ?1) AND (?2 IS NULL OR r.body = ?2 COLLATE NOCASE)"
        " AND (?3 IS NULL OR r.name = ?3) AND (?4 IS NULL OR r.exit_reason = ?4)"
        " AND (?6 IS NULL OR r.outcome = ?6)"  // viewer (issue 16)
        " AND (?7 IS NULL OR substr(CAST(r.name AS BLOB), 1, length(CAST(?7 AS BLOB))) = CAST(?7 AS BLOB))"
        " AND (?8 IS NULL OR j.seq < ?8)"
        " ORDER BY j.seq DESC LIMIT ?5";
    Stmt s(db.get(), sql.c_str());
    s.bind(1, f.type).bind(2, f.body).bind(3, f.name).bind(4, f.exit_reason).bind(5, f.limit);
    s.bind(6, f.outcome).bind(7, f.name_prefix);
    if (f.before_seq) s.bind(8, *f.before_seq);
    std::vector<ResultRow> out;
    while (s.step()) {
        ResultRow r;
        r.job_id = s.text(0);
        r.type = s.text(1);
        r.name = s.opt_text(2);
        r.body = s.opt_text(3);
        r.finished_at_ms = s.int64(4);
        r.summary = s.is_null(5) ? json() : json::parse(s.text(5), nullptr, false);
        r.columns = json::object();
        for (std::size_t i = 0; i < columns.size(); ++i) {
            const int c = static_cast<int>(6 + i);
            if (s.is_null(c)) continue;
            if (columns[i].text)
                r.columns[columns[i].name] = s.text(c);
            else
                r.columns[columns[i].name] = s.real(c);
        }
        if (const int c = static_cast<int>(6 + columns.size()); !s.is_null(c)) r.outcome = s.text(c);
        r.seq = s.int64(static_cast<int>(7 + columns.size()));
        out.push_back(std::move(r));
    }
    return out;
}

std::optional<std::string> SqliteStore::result_document(const std::string& id) {
    ReaderLease db(*this);
    Stmt s(db.get(), "SELECT document FROM results WHERE job_id = ?1");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return s.text(0);
}

std::optional<std::string> SqliteStore::trajectory_blob(const std::string& id, const std::string& pass) {
    ReaderLease db(*this);
    if (pass != "aga") {  // viewer (issue 16): the other passes live in pass_trajectories
        Stmt s(db.get(), "SELECT data FROM pass_trajectories WHERE job_id = ?1 AND pass = ?2");
        s.bind(1, id).bind(2, pass);
        if (!s.step()) return std::nullopt;
        return s.blob(0);
    }
    Stmt s(db.get(), "SELECT data FROM trajectories WHERE job_id = ?1");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return s.blob(0);
}

std::optional<JobRecord> SqliteStore::claim_next() {
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    std::string id;
    {
        // Jobs with tasks are never claimed whole: their tasks are (claim_task).
        Stmt s(m_writer,
               "SELECT id FROM jobs WHERE status = 'queued' AND task_count = 0 ORDER BY seq LIMIT 1");
        if (!s.step()) return std::nullopt;
        id = s.text(0);
    }
    const long long now = now_ms();
    Stmt u(m_writer,
           "UPDATE jobs SET status = 'running', started_at = ?1, attempts = attempts + 1, progress = 0, "
           "host_id = ?3, lease_expires_at = ?4 WHERE id = ?2");
    u.bind(1, now).bind(2, id).bind(3, m_options.host_id).bind(4, now + m_options.lease_ms).run();
    Stmt r(m_writer, (std::string("SELECT ") + k_job_columns + " FROM jobs WHERE id = ?1").c_str());
    r.bind(1, id);
    r.step();
    JobRecord rec = read_job(r, true);
    Stmt run(m_writer, "INSERT INTO job_runs (job_id, attempt, started_at, host_id) VALUES (?1, ?2, ?3, ?4)");
    run.bind(1, id).bind(2, rec.attempts).bind(3, now).bind(4, m_options.host_id).run();
    tx.commit();
    return rec;
}

void SqliteStore::set_progress(const std::string& id, int attempt, double progress) {
    std::lock_guard lock(m_write_mutex);
    // A safety net only (the runners report forward): what clients read never goes back within a
    // run and stays in [0, 1]; a non-finite report is dropped.
    if (!std::isfinite(progress)) return;
    progress = std::clamp(progress, 0.0, 1.0);
    Stmt s(m_writer,
           "UPDATE jobs SET progress = max(progress, ?1) WHERE id = ?2 AND status = 'running' AND attempts = "
           "?3");
    s.bind(1, progress).bind(2, id).bind(3, attempt).run();
}

namespace {
bool still_running(sqlite3* db, const std::string& id, int attempt) {
    Stmt s(db, "SELECT 1 FROM jobs WHERE id = ?1 AND status = 'running' AND attempts = ?2");
    s.bind(1, id).bind(2, attempt);
    return s.step();
}
}  // namespace

bool SqliteStore::finish_succeeded(const std::string& id, int attempt, const json& result,
                                   const std::optional<std::string>& trajectory,
                                   const std::optional<std::string>& ga_trajectory) {
    const std::string document = result.dump();
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    if (!still_running(m_writer, id, attempt)) return false;
    json job;
    {
        Stmt s(m_writer, "SELECT job FROM jobs WHERE id = ?1");
        s.bind(1, id);
        s.step();
        job = json::parse(s.text(0));
    }
    const long long now = now_ms();
    std::optional<std::string> name;
    if (job.contains("name") && job["name"].is_string()) name = job["name"].get<std::string>();
    const aga::api::ResultIndex index = aga::api::index_result(job, result);
    // A plain INSERT: a second result for the same job is a constraint error, never a silent
    // overwrite, which is the store's half of "run to completion exactly once".
    Stmt ins(m_writer,
             "INSERT INTO results (job_id, type, name, body, finished_at, document) VALUES (?1, ?2, ?3, ?4, "
             "?5, ?6)");
    ins.bind(1, id).bind(2, job.at("type").get<std::string>()).bind(3, name).bind(4, index.body).bind(5, now);
    ins.bind(6, document).run();
    write_summary_columns(m_writer, id, index);
    if (trajectory) {
        Stmt t(m_writer,
               "INSERT INTO trajectories (job_id, encoding, points, data) VALUES (?1, 'aga-table-v1+zlib', "
               "0, ?2)");
        t.bind(1, id).bind_blob(2, *trajectory).run();
    }
    // --- viewer (issue 16)
    if (ga_trajectory) {
        Stmt t(m_writer,
               "INSERT INTO pass_trajectories (job_id, pass, encoding, data) VALUES (?1, 'ga', "
               "'aga-table-v1+zlib', ?2)");
        t.bind(1, id).bind_blob(2, *ga_trajectory).run();
    }
    if (index.outcome) {
        Stmt t(m_writer, "UPDATE results SET outcome = ?1 WHERE job_id = ?2");
        t.bind(1, *index.outcome).bind(2, id).run();
    }
    // --- end viewer
    Stmt u(
        m_writer,
        "UPDATE jobs SET status = 'succeeded', progress = 1, finished_at = ?1, lease_expires_at = NULL WHERE "
        "id = ?2");
    u.bind(1, now).bind(2, id).run();
    close_run(m_writer, id, "succeeded");
    tx.commit();
    return true;
}

bool SqliteStore::finish_failed(const std::string& id, int attempt, const std::string& code,
                                const std::string& message) {
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    if (!still_running(m_writer, id, attempt)) return false;
    const bool cancelled = code == "cancelled";
    Stmt u(m_writer,
           "UPDATE jobs SET status = ?1, finished_at = ?2, error_code = ?3, error_message = ?4, "
           "lease_expires_at = "
           "NULL WHERE id = ?5");
    u.bind(1, cancelled ? "cancelled" : "failed")
        .bind(2, now_ms())
        .bind(3, code)
        .bind(4, message)
        .bind(5, id)
        .run();
    close_run(m_writer, id, cancelled ? "cancelled" : "failed");
    tx.commit();
    return true;
}

bool SqliteStore::requeue(const std::string& id, int attempt) {
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    if (!still_running(m_writer, id, attempt)) return false;
    Stmt u(m_writer,
           "UPDATE jobs SET status = 'queued', progress = 0, started_at = NULL, attempts = attempts - 1, "
           "lease_expires_at = NULL WHERE id = ?1");
    u.bind(1, id).run();
    close_run(m_writer, id, "interrupted");
    tx.commit();
    return true;
}

CancelOutcome SqliteStore::cancel(const std::string& id) {
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    std::string status;
    {
        Stmt s(m_writer, "SELECT status FROM jobs WHERE id = ?1");
        s.bind(1, id);
        if (!s.step()) return CancelOutcome::not_found;
        status = s.text(0);
    }
    if (status == "cancelled") return CancelOutcome::already_cancelled;
    if (status == "succeeded" || status == "failed") return CancelOutcome::finished;
    Stmt u(m_writer,
           "UPDATE jobs SET status = 'cancelled', finished_at = ?1, error_code = 'cancelled', "
           "error_message = 'cancelled by request', lease_expires_at = NULL WHERE id = ?2");
    u.bind(1, now_ms()).bind(2, id).run();
    close_run(m_writer, id, "cancelled");
    tx.commit();
    return CancelOutcome::cancelled;
}

bool SqliteStore::purge(const std::string& id) {
    std::lock_guard lock(m_write_mutex);
    Stmt s(m_writer, "DELETE FROM jobs WHERE id = ?1");
    s.bind(1, id).run();
    return sqlite3_changes(m_writer) > 0;
}

namespace {
// Issue 14: tasks the WHERE clause selects among the running ones (a crash's, or expired leases)
// go back to the queue with their attempt counted, or fail once they have been started
// max_attempts times; their job stays as it was (a sweep killed mid-run resumes with its
// unfinished cases only; finished ones are never re-run). The caller holds the write mutex.
std::pair<int, int> orphan_tasks(sqlite3* db, const std::string& where, long long now, int max_attempts,
                                 const char* reason) {
    Transaction tx(db);
    Stmt f(db, ("UPDATE tasks SET status = 'failed', finished_at = ?1, lease_expires_at = NULL, error = 'the "
                "host running it stopped or lost the store during each of the ' || attempt || ' runs of this "
                "case' WHERE status = 'running' AND attempt >= ?2 AND " +
                where)
                   .c_str());
    f.bind(1, now).bind(2, max_attempts).run();
    const int failed = sqlite3_changes(db);
    if (failed) log_event("task.failed", {{"reason", "max_attempts"}, {"tasks", failed}});
    Stmt q(db,
           ("UPDATE tasks SET status = 'queued', started_at = NULL, lease_expires_at = NULL WHERE status = "
            "'running' AND " +
            where)
               .c_str());
    if (where.find("?1") != std::string::npos) q.bind(1, now);
    q.run();
    const int requeued = sqlite3_changes(db);
    if (requeued) log_event("task.requeued", {{"reason", reason}, {"tasks", requeued}});
    // Progress from what is stored, whatever the crash interrupted.
    exec(
        db,
        "UPDATE jobs SET progress = (SELECT CAST(COUNT(*) AS REAL) FROM tasks t WHERE t.job_id = jobs.id AND "
        "t.status IN ('succeeded', 'failed')) / task_count WHERE task_count > 0 AND status IN ('queued', "
        "'running')");
    tx.commit();
    return {requeued, failed};
}
}  // namespace

// Requeues (the attempt counted) or fails the running jobs the WHERE clause selects; the caller
// holds the write mutex.
namespace {
std::pair<int, int> orphan_jobs(sqlite3* db, const std::string& where, long long now, int max_attempts,
                                const char* outcome, const char* reason) {
    Transaction tx(db);
    std::vector<std::pair<std::string, int>> running;
    {
        Stmt s(db, ("SELECT id, attempts FROM jobs WHERE status = 'running' AND task_count = 0 AND " + where)
                       .c_str());
        if (where.find("?1") != std::string::npos) s.bind(1, now);
        while (s.step()) running.emplace_back(s.text(0), static_cast<int>(s.int64(1)));
    }
    int requeued = 0, failed = 0;
    for (const auto& [id, attempts] : running) {
        close_run(db, id, outcome);
        if (attempts >= max_attempts) {
            Stmt u(db,
                   "UPDATE jobs SET status = 'failed', finished_at = ?1, error_code = 'max_attempts', "
                   "error_message = ?2, lease_expires_at = NULL WHERE id = ?3");
            u.bind(1, now_ms())
                .bind(2, "the daemon stopped during each of the " + std::to_string(attempts) +
                             " runs of this job")
                .bind(3, id)
                .run();
            ++failed;
            log_event("job.failed", {{"id", id}, {"reason", "max_attempts"}, {"attempts", attempts}});
        } else {
            Stmt u(
                db,
                "UPDATE jobs SET status = 'queued', progress = 0, started_at = NULL, lease_expires_at = NULL "
                "WHERE id = ?1");
            u.bind(1, id).run();
            ++requeued;
            log_event("job.requeued", {{"id", id}, {"reason", reason}, {"attempts", attempts}});
        }
    }
    tx.commit();
    return {requeued, failed};
}
}  // namespace

// One host owns a SQLite store (the lock file), so every job running at start-up is an orphan.
std::pair<int, int> SqliteStore::recover(int max_attempts) {
    std::lock_guard lock(m_write_mutex);
    const auto jobs = orphan_jobs(m_writer, "1", now_ms(), max_attempts, "crashed", "recovery");
    orphan_tasks(m_writer, "1", now_ms(), max_attempts, "recovery");
    return jobs;
}

std::pair<int, int> SqliteStore::expire_leases(int max_attempts) {
    std::lock_guard lock(m_write_mutex);
    return orphan_jobs(m_writer, "lease_expires_at < ?1", now_ms(), max_attempts, "lease_expired",
                       "lease_expired");
}

std::vector<std::string> SqliteStore::renew(const std::vector<HeldRun>& held) {
    std::vector<std::string> lost;
    if (held.empty()) return lost;
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    const long long until = now_ms() + m_options.lease_ms;
    for (const auto& h : held) {
        Stmt u(m_writer,
               "UPDATE jobs SET lease_expires_at = ?1 WHERE id = ?2 AND attempts = ?3 AND status = 'running' "
               "AND host_id = ?4");
        u.bind(1, until).bind(2, h.id).bind(3, h.attempt).bind(4, m_options.host_id).run();
        if (sqlite3_changes(m_writer) == 0) lost.push_back(h.id);
    }
    tx.commit();
    return lost;
}

json SqliteStore::counts_by_host() {
    ReaderLease db(*this);
    Stmt s(
        db.get(),
        "SELECT COALESCE(host_id, ''), 'running', COUNT(*) FROM jobs WHERE status = 'running' GROUP BY 1 "
        "UNION ALL SELECT COALESCE(host_id, ''), outcome, COUNT(*) FROM job_runs WHERE outcome IS NOT NULL "
        "GROUP BY 1, 2");
    json out = json::object();
    while (s.step()) out[s.text(0)][s.text(1)] = s.int64(2);
    return out;
}

std::size_t SqliteStore::count_status(const std::string& status) {
    ReaderLease db(*this);
    Stmt s(db.get(), "SELECT COUNT(*) FROM jobs WHERE status = ?1");
    s.bind(1, status);
    s.step();
    return static_cast<std::size_t>(s.int64(0));
}

json SqliteStore::counts_by_type_and_status() {
    ReaderLease db(*this);
    Stmt s(db.get(), "SELECT type, status, COUNT(*) FROM jobs GROUP BY type, status");
    json out = json::object();
    while (s.step()) out[s.text(0)][s.text(1)] = s.int64(2);
    return out;
}

json SqliteStore::runs(const std::string& id) {
    ReaderLease db(*this);
    Stmt s(db.get(),
           "SELECT attempt, outcome, started_at, ended_at, host_id FROM job_runs WHERE job_id = ?1 ORDER BY "
           "run");
    s.bind(1, id);
    json out = json::array();
    while (s.step()) {
        json r = {{"attempt", s.int64(0)}, {"started_at_ms", s.int64(2)}};
        r["outcome"] = s.is_null(1) ? json() : json(s.text(1));
        r["ended_at_ms"] = s.is_null(3) ? json() : json(s.int64(3));
        r["host"] = s.is_null(4) ? json() : json(s.text(4));
        out.push_back(std::move(r));
    }
    return out;
}

// ---- tasks of fanned-out jobs (issue 14) ----

std::vector<SubmitOutcome> SqliteStore::submit_many(const std::vector<SubmitRequest>& requests,
                                                    std::size_t max_queue) {
    std::lock_guard lock(m_write_mutex);
    Transaction tx(m_writer);
    std::vector<SubmitOutcome> out(requests.size(), SubmitOutcome{SubmitOutcome::Kind::created, {}});
    std::size_t fresh = 0;
    bool refused = false;
    for (std::size_t i = 0; i < requests.size(); ++i) {
        const auto& r = requests[i];
        if (!r.idempotency_key) {
            ++fresh;
            continue;
        }
        Stmt s(m_writer, "SELECT id, request_hash FROM jobs WHERE idempotency_key = ?1");
        s.bind(1, *r.idempotency_key);
        if (s.step()) {
            const bool same = s.opt_text(1).value_or("") == r.request_hash;
            out[i] = {same ? SubmitOutcome::Kind::existing : SubmitOutcome::Kind::key_conflict, s.text(0)};
            refused |= !same;
        } else {
            ++fresh;
        }
    }
    {
        Stmt s(m_writer, "SELECT COUNT(*) FROM jobs WHERE status = 'queued'");
        s.step();
        if (fresh > 0 && static_cast<std::size_t>(s.int64(0)) + fresh > max_queue) {
            for (auto& o : out)
                if (o.kind == SubmitOutcome::Kind::created) o = {SubmitOutcome::Kind::queue_full, {}};
            return out;  // nothing committed
        }
    }
    if (refused) return out;  // all or nothing: the rollback undoes nothing yet written
    const long long now = now_ms();
    for (std::size_t i = 0; i < requests.size(); ++i) {
        if (out[i].kind != SubmitOutcome::Kind::created) continue;
        const auto& r = requests[i];
        const std::string id = new_job_id();
        std::optional<std::string> name;
        if (r.job.contains("name") && r.job["name"].is_string()) name = r.job["name"].get<std::string>();
        Stmt s(
            m_writer,
            "INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, idempotency_key, "
            "request_hash, task_count) VALUES (?1, ?2, ?3, ?4, 'queued', 0, ?5, 0, ?6, ?7, ?8)");
        s.bind(1, id)
            .bind(2, r.job.at("type").get<std::string>())
            .bind(3, name)
            .bind(4, r.job.dump())
            .bind(5, now);
        s.bind(6, r.idempotency_key)
            .bind(7, r.request_hash)
            .bind(8, static_cast<long long>(r.tasks.size()))
            .run();
        Stmt t(m_writer, "INSERT INTO tasks (job_id, idx, spec, status) VALUES (?1, ?2, ?3, 'queued')");
        for (std::size_t k = 0; k < r.tasks.size(); ++k) {
            t.bind(1, id).bind(2, static_cast<long long>(k)).bind(3, r.tasks[k].dump()).run();
            sqlite3_reset(t.raw());
        }
        out[i].id = id;
    }
    tx.commit();
    return out;
}

std::optional<TaskRecord> SqliteStore::claim_task() {
    std::lock_guard lock(m_write_mutex);
    const RelaxedDurability relaxed(m_writer);
    Transaction tx(m_writer);
    TaskRecord rec;
    std::string job_status;
    {
        Stmt s(
            m_writer,
            "SELECT t.job_id, t.idx, j.type, j.status, t.spec FROM tasks t JOIN jobs j ON j.id = t.job_id "
            "WHERE t.status = 'queued' AND j.status IN ('queued', 'running') ORDER BY j.seq, t.idx LIMIT 1");
        if (!s.step()) return std::nullopt;
        rec.job_id = s.text(0);
        rec.index = static_cast<int>(s.int64(1));
        rec.job_type = s.text(2);
        job_status = s.text(3);
        rec.task = json::parse(s.text(4));
    }
    const long long now = now_ms();
    Stmt u(m_writer,
           "UPDATE tasks SET status = 'running', attempt = attempt + 1, started_at = ?1, host_id = ?4, "
           "lease_expires_at = ?5 WHERE job_id = ?2 AND idx = ?3");
    u.bind(1, now).bind(2, rec.job_id).bind(3, rec.index).bind(4, m_options.host_id);
    u.bind(5, now + m_options.lease_ms).run();
    {
        Stmt a(m_writer, "SELECT attempt FROM tasks WHERE job_id = ?1 AND idx = ?2");
        a.bind(1, rec.job_id).bind(2, rec.index);
        a.step();
        rec.attempt = static_cast<int>(a.int64(0));
    }
    if (job_status == "queued") {
        Stmt j(m_writer,
               "UPDATE jobs SET status = 'running', started_at = ?1, attempts = attempts + 1 WHERE id = ?2");
        j.bind(1, now).bind(2, rec.job_id).run();
        Stmt run(m_writer,
                 "INSERT INTO job_runs (job_id, attempt, started_at, host_id) SELECT id, attempts, ?2, ?3 "
                 "FROM jobs "
                 "WHERE id = ?1");
        run.bind(1, rec.job_id).bind(2, now).bind(3, m_options.host_id).run();
    }
    tx.commit();
    return rec;
}

std::optional<std::variant<JobRecord, TaskRecord>> SqliteStore::claim_work() {
    std::optional<long long> job_seq, task_seq;
    {
        std::lock_guard lock(m_write_mutex);
        Stmt j(m_writer,
               "SELECT seq FROM jobs WHERE status = 'queued' AND task_count = 0 ORDER BY seq LIMIT 1");
        if (j.step()) job_seq = j.int64(0);
        Stmt t(
            m_writer,
            "SELECT j.seq FROM tasks t JOIN jobs j ON j.id = t.job_id WHERE t.status = 'queued' AND j.status "
            "IN ('queued', 'running') ORDER BY j.seq LIMIT 1");
        if (t.step()) task_seq = t.int64(0);
    }
    // Another worker may take the chosen one in between; the claim then returns the next or none.
    if (task_seq && (!job_seq || *task_seq < *job_seq)) {
        if (auto t = claim_task()) return std::variant<JobRecord, TaskRecord>(std::move(*t));
    }
    if (auto j = claim_next()) return std::variant<JobRecord, TaskRecord>(std::move(*j));
    if (auto t = claim_task()) return std::variant<JobRecord, TaskRecord>(std::move(*t));
    return std::nullopt;
}

TaskFinish SqliteStore::finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                                    const std::string& result_or_error) {
    std::lock_guard lock(m_write_mutex);
    const RelaxedDurability relaxed(m_writer);
    Transaction tx(m_writer);
    {
        Stmt s(m_writer,
               "SELECT 1 FROM tasks t JOIN jobs j ON j.id = t.job_id WHERE t.job_id = ?1 AND t.idx = ?2 AND "
               "t.status = 'running' AND t.attempt = ?3 AND j.status = 'running'");
        s.bind(1, job_id).bind(2, index).bind(3, attempt);
        if (!s.step()) return TaskFinish::stale;
    }
    Stmt u(m_writer,
           "UPDATE tasks SET status = ?1, finished_at = ?2, result = ?3, error = ?4, lease_expires_at = NULL "
           "WHERE "
           "job_id = ?5 AND idx = ?6");
    u.bind(1, succeeded ? "succeeded" : "failed").bind(2, now_ms());
    if (succeeded)
        u.bind(3, result_or_error).bind_null(4);
    else
        u.bind_null(3).bind(4, result_or_error);
    u.bind(5, job_id).bind(6, index).run();
    long long unfinished = 0;
    {
        Stmt c(m_writer, "SELECT COUNT(*) FROM tasks WHERE job_id = ?1 AND status IN ('queued', 'running')");
        c.bind(1, job_id);
        c.step();
        unfinished = c.int64(0);
    }
    Stmt p(m_writer,
           "UPDATE jobs SET progress = CAST(task_count - ?1 AS REAL) / task_count WHERE id = ?2 AND "
           "task_count > 0");
    p.bind(1, unfinished).bind(2, job_id).run();
    tx.commit();
    return unfinished == 0 ? TaskFinish::last : TaskFinish::more;
}

bool SqliteStore::requeue_task(const std::string& job_id, int index, int attempt) {
    std::lock_guard lock(m_write_mutex);
    const RelaxedDurability relaxed(m_writer);
    Stmt u(m_writer,
           "UPDATE tasks SET status = 'queued', attempt = attempt - 1, started_at = NULL, lease_expires_at = "
           "NULL "
           "WHERE job_id = ?1 AND idx = ?2 AND status = 'running' AND attempt = ?3");
    u.bind(1, job_id).bind(2, index).bind(3, attempt).run();
    return sqlite3_changes(m_writer) > 0;
}

std::vector<HeldTask> SqliteStore::renew_tasks(const std::vector<HeldTask>& held) {
    std::vector<HeldTask> lost;
    if (held.empty()) return lost;
    std::lock_guard lock(m_write_mutex);
    const RelaxedDurability relaxed(m_writer);
    Transaction tx(m_writer);
    const long long until = now_ms() + m_options.lease_ms;
    for (const auto& h : held) {
        // Still this attempt, here, and its job not cancelled or purged.
        Stmt u(m_writer,
               "UPDATE tasks SET lease_expires_at = ?1 WHERE job_id = ?2 AND idx = ?3 AND attempt = ?4 AND "
               "status = "
               "'running' AND host_id = ?5 AND EXISTS (SELECT 1 FROM jobs j WHERE j.id = tasks.job_id AND "
               "j.status "
               "= 'running')");
        u.bind(1, until)
            .bind(2, h.job_id)
            .bind(3, h.index)
            .bind(4, h.attempt)
            .bind(5, m_options.host_id)
            .run();
        if (sqlite3_changes(m_writer) == 0) lost.push_back(h);
    }
    tx.commit();
    return lost;
}

std::pair<int, int> SqliteStore::expire_task_leases(int max_attempts) {
    std::lock_guard lock(m_write_mutex);
    return orphan_tasks(m_writer, "lease_expires_at < ?1", now_ms(), max_attempts, "lease_expired");
}

namespace {
TaskInfo read_task(const Stmt& s, bool with_result) {
    TaskInfo t;
    t.index = static_cast<int>(s.int64(0));
    t.status = s.text(1);
    t.attempt = static_cast<int>(s.int64(2));
    t.started_at_ms = s.opt_int64(3);
    t.finished_at_ms = s.opt_int64(4);
    t.error = s.opt_text(5);
    if (with_result) t.result = s.opt_text(6);
    return t;
}
}  // namespace

std::vector<TaskInfo> SqliteStore::tasks(const std::string& job_id, bool with_results) {
    ReaderLease db(*this);
    Stmt s(db.get(), with_results
                         ? "SELECT idx, status, attempt, started_at, finished_at, error, result FROM tasks "
                           "WHERE job_id = ?1 ORDER BY idx"
                         : "SELECT idx, status, attempt, started_at, finished_at, error FROM tasks WHERE "
                           "job_id = ?1 ORDER BY idx");
    s.bind(1, job_id);
    std::vector<TaskInfo> out;
    while (s.step()) out.push_back(read_task(s, with_results));
    return out;
}

std::optional<TaskInfo> SqliteStore::task(const std::string& job_id, int index) {
    ReaderLease db(*this);
    Stmt s(db.get(),
           "SELECT idx, status, attempt, started_at, finished_at, error, result FROM tasks WHERE job_id = ?1 "
           "AND "
           "idx = ?2");
    s.bind(1, job_id).bind(2, index);
    if (!s.step()) return std::nullopt;
    return read_task(s, true);
}

std::vector<std::string> SqliteStore::jobs_to_aggregate() {
    ReaderLease db(*this);
    Stmt s(db.get(),
           "SELECT id FROM jobs j WHERE task_count > 0 AND status IN ('queued', 'running') AND NOT EXISTS "
           "(SELECT "
           "1 FROM tasks t WHERE t.job_id = j.id AND t.status IN ('queued', 'running')) ORDER BY seq");
    std::vector<std::string> out;
    while (s.step()) out.push_back(s.text(0));
    return out;
}

}  // namespace aga::server
