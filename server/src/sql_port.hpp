#pragma once
// The port SqlStore's state machine runs on: what differs between the SQL dialects it stores in
// (SQLite, PostgreSQL) and nothing else. A statement is written once, numbering its parameters
// $1, $2, ... and naming the dialect's spellings by {placeholder} (Dialect, migrations.hpp);
// a session runs it on one connection, in or out of a transaction.
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "aga/server/store.hpp"
#include "migrations.hpp"

namespace aga::server {

struct SqlBlob {
    std::string bytes;
};

// A parameter or a result cell. PostgreSQL's cells arrive as text and are read as the column's
// type by SqlRows; SQLite's keep the type they were stored with.
using SqlValue = std::variant<std::monostate, long long, double, std::string, SqlBlob>;

// A statement parameter; std::nullopt (or an empty optional) is SQL NULL.
struct SqlParam {
    SqlValue value;
    SqlParam(std::nullopt_t) {}
    SqlParam(int v) : value(static_cast<long long>(v)) {}
    SqlParam(long long v) : value(v) {}
    SqlParam(std::size_t v) : value(static_cast<long long>(v)) {}
    SqlParam(double v) : value(v) {}
    SqlParam(std::string v) : value(std::move(v)) {}
    SqlParam(std::string_view v) : value(std::string(v)) {}
    SqlParam(const char* v) : value(std::string(v)) {}
    SqlParam(const std::optional<std::string>& v) {
        if (v) value = *v;
    }
    SqlParam(const std::optional<long long>& v) {
        if (v) value = *v;
    }
    SqlParam(SqlBlob v) : value(std::move(v)) {}
};

// A statement's result rows (columns from 0) and how many rows it changed.
class SqlRows {
public:
    std::vector<std::vector<SqlValue>> rows;
    long long affected = 0;

    std::size_t size() const { return rows.size(); }
    bool empty() const { return rows.empty(); }
    bool is_null(std::size_t r, int c) const;
    std::string text(std::size_t r, int c) const;  // a blob's bytes too
    std::optional<std::string> opt_text(std::size_t r, int c) const;
    long long int64(std::size_t r, int c) const;
    std::optional<long long> opt_int64(std::size_t r, int c) const;
    double real(std::size_t r, int c) const;

private:
    const SqlValue& at(std::size_t r, int c) const;
};

// A failed statement. `conflict`: a deadlock or serialization failure, after which the whole
// transaction may be run again; `unique`: a unique or primary key violation.
class SqlError : public StoreError {
public:
    enum class Kind { other, conflict, unique };
    SqlError(const std::string& what, Kind kind) : StoreError(what), kind(kind) {}
    Kind kind;
};

// One connection for the length of one store call.
class SqlSession {
public:
    virtual ~SqlSession() = default;
    // One statement with its parameters. `binary`: the cells are raw bytes (a bytea column read
    // without its text encoding); SQLite's blobs always are.
    virtual SqlRows query(const std::string& sql, const std::vector<SqlParam>& params = {},
                          bool binary = false) = 0;
    // Statements without parameters, separated by ';'.
    virtual void exec(const std::string& sql) = 0;
    // `relaxed`: this transaction's commit need not wait for the disk (docs/reliability.md):
    // only the transactions of a task's cycle ask for it.
    virtual void begin(bool relaxed) = 0;
    virtual void commit() = 0;
    virtual void rollback() noexcept = 0;
};

class SqlPort {
public:
    virtual ~SqlPort() = default;
    // "sqlite" or "postgresql".
    virtual std::string kind() const = 0;
    virtual const Dialect& dialect() const = 0;
    // A session for a state transition (SQLite: the one writer connection, held under the write
    // mutex for the session's life) and one for a read.
    virtual std::unique_ptr<SqlSession> writer() = 0;
    virtual std::unique_ptr<SqlSession> reader() = 0;
    // The clock leases are set and compared on, as SQL: one clock for every host that shares
    // the store (PostgreSQL: the database's), whatever their skew.
    virtual std::string lease_clock() const = 0;
    // Whether several hosts share the store: then only expired leases and runs held under this
    // host's id are orphans at start-up; a store with one host (SQLite's lock file) has every
    // running job orphaned by a restart.
    virtual bool shared_by_hosts() const = 0;
    // Serialises migrations between hosts starting together, on the session's connection.
    virtual void lock_migrations(SqlSession& session) = 0;
    virtual void unlock_migrations(SqlSession& session) noexcept = 0;
};

std::unique_ptr<SqlPort> make_sqlite_port(const std::string& path, const StoreOptions& options);
std::unique_ptr<SqlPort> make_postgresql_port(const std::string& uri, const StoreOptions& options);

}  // namespace aga::server
