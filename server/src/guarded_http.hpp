#pragma once
// An httplib::Server whose connections wait for their request, headers and body, without holding
// an HTTP thread, and whose requests are framed strictly before cpp-httplib sees them.
//
// cpp-httplib 0.11 (Debian's) gives each accepted connection a pool thread for its whole life:
// the thread reads the headers and the body, runs the handler and waits for the next keep-alive
// request. Its read timeout applies to each recv(), so a client sending one byte every few
// seconds holds a thread for ever, and eight of them (the default pool) took /v1/health down; it
// also reads a chunked body without any limit and frames requests leniently. Here one poller
// thread (epoll) receives every connection's request: the head, then the body, counted against
// `max_body_bytes` as it arrives, chunked or not, and framed per RFC 9112 section 6 (anything
// ambiguous is refused and the connection closed). A complete request is handed to the pool as
// a plain Content-Length request from memory (httplib's own process_request, so routing,
// parsing and responses are unchanged), and the connection comes back to the poller afterwards.
// A connection whose headers do not arrive within `header_s` of its first byte, or whose body
// does not arrive within `body_s` of its headers, gets 408 and is closed; an idle keep-alive
// connection is closed after `idle_s`.
#include <httplib.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace aga::server {

// Sent with every response, the poller's own refusals included. The viewer (web/) loads only
// its own scripts and style sheet, draws with plotly.js (which sets inline styles on the SVG it
// builds, and makes data: and blob: images when a plot is saved) and fetches this daemon's
// routes; nothing may frame it (clickjacking), and no response is content-sniffed.
inline const httplib::Headers& security_headers() {
    static const httplib::Headers h = {
        {"Content-Security-Policy",
         "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: "
         "blob:; "
         "connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors "
         "'none'"},
        {"X-Content-Type-Options", "nosniff"},
        {"X-Frame-Options", "DENY"},
        {"Referrer-Policy", "no-referrer"},
    };
    return h;
}

struct HttpTimeouts {
    double header_s = 10.0;                // first byte to the end of the headers
    double body_s = 60.0;                  // end of the headers to the end of the body
    double idle_s = 5.0;                   // keep-alive wait for the next request
    double read_s = 10.0;                  // any single read or write
    unsigned threads = 8;                  // requests handled at once
    std::size_t max_connections = 1000;    // open connections waiting for a request; beyond: 503
    std::size_t max_body_bytes = 1 << 20;  // one request's body (decoded, when chunked); beyond: 413
    // Bodies being received by all connections together; beyond: 503 with Retry-After.
    std::size_t body_buffer_bytes = std::size_t{64} << 20;
    // The poller's refusals are logged (http.refused) at most once per reason this often, with
    // the number since the previous line; the rest is in GET /metrics at once.
    double refusal_log_s = 10.0;
};

// Why the poller refused or dropped a connection before any handler saw its request
// (docs/reliability.md, "Refusals in the log and the metrics").
enum class Refusal : std::size_t {
    header_timeout,               // 408: the headers did not arrive within header_s
    body_timeout,                 // 408: the body did not arrive within body_s
    headers_too_large,            // 431: headers or trailers beyond 64 KB
    payload_too_large,            // 413: a declared or chunked body beyond max_body_bytes
    invalid_framing,              // 400: RFC 9112 framing refused
    unsupported_transfer_coding,  // 501: a coding other than a final chunked
    busy,                         // 503: the body budget of all connections is spent
    too_many_connections,         // 503: max_connections are open
};
inline constexpr std::size_t k_refusal_kinds = 8;
const char* refusal_name(Refusal r);

// What the callbacks of one request share. cpp-httplib hands its pre-routing handler, handler and
// logger only the Request and the Response, so serve_one makes one of these for each request, on
// its own stack, and the callbacks find it by the Request's address (request_state).
struct RequestState {
    std::chrono::steady_clock::time_point started{};
    std::string route = "unmatched";  // the route's label, for the log and the metrics
    const void* matched = nullptr;    // the route the pre-routing handler matched (the service's type)
    std::smatch params;               // its captures, over the Request's path
    bool close_after = false;         // close the connection once the response is written
};

class GuardedHttpServer : public httplib::Server {
public:
    explicit GuardedHttpServer(HttpTimeouts t);
    ~GuardedHttpServer() override;
    GuardedHttpServer(const GuardedHttpServer&) = delete;
    GuardedHttpServer& operator=(const GuardedHttpServer&) = delete;

    // After listen returns: closes waiting connections and lets running requests finish.
    void close_connections();

    // The state of a request being served (null for a Request this server is not serving).
    RequestState* request_state(const httplib::Request& req) const;

    // Called from a handler (pre-routing): close the connection once this response is written,
    // e.g. after a 413 whose body was never read.
    void close_after_response(const httplib::Request& req) const;

    // Connections waiting for a request (or the next keep-alive one), for tests and metrics.
    std::size_t waiting() const;

    // The refusals so far, indexed by Refusal.
    std::array<std::uint64_t, k_refusal_kinds> refusals() const;

    // After the bind: the listening socket's accept queue made as long as the system allows.
    // cpp-httplib's is 5 (CPPHTTPLIB_LISTEN_BACKLOG, compiled into Debian's library), so a burst of
    // a few dozen connections overflowed it and some of them were reset.
    void widen_backlog() const;

    struct Conn;

private:
    bool process_and_close_socket(socket_t sock) override;  // httplib's per-connection entry
    void poll_loop();
    void add_waiting(std::unique_ptr<Conn> c);
    void serve_one(std::unique_ptr<Conn> c);
    void wake();
    enum class Next { wait, dispatch, close };
    Next advance(Conn& c);  // the poller's framing of the received bytes
    void refuse(Conn& c, Refusal why, const std::string& reply);  // answer, stop reading, close soon
    void count_refusal(Refusal why, const std::string& remote);   // the metrics and the log
    void log_refusals(bool flush);  // the lines owed (flush: every count not logged yet)

    HttpTimeouts m_t;
    int m_epoll = -1;
    int m_wake = -1;  // eventfd
    std::atomic<bool> m_stopping{false};
    mutable std::mutex m_mutex;
    std::vector<std::unique_ptr<Conn>> m_incoming;  // guarded by m_mutex
    mutable std::mutex m_states_mutex;
    std::unordered_map<const httplib::Request*, RequestState*> m_states;  // guarded by m_states_mutex
    std::atomic<std::size_t> m_waiting{0};
    std::size_t m_buffered = 0;  // body bytes the poller holds for all connections (poller only)
    std::unique_ptr<httplib::ThreadPool> m_pool;
    std::thread m_poller;
    std::atomic<int> m_listen_fd{-1};

    std::array<std::atomic<std::uint64_t>, k_refusal_kinds> m_refused{};
    std::atomic<bool> m_refusal_owed{false};  // a count not logged yet
    std::mutex m_refusal_mutex;               // guards the three below
    std::array<std::uint64_t, k_refusal_kinds> m_refusals_logged{};
    std::array<std::chrono::steady_clock::time_point, k_refusal_kinds> m_refusal_logged_at{};
    std::array<std::string, k_refusal_kinds> m_refusal_remote{};  // the last refused client's address
};

}  // namespace aga::server
