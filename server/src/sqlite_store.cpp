// The SQLite port of the job store (sql_port.hpp): one writer connection behind one mutex, a
// small pool of reader connections, and what SQLite spells its own way.
#include "aga/server/sqlite_store.hpp"

#include <sqlite3.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "aga/server/log.hpp"
#include "sql_port.hpp"

namespace aga::server {

namespace {

using steady = std::chrono::steady_clock;

// The file cannot be read or written as a database any more: the disk is full, an I/O error,
// the file cannot be opened, it became read-only (SQLITE_READONLY_DBMOVED: it was renamed or
// removed), or what is there is not the database (replaced, corrupt). An outage of the store,
// not a failed statement (https://www.sqlite.org/rescode.html).
bool is_outage(int extended_code) {
    switch (extended_code & 0xff) {
        case SQLITE_FULL:
        case SQLITE_IOERR:
        case SQLITE_CANTOPEN:
        case SQLITE_READONLY:
        case SQLITE_NOTADB:
        case SQLITE_CORRUPT:
            return true;
        default:
            return false;
    }
}

[[noreturn]] void fail(sqlite3* db, const std::string& what) {
    const int code = db ? sqlite3_extended_errcode(db) : SQLITE_CANTOPEN;
    const std::string msg = what + ": " + (db ? sqlite3_errmsg(db) : "cannot open");
    if (is_outage(code)) throw StoreUnavailable("sqlite " + msg);
    const bool unique = code == SQLITE_CONSTRAINT_UNIQUE || code == SQLITE_CONSTRAINT_PRIMARYKEY;
    throw SqlError(msg, unique ? SqlError::Kind::unique : SqlError::Kind::other);
}

void exec(sqlite3* db, const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
        std::string msg = err ? err : "unknown";
        sqlite3_free(err);
        msg = "sql '" + sql.substr(0, 80) + "': " + msg;
        if (is_outage(sqlite3_extended_errcode(db))) throw StoreUnavailable("sqlite " + msg);
        throw SqlError(msg, SqlError::Kind::other);
    }
}

// The identity of the file a path names now (device and inode), if it names one.
std::optional<std::pair<dev_t, ino_t>> file_identity(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return std::nullopt;
    return std::pair{st.st_dev, st.st_ino};
}

// `$N` (the store's parameters) as SQLite's `?N`; text in quotes is left alone.
std::string sqlite_placeholders(const std::string& sql) {
    std::string out = sql;
    bool quoted = false;
    for (std::size_t i = 0; i < out.size(); ++i) {
        if (out[i] == '\'') quoted = !quoted;
        if (!quoted && out[i] == '$' && i + 1 < out.size() && out[i + 1] >= '0' && out[i + 1] <= '9')
            out[i] = '?';
    }
    return out;
}

// One connection and the statements prepared on it. Preparing is most of what a short statement
// costs (a job's status read: about 125,000 of its 360,000 instructions, measured with
// callgrind), and the store runs the same few dozen texts again and again, so each connection
// keeps its most recently used ones. SQLite prepares a kept statement again by itself when the
// schema has changed (sqlite3_prepare_v3, https://www.sqlite.org/c3ref/prepare.html). The cache
// is bounded: a text with a literal in it (the lease clock) is new at every call and only ever
// pushes out the least recently used statement. A connection is used by one session at a time
// (the writer's mutex, the reader pool), so the cache needs no lock of its own.
class Connection {
public:
    explicit Connection(sqlite3* db) : m_db(db) {}
    ~Connection() {
        // Every statement finalised first: sqlite3_close refuses a connection that has some.
        for (const Kept& k : m_kept) sqlite3_finalize(k.st);
        sqlite3_close(m_db);
    }
    Connection(const Connection&) = delete;
    Connection& operator=(const Connection&) = delete;

    sqlite3* db() const { return m_db; }

    // The statement for `text` (the store's `$N` parameters), reset and without bindings.
    sqlite3_stmt* statement(const std::string& text) {
        for (std::size_t i = 0; i < m_kept.size(); ++i) {
            if (m_kept[i].text != text) continue;
            // Most recently used first, so eviction takes the back.
            std::rotate(m_kept.begin(), m_kept.begin() + static_cast<std::ptrdiff_t>(i),
                        m_kept.begin() + static_cast<std::ptrdiff_t>(i) + 1);
            return m_kept.front().st;
        }
        const std::string sql = sqlite_placeholders(text);
        sqlite3_stmt* st = nullptr;
        if (sqlite3_prepare_v3(m_db, sql.c_str(), -1, SQLITE_PREPARE_PERSISTENT, &st, nullptr) != SQLITE_OK) {
            sqlite3_finalize(st);
            fail(m_db, "prepare '" + sql.substr(0, 80) + "'");
        }
        if (m_kept.size() >= k_kept) {
            sqlite3_finalize(m_kept.back().st);
            m_kept.pop_back();
        }
        m_kept.insert(m_kept.begin(), Kept{text, st});
        return st;
    }

    static constexpr std::size_t k_kept = 32;

private:
    struct Kept {
        std::string text;
        sqlite3_stmt* st;
    };
    sqlite3* m_db;
    std::vector<Kept> m_kept;  // most recently used first
};

// One statement, bound and stepped to its end, then reset: a kept statement that was not reset
// would hold its read transaction open (a stale snapshot, and the WAL never checkpointed).
SqlRows run(Connection& conn, const std::string& text, const std::vector<SqlParam>& params) {
    sqlite3* db = conn.db();
    sqlite3_stmt* st = conn.statement(text);
    struct Reset {
        sqlite3_stmt* st;
        ~Reset() {
            sqlite3_reset(st);
            sqlite3_clear_bindings(st);  // a bound body is not kept alive until the next call
        }
    } reset{st};
    for (std::size_t i = 0; i < params.size(); ++i) {
        const int k = static_cast<int>(i + 1);
        const SqlValue& v = params[i].value;
        int rc = SQLITE_OK;
        if (const auto* n = std::get_if<long long>(&v))
            rc = sqlite3_bind_int64(st, k, *n);
        else if (const auto* d = std::get_if<double>(&v))
            rc = sqlite3_bind_double(st, k, *d);
        else if (const auto* s = std::get_if<std::string>(&v))
            rc = sqlite3_bind_text(st, k, s->data(), static_cast<int>(s->size()), SQLITE_TRANSIENT);
        else if (const auto* b = std::get_if<SqlBlob>(&v))
            rc = sqlite3_bind_blob(st, k, b->bytes.data(), static_cast<int>(b->bytes.size()),
                                   SQLITE_TRANSIENT);
        else
            rc = sqlite3_bind_null(st, k);
        if (rc != SQLITE_OK) fail(db, "bind");
    }
    SqlRows out;
    for (;;) {
        const int rc = sqlite3_step(st);
        if (rc == SQLITE_DONE) break;
        if (rc != SQLITE_ROW) fail(db, "step '" + sqlite_placeholders(text).substr(0, 80) + "'");
        auto& row = out.rows.emplace_back();
        const int n = sqlite3_column_count(st);
        for (int c = 0; c < n; ++c) {
            switch (sqlite3_column_type(st, c)) {
                case SQLITE_INTEGER:
                    row.emplace_back(static_cast<long long>(sqlite3_column_int64(st, c)));
                    break;
                case SQLITE_FLOAT:
                    row.emplace_back(sqlite3_column_double(st, c));
                    break;
                case SQLITE_TEXT: {
                    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(st, c));
                    row.emplace_back(std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(st, c))));
                    break;
                }
                case SQLITE_BLOB: {
                    const auto* p = static_cast<const char*>(sqlite3_column_blob(st, c));
                    const auto n_bytes = static_cast<std::size_t>(sqlite3_column_bytes(st, c));
                    row.emplace_back(SqlBlob{p ? std::string(p, n_bytes) : std::string()});
                    break;
                }
                default:
                    row.emplace_back(std::monostate{});
            }
        }
    }
    out.affected = sqlite3_changes(db);
    return out;
}

class SqlitePort;

class SqliteSession final : public SqlSession {
public:
    // `lock`: the write mutex, held for the session's life (the writer); `release`: gives a
    // reader connection back.
    SqliteSession(Connection& conn, std::unique_lock<std::mutex> lock,
                  std::function<void(Connection*)> release)
        : m_conn(conn), m_db(conn.db()), m_lock(std::move(lock)), m_release(std::move(release)) {}
    ~SqliteSession() override {
        if (m_release) m_release(&m_conn);
    }
    SqlRows query(const std::string& sql, const std::vector<SqlParam>& params, bool) override {
        return run(m_conn, sql, params);
    }
    void exec(const std::string& sql) override { aga::server::exec(m_db, sql); }
    // BEGIN IMMEDIATE takes the write lock up front, so a transaction never has to be retried
    // half-way.
    //
    // `relaxed`: the transactions of a task's cycle (claim, lease renewal, finish, requeue)
    // commit with synchronous = NORMAL, every other one with FULL. In WAL mode NORMAL skips the
    // fsync at commit (the WAL is still synced at each checkpoint): a committed transaction
    // survives a process crash or SIGKILL as with FULL (it is in the OS's page cache), and only an
    // OS crash or power cut can lose the last ones; the WAL's cumulative frame checksums make
    // recovery keep a prefix of the commits, so the database is consistent, and the next FULL
    // commit (a job's submission, finish or its sweep's table) makes every earlier one durable.
    // What such a loss undoes is a case's claim or finish, never an accepted job: the case is
    // then `running` or `queued` again and is re-run (recovery at start re-queues running tasks),
    // and its job cannot have its table yet, because the table is built only after every case's
    // finish and stored with FULL. docs/reliability.md.
    void begin(bool relaxed) override {
        if (relaxed) aga::server::exec(m_db, "PRAGMA synchronous = NORMAL");
        m_relaxed = relaxed;
        try {
            aga::server::exec(m_db, "BEGIN IMMEDIATE");
        } catch (...) {
            restore();
            throw;
        }
    }
    void commit() override {
        aga::server::exec(m_db, "COMMIT");
        restore();
    }
    void rollback() noexcept override {
        sqlite3_exec(m_db, "ROLLBACK", nullptr, nullptr, nullptr);
        restore();
    }

private:
    void restore() noexcept {
        if (m_relaxed) sqlite3_exec(m_db, "PRAGMA synchronous = FULL", nullptr, nullptr, nullptr);
        m_relaxed = false;
    }
    Connection& m_conn;
    sqlite3* m_db;
    std::unique_lock<std::mutex> m_lock;
    std::function<void(Connection*)> m_release;
    bool m_relaxed = false;
};

class SqlitePort final : public SqlPort {
public:
    SqlitePort(const std::string& path, const StoreOptions& options) : m_path(path), m_options(options) {
        m_writer = open_connection(true);
        m_identity = file_identity(m_path);
    }
    ~SqlitePort() override {
        m_all_readers.clear();
        m_writer.reset();
    }
    std::string kind() const override { return "sqlite"; }
    const Dialect& dialect() const override { return k_sqlite_dialect; }
    std::unique_ptr<SqlSession> writer() override {
        // Checked once the write mutex is held: a submission that waited behind a long write
        // session is checked against the file as it is when its own session starts.
        std::unique_lock lock(m_write_mutex);
        check_file(true);
        return std::make_unique<SqliteSession>(*m_writer, std::move(lock), nullptr);
    }
    std::unique_ptr<SqlSession> reader() override {
        check_file(false);
        return std::make_unique<SqliteSession>(*acquire_reader(), std::unique_lock<std::mutex>(),
                                               [this](Connection* c) { release_reader(c); });
    }
    // The host's own clock (one host uses the store), read by a function of the connection
    // rather than written into the text as a literal: a claim or a lease renewal is then the
    // same statement every time, kept prepared like the others, instead of a new text that
    // pushes a kept statement out of the connection's cache.
    std::string lease_clock() const override { return "aga_now_ms()"; }
    bool shared_by_hosts() const override { return false; }
    // The writer session holds the write mutex, and one process owns the file.
    void lock_migrations(SqlSession&) override {}
    void unlock_migrations(SqlSession&) noexcept override {}

private:
    // A database file removed or replaced under agad: SQLite would go on writing to the unlinked
    // inode (gone at the next start) or read another database. Checked (one stat(2)) before every
    // writer session, so that no submission is answered 202 into a file that is gone; a reader
    // session checks when the last check that found the file is k_reader_check old, so a status
    // read of a removed file answers from its last state for at most that long, and the reads of
    // a busy daemon do not each pay a system call. A path that named no file at open (an
    // in-memory database) has nothing to check.
    void check_file(bool writer) const {
        if (!m_identity) return;
        const auto at = steady::now();
        if (!writer &&
            at < steady::time_point(steady::duration(m_reader_checked_until.load(std::memory_order_relaxed))))
            return;
        const auto now = file_identity(m_path);
        if (!now || *now != *m_identity) {
            // Found gone: every session checks again until the file is back, so that no read
            // answers from the lost file meanwhile (and health does not flip back to up).
            m_reader_checked_until.store(0, std::memory_order_relaxed);
            throw StoreUnavailable("the database file " + m_path + (now ? " was replaced" : " was removed"));
        }
        m_reader_checked_until.store((at + k_reader_check).time_since_epoch().count(),
                                     std::memory_order_relaxed);
    }
    static constexpr auto k_reader_check = std::chrono::milliseconds(100);

    std::unique_ptr<Connection> open_connection(bool writer) {
        sqlite3* db = nullptr;
        const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
        if (sqlite3_open_v2(m_path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
            std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
            sqlite3_close(db);
            throw StoreUnavailable("cannot open " + m_path + ": " + msg);
        }
        sqlite3_busy_timeout(db, m_options.busy_timeout_ms);
        try {
            exec(db, "PRAGMA foreign_keys = ON");
            // now_ms() of log.hpp, the clock the store's other timestamps are written with. Not
            // SQLITE_DETERMINISTIC: it is read each time a statement evaluates it.
            if (sqlite3_create_function(
                    db, "aga_now_ms", 0, SQLITE_UTF8 | SQLITE_DIRECTONLY, nullptr,
                    [](sqlite3_context* c, int, sqlite3_value**) { sqlite3_result_int64(c, now_ms()); },
                    nullptr, nullptr) != SQLITE_OK)
                throw StoreUnavailable("cannot register aga_now_ms on " + m_path + ": " + sqlite3_errmsg(db));
            if (writer) {
                // WAL: readers never block the writer; FULL: a committed state transition
                // survives a power cut, not only a process crash, except a task's cycle's
                // (SqliteSession::begin's `relaxed`).
                exec(db, "PRAGMA journal_mode = WAL");
                exec(db, "PRAGMA synchronous = FULL");
            }
        } catch (...) {
            sqlite3_close(db);
            throw;
        }
        return std::make_unique<Connection>(db);
    }
    Connection* acquire_reader() {
        std::unique_lock lock(m_reader_mutex);
        if (m_idle_readers.empty() && static_cast<int>(m_all_readers.size()) < m_options.readers) {
            m_all_readers.push_back(open_connection(false));
            return m_all_readers.back().get();
        }
        m_reader_cv.wait(lock, [&] { return !m_idle_readers.empty(); });
        Connection* c = m_idle_readers.back();
        m_idle_readers.pop_back();
        return c;
    }
    void release_reader(Connection* c) {
        {
            std::lock_guard lock(m_reader_mutex);
            m_idle_readers.push_back(c);
        }
        m_reader_cv.notify_one();
    }

    std::string m_path;
    std::optional<std::pair<dev_t, ino_t>> m_identity;  // of the file at open
    // Until when (steady clock ticks) a reader session needs no check_file.
    mutable std::atomic<steady::rep> m_reader_checked_until{0};
    StoreOptions m_options;
    std::mutex m_write_mutex;
    std::unique_ptr<Connection> m_writer;
    std::mutex m_reader_mutex;
    std::condition_variable m_reader_cv;
    std::vector<Connection*> m_idle_readers;
    std::vector<std::unique_ptr<Connection>> m_all_readers;
};

}  // namespace

std::unique_ptr<SqlPort> make_sqlite_port(const std::string& path, const StoreOptions& options) {
    return std::make_unique<SqlitePort>(path, options);
}

}  // namespace aga::server
