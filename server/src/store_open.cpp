// Which store a --db value names.
#include "aga/server/pg_store.hpp"
#include "aga/server/sqlite_store.hpp"

namespace aga::server {

bool is_postgres_uri(const std::string& db) {
    return db.rfind("postgresql://", 0) == 0 || db.rfind("postgres://", 0) == 0;
}

std::unique_ptr<Store> open_store(const std::string& db, StoreOptions options) {
    if (is_postgres_uri(db)) return std::make_unique<PgStore>(db, options);
    return std::make_unique<SqliteStore>(db, options);
}

}  // namespace aga::server
