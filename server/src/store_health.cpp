#include "store_health.hpp"

#include "aga/server/log.hpp"
#include "sql_port.hpp"

namespace aga::server {

void StoreHealth::failed(const std::string& reason) noexcept {
    try {
        std::lock_guard lock(m_mutex);
        ++m_failures;
        if (m_unsettled.load(std::memory_order_relaxed)) {
            // Within the outage, or within its settling second: the same outage, logged once.
            m_down.store(true, std::memory_order_release);
            return;
        }
        m_since_ms = now_ms();
        m_failures = 1;
        m_reason = reason;
        m_down.store(true, std::memory_order_release);
        m_unsettled.store(true, std::memory_order_release);
        log_event("store.unavailable", {{"store", m_kind}, {"reason", reason}});
    } catch (...) {
        // Logging is best effort; the outage is still recorded.
        m_down.store(true, std::memory_order_release);
        m_unsettled.store(true, std::memory_order_release);
    }
}

void StoreHealth::recovered() noexcept {
    try {
        std::lock_guard lock(m_mutex);
        if (!m_unsettled.load(std::memory_order_relaxed)) return;
        const long long now = now_ms();
        if (m_down.load(std::memory_order_relaxed)) {
            m_down.store(false, std::memory_order_release);
            m_up_since_ms = now;
            return;
        }
        if (now - m_up_since_ms < k_settle_ms) return;
        m_unsettled.store(false, std::memory_order_release);
        log_event("store.recovered",
                  {{"store", m_kind}, {"down_ms", m_up_since_ms - m_since_ms}, {"failed_calls", m_failures}});
    } catch (...) {
        m_down.store(false, std::memory_order_release);
        m_unsettled.store(false, std::memory_order_release);
    }
}

nlohmann::json StoreHealth::describe() const {
    // While the store is up (every health check of a working daemon): no lock.
    if (up()) return {{"status", "ok"}};
    std::lock_guard lock(m_mutex);
    if (!m_down.load(std::memory_order_relaxed)) return {{"status", "ok"}};
    return {{"status", "unavailable"},
            {"since", iso8601_ms(m_since_ms)},
            {"since_ms", m_since_ms},
            {"reason", m_reason},
            {"failed_calls", m_failures}};
}

namespace {

// Runs `f`, telling `health` whether the store answered. Only StoreUnavailable is an outage: a
// constraint violation or a serialisation conflict is an answer.
template <class F>
auto reported(StoreHealth& health, F&& f) -> decltype(f()) {
    try {
        if constexpr (std::is_void_v<decltype(f())>) {
            f();
            health.succeeded();
        } else {
            auto out = f();
            health.succeeded();
            return out;
        }
    } catch (const StoreUnavailable& e) {
        health.failed(e.what());
        throw;
    }
}

// Acquiring a session: a pooled connection proves nothing about the store, so success here does
// not end an outage; a connection that cannot be opened (or a SQLite file that is gone) starts one.
template <class F>
auto acquired(StoreHealth& health, F&& f) -> decltype(f()) {
    try {
        return f();
    } catch (const StoreUnavailable& e) {
        health.failed(e.what());
        throw;
    }
}

class HealthSession final : public SqlSession {
public:
    HealthSession(std::unique_ptr<SqlSession> inner, StoreHealth& health)
        : m_inner(std::move(inner)), m_health(health) {}
    SqlRows query(const std::string& sql, const std::vector<SqlParam>& params, bool binary) override {
        return reported(m_health, [&] { return m_inner->query(sql, params, binary); });
    }
    void exec(const std::string& sql) override {
        reported(m_health, [&] { m_inner->exec(sql); });
    }
    void begin(bool relaxed) override {
        reported(m_health, [&] { m_inner->begin(relaxed); });
    }
    void commit() override {
        reported(m_health, [&] { m_inner->commit(); });
    }
    void rollback() noexcept override { m_inner->rollback(); }
    SqlSession& inner() { return *m_inner; }

private:
    std::unique_ptr<SqlSession> m_inner;
    StoreHealth& m_health;
};

class HealthPort final : public SqlPort {
public:
    HealthPort(std::unique_ptr<SqlPort> inner, StoreHealth& health)
        : m_inner(std::move(inner)), m_health(health) {}
    std::string kind() const override { return m_inner->kind(); }
    const Dialect& dialect() const override { return m_inner->dialect(); }
    std::unique_ptr<SqlSession> writer() override {
        return std::make_unique<HealthSession>(acquired(m_health, [&] { return m_inner->writer(); }),
                                               m_health);
    }
    std::unique_ptr<SqlSession> reader() override {
        return std::make_unique<HealthSession>(acquired(m_health, [&] { return m_inner->reader(); }),
                                               m_health);
    }
    std::string lease_clock() const override { return m_inner->lease_clock(); }
    bool shared_by_hosts() const override { return m_inner->shared_by_hosts(); }
    // The inner port's own session: lock_migrations may look at its concrete type.
    void lock_migrations(SqlSession& s) override {
        m_inner->lock_migrations(static_cast<HealthSession&>(s).inner());
    }
    void unlock_migrations(SqlSession& s) noexcept override {
        m_inner->unlock_migrations(static_cast<HealthSession&>(s).inner());
    }

private:
    std::unique_ptr<SqlPort> m_inner;
    StoreHealth& m_health;
};

}  // namespace

std::unique_ptr<SqlPort> with_health(std::unique_ptr<SqlPort> port, StoreHealth& health) {
    return std::make_unique<HealthPort>(std::move(port), health);
}

}  // namespace aga::server
