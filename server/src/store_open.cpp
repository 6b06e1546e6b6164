// Which store a --db value names, and the two stores: the state machine on each port.
#include "aga/server/pg_store.hpp"
#include "aga/server/sqlite_store.hpp"
#include "sql_port.hpp"

namespace aga::server {

SqliteStore::SqliteStore(const std::string& path, StoreOptions options)
    : SqlStore(make_sqlite_port(path, options), options) {}

PgStore::PgStore(const std::string& uri, StoreOptions options)
    : SqlStore(make_postgresql_port(uri, options), options) {}

bool is_postgres_uri(const std::string& db) {
    return db.rfind("postgresql://", 0) == 0 || db.rfind("postgres://", 0) == 0;
}

std::unique_ptr<Store> open_store(const std::string& db, StoreOptions options) {
    if (is_postgres_uri(db)) return std::make_unique<PgStore>(db, options);
    return std::make_unique<SqliteStore>(db, options);
}

}  // namespace aga::server
