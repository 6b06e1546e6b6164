// The PostgreSQL port of the job store (sql_port.hpp): a pool of libpq connections, errors
// told apart by SQLSTATE, the database's clock for leases, and migrations serialised between
// hosts by an advisory lock.
#include "aga/server/pg_store.hpp"

#include <libpq-fe.h>

#include <algorithm>
#include <charconv>
#include <condition_variable>
#include <mutex>

#include "aga/server/log.hpp"
#include "sql_port.hpp"

namespace aga::server {

namespace {

// 40P01 deadlock_detected and 40001 serialization_failure: the transaction rolled back whole and
// may run again; 23505 unique_violation (PostgreSQL's documentation, Appendix A).
SqlError::Kind kind_of(const char* sqlstate) {
    const std::string s = sqlstate ? sqlstate : "";
    if (s == "40P01" || s == "40001") return SqlError::Kind::conflict;
    if (s == "23505") return SqlError::Kind::unique;
    return SqlError::Kind::other;
}

// An outage rather than an answer (PostgreSQL's documentation, Appendix A): class 08 connection
// exception, 57P01-57P03 the server shutting down, crashed or starting, class 53 insufficient
// resources (53100 disk_full) and class 58 system error (58030 io_error). A connection that
// broke mid-call has no SQLSTATE at all; PQstatus tells it.
bool is_outage(PGconn* c, const char* sqlstate) {
    if (PQstatus(c) != CONNECTION_OK) return true;
    const std::string s = sqlstate ? sqlstate : "";
    return s.rfind("08", 0) == 0 || s == "57P01" || s == "57P02" || s == "57P03" || s.rfind("53", 0) == 0 ||
           s.rfind("58", 0) == 0;
}

// Throws for a result that is not a success, with its message and SQLSTATE; takes `r`.
void check(PGconn* c, PGresult* r, const std::string& sql) {
    const ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return;
    const char* sqlstate = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
    const SqlError::Kind kind = kind_of(sqlstate);
    const bool outage = is_outage(c, sqlstate);
    std::string msg = r ? PQresultErrorMessage(r) : PQerrorMessage(c);
    PQclear(r);
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    // libpq's messages run over several lines ("...\n\tThis probably means..."): one line for
    // the log and the readiness document.
    std::string line;
    for (const char ch : msg) {
        const bool space = ch == '\n' || ch == '\t';
        if (!space)
            line += ch;
        else if (!line.empty() && line.back() != ' ')
            line += ' ';
    }
    msg = std::move(line);
    if (outage) throw StoreUnavailable("postgresql '" + sql.substr(0, 80) + "': " + msg);
    throw SqlError("postgresql '" + sql.substr(0, 80) + "': " + msg, kind);
}

void exec(PGconn* c, const std::string& sql) {
    PGresult* r = PQexec(c, sql.c_str());
    check(c, r, sql);
    PQclear(r);
}

// A parameter in text form: the shortest text that reads back to the same double, so a stored
// number is exact; a blob as its raw bytes (binary format).
std::optional<std::string> text_of(const SqlValue& v, bool& binary) {
    binary = false;
    if (const auto* n = std::get_if<long long>(&v)) return std::to_string(*n);
    if (const auto* d = std::get_if<double>(&v)) {
        char buf[64];
        const auto res = std::to_chars(buf, buf + sizeof buf, *d);
        return std::string(buf, res.ptr);
    }
    if (const auto* s = std::get_if<std::string>(&v)) return *s;
    if (const auto* b = std::get_if<SqlBlob>(&v)) {
        binary = true;
        return b->bytes;
    }
    return std::nullopt;
}

// The parameters of one statement in libpq's form; `texts` holds what `values` points into.
struct Params {
    std::vector<std::optional<std::string>> texts;
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    explicit Params(const std::vector<SqlParam>& params) {
        texts.reserve(params.size());
        for (const auto& prm : params) {
            bool binary = false;
            texts.push_back(text_of(prm.value, binary));
            formats.push_back(binary ? 1 : 0);
        }
        for (const auto& t : texts) {
            values.push_back(t ? t->data() : nullptr);
            lengths.push_back(t ? static_cast<int>(t->size()) : 0);
        }
    }
    int size() const { return static_cast<int>(values.size()); }
};

// The rows of a successful result; takes `r`.
SqlRows rows_of(PGresult* r) {
    SqlRows out;
    const int rows = PQntuples(r), cols = PQnfields(r);
    out.rows.resize(static_cast<std::size_t>(rows));
    for (int i = 0; i < rows; ++i) {
        auto& row = out.rows[static_cast<std::size_t>(i)];
        row.reserve(static_cast<std::size_t>(cols));
        for (int k = 0; k < cols; ++k) {
            if (PQgetisnull(r, i, k))
                row.emplace_back(std::monostate{});
            else
                row.emplace_back(
                    std::string(PQgetvalue(r, i, k), static_cast<std::size_t>(PQgetlength(r, i, k))));
        }
    }
    const char* n = PQcmdTuples(r);
    out.affected = n && *n ? std::atoll(n) : 0;
    PQclear(r);
    return out;
}

// A transaction's BEGIN (and SET LOCAL) sent with its first statement in one libpq pipeline
// (PostgreSQL's documentation, libpq "Pipeline Mode"): one round trip where BEGIN alone took
// one of its own, and told the server nothing a statement could not carry. The results are
// read in order; the first that failed is thrown (those after it are PGRES_PIPELINE_ABORTED).
// `clean` is false when the connection could not be taken out of pipeline mode (it is then
// closed rather than pooled).
SqlRows run_begun(PGconn* c, bool relaxed, const std::string& sql, const std::vector<SqlParam>& params,
                  bool binary_result, bool& clean) {
    const Params p(params);
    std::vector<std::string> statements = {"BEGIN"};
    if (relaxed) statements.push_back("SET LOCAL synchronous_commit = off");
    bool sent = PQenterPipelineMode(c) == 1;
    for (const auto& st : statements)
        sent = sent && PQsendQueryParams(c, st.c_str(), 0, nullptr, nullptr, nullptr, nullptr, 0) == 1;
    sent = sent && PQsendQueryParams(c, sql.c_str(), p.size(), nullptr, p.values.data(), p.lengths.data(),
                                     p.formats.data(), binary_result ? 1 : 0) == 1;
    sent = sent && PQpipelineSync(c) == 1;
    std::vector<PGresult*> results;
    if (sent) {
        for (std::size_t q = 0; q <= statements.size(); ++q) {
            PGresult* r = PQgetResult(c);
            results.push_back(r);
            if (!r) break;                                            // the connection broke
            while (PGresult* extra = PQgetResult(c)) PQclear(extra);  // up to the NULL ending this one
        }
        if (results.size() == statements.size() + 1 && results.back())
            if (PGresult* sync = PQgetResult(c)) PQclear(sync);  // PGRES_PIPELINE_SYNC
    }
    clean = PQexitPipelineMode(c) == 1;
    results.resize(statements.size() + 1, nullptr);
    // A missing result is the broken connection's error (check reads PQerrorMessage).
    for (std::size_t q = 0; q < statements.size(); ++q) {
        try {
            check(c, results[q], statements[q]);
        } catch (...) {
            for (std::size_t k = q + 1; k < results.size(); ++k) PQclear(results[k]);
            throw;
        }
        PQclear(results[q]);
    }
    check(c, results.back(), sql);
    return rows_of(results.back());
}

SqlRows run(PGconn* c, const std::string& sql, const std::vector<SqlParam>& params, bool binary_result) {
    const Params p(params);
    PGresult* r = PQexecParams(c, sql.c_str(), p.size(), nullptr, p.values.data(), p.lengths.data(),
                               p.formats.data(), binary_result ? 1 : 0);
    check(c, r, sql);
    return rows_of(r);
}

// The key of the advisory lock that serialises migrations between hosts ("agamigr" in ASCII).
constexpr long long k_migration_lock = 0x6167616d696772LL;

class PgPort;

// A pooled connection for the length of one call; a connection found broken is dropped and the
// next call opens a fresh one, so a database restart or a network cut heals by itself.
class PgSession final : public SqlSession {
public:
    PgSession(PgPort& port, PGconn* c) : m_port(port), m_c(c) {}
    ~PgSession() override;
    SqlRows query(const std::string& sql, const std::vector<SqlParam>& params, bool binary) override {
        if (!m_begin_owed) return run(m_c, sql, params, binary);
        m_begin_owed = false;
        bool clean = true;
        try {
            SqlRows rows = run_begun(m_c, m_relaxed, sql, params, binary, clean);
            m_broken = m_broken || !clean;
            return rows;
        } catch (...) {
            m_broken = m_broken || !clean;
            throw;
        }
    }
    void exec(const std::string& sql) override {
        if (!m_begin_owed) return aga::server::exec(m_c, sql);
        // A simple query may hold several statements: one round trip as well.
        m_begin_owed = false;
        aga::server::exec(m_c, std::string(begin_text()) + "; " + sql);
    }
    // READ COMMITTED: every statement sees the latest committed rows; the row locks taken by
    // UPDATE and SELECT ... FOR UPDATE serialise the transitions of one job between hosts.
    // `relaxed`: the commit does not wait for the WAL to reach the disk (synchronous_commit off
    // for this transaction only, set in the same round trip as BEGIN): a PostgreSQL crash can
    // lose the last such commits, never a part of one, and never one without those before it
    // (the WAL is replayed in order up to what was flushed), so the case is found running and
    // re-run (lease expiry); every other commit still waits (docs/reliability.md).
    // The BEGIN is owed until the transaction's first statement, which carries it (run_begun);
    // a transaction that ran no statement costs no round trip at all.
    void begin(bool relaxed) override {
        m_begin_owed = true;
        m_relaxed = relaxed;
    }
    void commit() override {
        if (m_begin_owed) {
            m_begin_owed = false;
            return;
        }
        aga::server::exec(m_c, "COMMIT");
    }
    void rollback() noexcept override {
        if (m_begin_owed) {
            m_begin_owed = false;
            return;
        }
        PQclear(PQexec(m_c, "ROLLBACK"));
    }

private:
    const char* begin_text() const {
        return m_relaxed ? "BEGIN; SET LOCAL synchronous_commit = off" : "BEGIN";
    }
    PgPort& m_port;
    PGconn* m_c;
    bool m_begin_owed = false;
    bool m_relaxed = false;
    bool m_broken = false;  // left in pipeline mode: closed, not pooled
};

class PgPort final : public SqlPort {
public:
    PgPort(const std::string& uri, const StoreOptions& options) : m_uri(uri), m_options(options) {}
    ~PgPort() override {
        for (PGconn* c : m_idle) PQfinish(c);
    }
    std::string kind() const override { return "postgresql"; }
    const Dialect& dialect() const override { return k_postgresql_dialect; }
    std::unique_ptr<SqlSession> writer() override { return std::make_unique<PgSession>(*this, acquire()); }
    std::unique_ptr<SqlSession> reader() override { return writer(); }
    // The database's clock in ms: leases are compared on one clock, whatever the hosts' skew.
    std::string lease_clock() const override {
        return "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::bigint";
    }
    bool shared_by_hosts() const override { return true; }
    // Session-level advisory lock: a second host starting at the same moment waits here.
    void lock_migrations(SqlSession& s) override {
        s.query("SELECT pg_advisory_lock($1)", {k_migration_lock});
    }
    void unlock_migrations(SqlSession& s) noexcept override {
        try {
            s.query("SELECT pg_advisory_unlock($1)", {k_migration_lock});
        } catch (...) {
        }
    }

    void release(PGconn* c, bool broken) {
        {
            std::lock_guard lock(m_mutex);
            if (broken || PQstatus(c) != CONNECTION_OK) {
                PQfinish(c);
                --m_open;
            } else {
                m_idle.push_back(c);
            }
        }
        m_cv.notify_one();
    }

private:
    std::string m_uri;
    StoreOptions m_options;
    std::mutex m_mutex;
    std::condition_variable m_cv;
    std::vector<PGconn*> m_idle;  // connected, not in a session
    int m_open = 0;               // connected, idle or in a session

    PGconn* connect() {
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
            throw StoreUnavailable("cannot connect to the PostgreSQL store: " + msg);
        }
        PQclear(PQexec(c, "SET client_min_messages = warning"));
        return c;
    }
    PGconn* acquire() {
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
};

PgSession::~PgSession() { m_port.release(m_c, m_broken); }

}  // namespace

std::unique_ptr<SqlPort> make_postgresql_port(const std::string& uri, const StoreOptions& options) {
    return std::make_unique<PgPort>(uri, options);
}

}  // namespace aga::server
