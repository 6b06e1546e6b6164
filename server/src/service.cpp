#include <cerrno>
#include <charconv>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <utility>

#include "aga/server/log.hpp"
#include "service_impl.hpp"

namespace aga::server {

namespace {

using steady = std::chrono::steady_clock;

bool constant_time_equal(const std::string& a, const std::string& b) {
    unsigned char diff = a.size() == b.size() ? 0 : 1;
    for (std::size_t i = 0; i < a.size(); ++i)
        diff |= static_cast<unsigned char>(a[i] ^ b[i % (b.size() ? b.size() : 1)]);
    return diff == 0;
}

}  // namespace

// A connection URI may carry a password (postgresql://user:secret@host/db): logs show the
// rest of it only.
std::string redacted_db(const std::string& db) {
    if (!is_postgres_uri(db)) return db;
    const auto scheme = db.find("://") + 3;
    const auto at = db.find('@', scheme);
    const auto colon = db.find(':', scheme);
    if (at == std::string::npos || colon == std::string::npos || colon > at) return db;
    return db.substr(0, colon + 1) + "***" + db.substr(at);
}

DatabaseLock::DatabaseLock(const std::string& db_path) {
    if (is_postgres_uri(db_path)) return;
    // A constructor that throws runs no destructor: close what is open first.
    const auto refuse = [this](const std::string& what) {
        if (m_fd >= 0) ::close(m_fd);
        if (m_db_fd >= 0) ::close(m_db_fd);
        m_fd = m_db_fd = -1;
        throw std::runtime_error(what);
    };
    const auto fail = [&](const std::string& what) { refuse(what + ": " + std::strerror(errno)); };
    // The file's identity is its inode: flock(2) on it holds against every name of the file.
    // SQLite locks with fcntl(2) byte ranges, which flock locks do not touch (Linux), and an empty
    // file is a new database to it. This descriptor stays open until after the store is closed:
    // closing a descriptor of the file would drop SQLite's own fcntl locks.
    m_db_fd = ::open(db_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (m_db_fd < 0) fail("cannot open " + db_path);
    char* resolved = ::realpath(db_path.c_str(), nullptr);
    if (!resolved) fail("cannot resolve " + db_path);
    const std::string real(resolved);
    std::free(resolved);
    const std::string named = real == db_path ? real : real + " (named " + db_path + ")";
    const std::string lock_path = real + ".lock";
    m_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (m_fd < 0) fail("cannot open " + lock_path);
    if (::flock(m_fd, LOCK_EX | LOCK_NB) != 0)
        refuse("another agad is using " + named + " (" + lock_path + " is locked)");
    if (::flock(m_db_fd, LOCK_EX | LOCK_NB) != 0)
        refuse("another agad is using " + named +
               " (the database file is locked: it is open under another name, a hard link or another mount)");
}

Service::Impl::Impl(ServerConfig c)
    : config(std::move(c)),
      lock(config.db_path),
      store_owner(open_store(config.db_path, {.readers = std::max(1, config.store_pool),
                                              .host_id = config.host_id,
                                              .lease_ms = config.lease_ms})),
      store(*store_owner),
      workers(store, config, metrics),
      viewer(config.web_root, config.examples_dir),
      http(HttpTimeouts{.header_s = config.header_timeout_s,
                        .body_s = config.body_timeout_s,
                        .idle_s = config.idle_timeout_s,
                        .read_s = config.read_timeout_s,
                        .threads = config.http_threads,
                        .max_body_bytes = config.max_body_bytes,
                        // Room for two bodies of the largest size, and for many small ones.
                        .body_buffer_bytes = std::max(std::size_t{64} << 20, 2 * config.max_body_bytes)}) {
    if (config.executor == "slurm") slurm = std::make_unique<SlurmExecutor>(store, config);
    const auto [requeued, failed] = store.recover(config.max_attempts);
    log_event("store.opened", {{"db", redacted_db(config.db_path)},
                               {"store", store.kind()},
                               {"host_id", config.host_id},
                               {"schema_version", store.schema_version()},
                               {"recovered_requeued", requeued},
                               {"recovered_failed", failed}});
    add_routes();
    configure_http();
}

// The literal text a regular expression (ECMAScript) begins with: its characters up to the first
// special one, without the last if a quantifier follows it; nothing when the pattern has an
// alternative, which need not begin the same way.
std::string literal_prefix(const std::string& pattern) {
    if (pattern.find('|') != std::string::npos) return {};
    const auto end = pattern.find_first_of("\\^$.*+?()[]{}");
    if (end == std::string::npos) return pattern;
    const bool quantified = std::string_view("*+?{").find(pattern[end]) != std::string_view::npos;
    return pattern.substr(0, quantified && end > 0 ? end - 1 : end);
}

void Service::Impl::route(const std::string& method, const std::string& pattern, const std::string& label,
                          Handler h) {
    routes.push_back({method, std::regex(pattern), label, std::move(h), literal_prefix(pattern)});
}

// One table, in this order (a path's Allow header lists the methods in it).
void Service::Impl::add_routes() {
    add_job_routes();
    add_results_route();
    add_viewer_routes();
    add_info_routes();
    add_study_routes();
    add_metrics_route();
}

const Service::Impl::Route* Service::Impl::match(const httplib::Request& req, httplib::Response& res,
                                                 std::smatch& m) {
    std::string allowed;
    // Matching every route's regex in turn took a sixth of a health check (callgrind): the
    // prefix is compared first.
    for (const auto& r : routes) {
        if (req.path.compare(0, r.prefix.size(), r.prefix) != 0) continue;
        if (!std::regex_match(req.path, m, r.pattern)) continue;
        if (r.method == req.method || (r.method == "GET" && req.method == "HEAD")) {
            if (RequestState* s = http.request_state(req)) s->route = r.label;
            return &r;
        }
        if (allowed.find(r.method) == std::string::npos) allowed += (allowed.empty() ? "" : ", ") + r.method;
    }
    if (!allowed.empty()) {
        res.set_header("Allow", allowed);
        send_error(res, {405, "method_not_allowed",
                         req.method + " is not allowed on " + req.path + "; allowed: " + allowed,
                         std::nullopt, std::nullopt});
    } else {
        send_error(res,
                   {404, "not_found", "no route " + req.method + " " + req.path, std::nullopt, std::nullopt});
    }
    return nullptr;
}

void Service::Impl::dispatch(const httplib::Request& req, httplib::Response& res) {
    // The route the pre-routing handler matched for this request: each request is matched once.
    RequestState* s = http.request_state(req);
    std::smatch m;
    const Route* r = nullptr;
    if (s) {
        m = std::move(s->params);
        r = static_cast<const Route*>(std::exchange(s->matched, nullptr));
    }
    if (!r && !(r = match(req, res, m))) return;
    try {
        r->handler(req, res, m);
    } catch (...) {
        res.headers.clear();
        send_error(res, error_for(std::current_exception()));
    }
}

std::optional<HttpError> Service::Impl::check_token(const httplib::Request& req) const {
    const std::string auth = req.get_header_value("Authorization");
    if (auth.empty())
        return HttpError{401, "unauthorized", "this daemon needs 'Authorization: Bearer TOKEN'", std::nullopt,
                         std::nullopt};
    if (!constant_time_equal(auth, "Bearer " + *config.token))
        return HttpError{401, "unauthorized", "wrong token", std::nullopt, std::nullopt};
    return std::nullopt;
}

void Service::Impl::configure_http() {
    http.set_payload_max_length(config.max_body_bytes);
    // Without TCP_NODELAY, small JSON replies wait for the peer's delayed ACK (~40 ms per
    // request on Linux); longer keep-alive spares clients a reconnect every 5 requests.
    http.set_tcp_nodelay(true);
    http.set_keep_alive_max_count(1000);
    http.set_keep_alive_timeout(static_cast<time_t>(std::ceil(config.idle_timeout_s)));
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
        RequestState* state = http.request_state(req);
        if (state) state->started = steady::now();
        if (config.token && req.path != "/v1/health" && req.path != "/v1/ready" &&
            !((req.method == "GET" || req.method == "HEAD") && is_public_viewer_path(req.path))) {
            if (auto e = check_token(req)) {
                send_error(res, *e);
                if (has_body(req)) http.close_after_response(req);
                return httplib::Server::HandlerResponse::Handled;
            }
        }
        // Route before cpp-httplib reads the body, so an unknown route or a wrong method is
        // answered without receiving what came with it.
        std::smatch m;
        const Route* r = match(req, res, m);
        if (!r) {
            if (has_body(req)) http.close_after_response(req);
            return httplib::Server::HandlerResponse::Handled;
        }
        // A declared body beyond the limit gets its 413 now: cpp-httplib would first read
        // (and discard) all of it, or wait for the read timeout when it never comes.
        if (const std::string cl = req.get_header_value("Content-Length"); !cl.empty()) {
            std::uint64_t n = 0;
            const auto [p, ec] = std::from_chars(cl.data(), cl.data() + cl.size(), n);
            if (ec != std::errc() || p != cl.data() + cl.size() || n > config.max_body_bytes) {
                send_error(
                    res, ec != std::errc() || p != cl.data() + cl.size()
                             ? HttpError{400, "invalid_header", "Content-Length is not a number",
                                         "Content-Length", std::nullopt}
                             : HttpError{413, "payload_too_large",
                                         "the request body (" + cl + " bytes) is larger than the limit of " +
                                             std::to_string(config.max_body_bytes) +
                                             " bytes (agad --max-body-bytes)",
                                         std::nullopt, std::nullopt});
                res.set_header("Connection", "close");
                http.close_after_response(req);
                return httplib::Server::HandlerResponse::Handled;
            }
        }
        if (state) {
            state->matched = r;
            state->params = std::move(m);
        }
        return httplib::Server::HandlerResponse::Unhandled;
    });
    const auto handler = [this](const httplib::Request& req, httplib::Response& res) { dispatch(req, res); };
    http.Get(".*", handler);

    http.Post(".*", handler);
    http.Put(".*", handler);
    http.Patch(".*", handler);
    http.Delete(".*", handler);
    http.Options(".*", handler);
    // Errors cpp-httplib answers itself (413, 400 for an unparsable request, ...) get the
    // error document too; responses that already carry one are left alone.
    http.set_error_handler(
        httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
            if (res.body.empty()) {
                const int status = res.status;
                const std::string message = status == 413 ? "the request body is larger than the limit"
                                                          : std::string("the request was rejected (") +
                                                                status_reason_code(status) + ")";
                send_json(res, status, error_document(status_reason_code(status), message));
            }
            return httplib::Server::HandlerResponse::Handled;
        }));
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
        res.headers.clear();
        send_error(res, error_for(ep));
    });
    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
        const RequestState* state = http.request_state(req);
        const double seconds = !state || state->started == steady::time_point{}
                                   ? 0.0
                                   : std::chrono::duration<double>(steady::now() - state->started).count();
        const std::string route = state ? state->route : "unmatched";
        metrics.record_request(req.method, route, res.status, seconds);
        log_event("http.request", {{"method", req.method},
                                   {"path", req.path},
                                   {"route", route},
                                   {"status", res.status},
                                   {"duration_ms", seconds * 1e3},
                                   {"bytes", res.body.size()},
                                   {"remote", req.remote_addr}});
    });
}

Service::Service(ServerConfig config) : m_impl(std::make_unique<Impl>(std::move(config))) {}
Service::~Service() = default;

int Service::bind() {
    auto& impl = *m_impl;
    if (impl.config.port == 0)
        impl.port = impl.http.bind_to_any_port(impl.config.host);
    else
        impl.port = impl.http.bind_to_port(impl.config.host, impl.config.port) ? impl.config.port : -1;
    if (impl.port <= 0)
        throw std::runtime_error("cannot listen on " + impl.config.host + ":" +
                                 std::to_string(impl.config.port));
    impl.http.widen_backlog();
    return impl.port;
}

bool Service::run() {
    auto& impl = *m_impl;
    impl.workers.start();
    if (impl.slurm) impl.slurm->start();
    if (!impl.stop_requested) impl.http.listen_after_bind();
    impl.http.close_connections();
    impl.finished = true;
    log_event("shutdown.http_stopped", {{"running_jobs", impl.workers.running()}});
    // The arrays run on without agad (their elements need only the store); only handing over
    // new ones stops.
    if (impl.slurm) impl.slurm->stop();
    const bool clean = impl.workers.shutdown(impl.config.shutdown_grace_s);
    log_event("shutdown.workers_stopped", {{"clean", clean}});
    return clean;
}

void Service::stop() {
    auto& impl = *m_impl;
    impl.stop_requested = true;
    // httplib's stop() is a no-op until listening has begun, so a signal that arrives during
    // start-up waits for that moment.
    while (!impl.finished && !impl.http.is_running())
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    impl.http.stop();
}

}  // namespace aga::server
