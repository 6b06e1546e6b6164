#pragma once
// The store's schema migrations, one list for both stores (SqliteStore, PgStore). Each step is
// numbered and applied in order, each in its own transaction together with its row in
// schema_migrations. Never edit a released step; add a new one.
//
// The two dialects differ only in type names and one index expression, which the step's SQL
// names by placeholder (Dialect::sql); a back-fill reads and writes rows through MigrationDb.
// The store's own statements name the rest of the differences the same way.

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "aga/api/job_index.hpp"

namespace aga::server {

struct Dialect {
    const char* serial_key;  // {serial_key}: an auto-numbered INTEGER PRIMARY KEY
    const char* millis;      // {millis}: milliseconds since the epoch (64 bit)
    const char* real;        // {real}: a double
    const char* blob;        // {blob}: bytes
    const char* body_key;    // {body_key}: the key the results' body filter uses (PostgreSQL: lower())
    // The store's statements (sql_store.cpp) besides the migrations':
    const char* for_update;       // {for_update}: lock the rows a SELECT reads until the commit
    const char* skip_locked;      // {skip_locked}: ... passing over rows another transaction holds
    const char* skip_locked_t;    // {skip_locked_t}: the same for the rows of table alias t only
    const char* greatest;         // {greatest}: the larger of two values
    const char* body_matches;     // {body_matches}: r.body equals $2, ASCII case ignored
    const char* name_has_prefix;  // {name_has_prefix}: r.name starts with the bytes of $7
    // `text` with each {placeholder} replaced by this dialect's spelling.
    std::string sql(const std::string& text) const;
};

// SQLite: INTEGER PRIMARY KEY AUTOINCREMENT, INTEGER, REAL, BLOB, body (its filter is COLLATE
// NOCASE); no row locks (one writer holds the whole database), max(). PostgreSQL: BIGSERIAL
// PRIMARY KEY, BIGINT, DOUBLE PRECISION, BYTEA, lower(body); FOR UPDATE [SKIP LOCKED], GREATEST().
extern const Dialect k_sqlite_dialect;
extern const Dialect k_postgresql_dialect;

// What a step needs of a connection that is inside the step's transaction.
class MigrationDb {
public:
    virtual ~MigrationDb() = default;
    virtual const Dialect& dialect() const = 0;
    // Runs statements without parameters (several, separated by ';').
    virtual void exec(const std::string& sql) = 0;
    // The job ids of every stored result.
    virtual std::vector<std::string> result_ids() = 0;
    // The job document and the result document of one result (nullopt: no longer there).
    virtual std::optional<std::pair<std::string, std::string>> result_row(const std::string& job_id) = 0;
    // Writes results.summary and the indexed columns of one result.
    virtual void write_index(const std::string& job_id, const aga::api::ResultIndex& index) = 0;
    // Writes results.outcome of one result.
    virtual void write_outcome(const std::string& job_id, const std::string& outcome) = 0;
};

struct Migration {
    int version;
    const char* description;
    std::function<void(MigrationDb&)> apply;
};

const std::vector<Migration>& migrations();

}  // namespace aga::server
