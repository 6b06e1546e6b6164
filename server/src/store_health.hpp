#pragma once
// Whether the store answers: an outage starts at the first call that throws StoreUnavailable;
// the store is reported available again at the next call that succeeds, and the outage is over
// once calls have succeeded for k_settle_ms (a database shutting down kills its connections one
// by one, so a call may succeed between two that fail: that is the same outage). The log says
// so once at each end ("store.unavailable", "store.recovered"), not once per failed request,
// and GET /v1/health and /v1/ready report it (docs/reliability.md, "Store outages").
#include <atomic>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

namespace aga::server {

class SqlPort;

class StoreHealth {
public:
    explicit StoreHealth(std::string kind) : m_kind(std::move(kind)) {}
    void failed(const std::string& reason) noexcept;
    // The call every successful store call makes: one atomic load while the store is up.
    void succeeded() noexcept {
        if (m_unsettled.load(std::memory_order_acquire)) recovered();
    }
    nlohmann::json describe() const;
    // describe() is {"status": "ok"}.
    bool up() const noexcept { return !m_down.load(std::memory_order_acquire); }

    static constexpr long long k_settle_ms = 1000;

private:
    void recovered() noexcept;
    const std::string m_kind;
    std::atomic<bool> m_down{false};
    // Down, or up again for less than k_settle_ms: the outage not yet logged as over.
    std::atomic<bool> m_unsettled{false};
    long long m_up_since_ms = 0;
    mutable std::mutex m_mutex;
    long long m_since_ms = 0;
    long long m_failures = 0;
    std::string m_reason;
};

// `port` with every session's calls reported to `health` (which must outlive the result).
std::unique_ptr<SqlPort> with_health(std::unique_ptr<SqlPort> port, StoreHealth& health);

}  // namespace aga::server
