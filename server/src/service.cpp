#include "aga/server/service.hpp"

#include <fcntl.h>
#include <httplib.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <regex>
#include <set>
#include <thread>

#include "aga/api/defer_builds.hpp"
#include "aga/api/job.hpp"
#include "aga/api/schema.hpp"
#include "aga/server/log.hpp"
#include "aga/server/metrics.hpp"
#include "aga/server/store.hpp"
#include "aga/server/trajectory_codec.hpp"
#include "aga/server/viewer.hpp"
#include "aga/server/worker_pool.hpp"
#include "aga/version.hpp"
#include "guarded_http.hpp"

namespace aga::server {

using json = nlohmann::json;

json error_document(const std::string& code, const std::string& message,
                    const std::optional<std::string>& field) {
    json e = {{"code", code}, {"message", message}};
    if (field && !field->empty()) e["field"] = *field;
    return {{"error", e}};
}

HttpError error_for(std::exception_ptr ep) {
    try {
        if (ep) std::rethrow_exception(ep);
        return {500, "internal_error", "internal error", std::nullopt, std::nullopt};
    } catch (const HttpError& e) {
        return e;
    } catch (const aga::api::ValidationError& e) {
        return {400, "invalid_job", e.what(), e.field(), std::nullopt};
    } catch (const std::exception& e) {
        log_event("http.internal_error", {{"message", e.what()}});
    } catch (...) {
        log_event("http.internal_error", {{"message", "non-standard exception"}});
    }
    return {500, "internal_error", "internal error; see the daemon's log", std::nullopt, std::nullopt};
}

std::optional<std::string> find_non_finite(const json& value, const std::string& path) {
    // Depth-first with an explicit stack of (container, position); the path is spelt out from
    // the stack only when a non-finite number is found.
    struct Frame {
        const json* node;
        json::const_iterator it;
        std::size_t index;
    };
    auto bad = [](const json& v) { return v.is_number_float() && !std::isfinite(v.get<double>()); };
    if (bad(value)) return path;
    if (!value.is_structured()) return std::nullopt;
    std::vector<Frame> stack{{&value, value.cbegin(), 0}};
    while (!stack.empty()) {
        Frame& f = stack.back();
        if (f.it == f.node->cend()) {
            stack.pop_back();
            if (!stack.empty()) {
                ++stack.back().it;
                ++stack.back().index;
            }
            continue;
        }
        const json& child = *f.it;
        if (bad(child)) {
            std::string p = path;
            for (const Frame& g : stack) {
                if (g.node->is_object())
                    p += (p.empty() ? "" : ".") + g.it.key();
                else
                    p += "[" + std::to_string(g.index) + "]";
            }
            return p;
        }
        if (child.is_structured() && !child.empty()) {
            stack.push_back({&child, child.cbegin(), 0});
            continue;
        }
        ++f.it;
        ++f.index;
    }
    return std::nullopt;
}

std::size_t json_nesting_depth(std::string_view text, std::size_t limit) {
    std::size_t depth = 0, deepest = 0;
    bool in_string = false, escaped = false;
    for (const char c : text) {
        if (in_string) {
            if (escaped)
                escaped = false;
            else if (c == '\\')
                escaped = true;
            else if (c == '"')
                in_string = false;
            continue;
        }
        if (c == '"')
            in_string = true;
        else if (c == '[' || c == '{') {
            deepest = std::max(deepest, ++depth);
            if (deepest > limit) return deepest;
        } else if ((c == ']' || c == '}') && depth > 0)
            --depth;
    }
    return deepest;
}

namespace {

// A request that came with a body the handler did not read (answered before routing).
bool has_body(const httplib::Request& req) {
    const std::string cl = req.get_header_value("Content-Length");
    return (!cl.empty() && cl != "0") || req.has_header("Transfer-Encoding");
}

using steady = std::chrono::steady_clock;
using Params = std::smatch;

// Per-request state for the logger, which cpp-httplib calls on the thread that handled the
// request after the response is written.
thread_local steady::time_point t_started{};
thread_local std::string t_route;

const std::vector<std::string> k_statuses = {"queued", "running", "succeeded", "failed", "cancelled"};

void send_json(httplib::Response& res, int status, const json& body) {
    res.status = status;
    res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, const HttpError& e) {
    if (e.retry_after_s) res.set_header("Retry-After", std::to_string(*e.retry_after_s));
    if (e.status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"agad\"");
    send_json(res, e.status, error_document(e.code, e.message, e.field));
}

// /v1/results cursors: "r" and the last row's submission order in hex. Opaque to clients (the
// form may change); only a cursor this daemon wrote is accepted.
std::string make_cursor(long long seq) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "r%llx", static_cast<unsigned long long>(seq));
    return buf;
}

long long parse_cursor(const std::string& c) {
    const bool ok = c.size() >= 2 && c.size() <= 17 && c[0] == 'r' &&
                    c.find_first_not_of("0123456789abcdef", 1) == std::string::npos;
    if (!ok)
        throw HttpError{400, "invalid_parameter",
                        "'cursor' is not a cursor from a previous page's next_cursor", "cursor",
                        std::nullopt};
    return static_cast<long long>(std::stoull(c.substr(1), nullptr, 16) & 0x7fffffffffffffffULL);
}

// inputs=initial_state.velocity_mps,vehicle.mass_kg: dotted spec paths (array items by index).
std::vector<std::vector<std::string>> parse_inputs(const std::optional<std::string>& text) {
    std::vector<std::vector<std::string>> out;
    if (!text) return out;
    static const std::regex path(R"([A-Za-z0-9_]{1,64}(\.[A-Za-z0-9_]{1,64}){0,15})");
    std::size_t start = 0;
    while (start <= text->size()) {
        const std::size_t end = std::min(text->find(',', start), text->size());
        const std::string item = text->substr(start, end - start);
        if (!std::regex_match(item, path) || out.size() >= 32)
            throw HttpError{400, "invalid_parameter",
                            "'inputs' must be at most 32 comma-separated dotted spec paths (letters, digits, "
                            "'_'), e.g. initial_state.velocity_mps; got '" +
                                item + "'",
                            "inputs", std::nullopt};
        std::vector<std::string> parts;
        std::size_t s = 0;
        while (true) {
            const std::size_t dot = item.find('.', s);
            parts.push_back(item.substr(s, dot == std::string::npos ? std::string::npos : dot - s));
            if (dot == std::string::npos) break;
            s = dot + 1;
        }
        out.push_back(std::move(parts));
        start = end + 1;
    }
    return out;
}

json optional_time(const std::optional<long long>& ms) { return ms ? json(iso8601_ms(*ms)) : json(nullptr); }

json job_document(const JobRecord& r) {
    json d = {{"id", r.id},
              {"type", r.type},
              {"name", r.name ? json(*r.name) : json(nullptr)},
              {"status", r.status},
              {"progress", r.progress},
              {"created_at", iso8601_ms(r.created_at_ms)},
              {"started_at", optional_time(r.started_at_ms)},
              {"finished_at", optional_time(r.finished_at_ms)},
              {"attempts", r.attempts}};
    d["error"] = r.error_code ? json{{"code", *r.error_code}, {"message", r.error_message.value_or("")}}
                              : json(nullptr);
    return d;
}

std::optional<std::string> param(const httplib::Request& req, const char* key) {
    if (!req.has_param(key)) return std::nullopt;
    return req.get_param_value(key);
}

int limit_param(const httplib::Request& req, int max) {
    const auto v = param(req, "limit");
    if (!v) return std::min(100, max);
    try {
        std::size_t used = 0;
        const long n = std::stol(*v, &used);
        if (used == v->size() && n >= 1 && n <= max) return static_cast<int>(n);
    } catch (const std::exception&) {
    }
    throw HttpError{400, "invalid_parameter",
                    "'limit' must be an integer in [1, " + std::to_string(max) + "]", "limit", std::nullopt};
}

bool constant_time_equal(const std::string& a, const std::string& b) {
    unsigned char diff = a.size() == b.size() ? 0 : 1;
    for (std::size_t i = 0; i < a.size(); ++i)
        diff |= static_cast<unsigned char>(a[i] ^ b[i % (b.size() ? b.size() : 1)]);
    return diff == 0;
}

std::string hex_hash(const std::string& text) {
    // FNV-1a, 64 bit: only tells an idempotent retry from a different request under a reused key.
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : text) {
        h ^= c;
        h *= 1099511628211ull;
    }
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

const char* status_reason_code(int status) {
    switch (status) {
        case 400:
            return "bad_request";
        case 401:
            return "unauthorized";
        case 404:
            return "not_found";
        case 405:
            return "method_not_allowed";
        case 408:
            return "request_timeout";
        case 413:
            return "payload_too_large";
        case 414:
            return "uri_too_long";
        case 416:
            return "range_not_satisfiable";
        default:
            return status >= 500 ? "internal_error" : "error";
    }
}

// Prometheus label values escape backslash, quote and newline.
std::string label_escape(const std::string& v) {
    std::string out;
    for (char ch : v) {
        if (ch == '\\' || ch == '"') out += '\\';
        if (ch == '\n') {
            out += "\\n";
            continue;
        }
        out += ch;
    }
    return out;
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

// An exclusive lock on DB.lock for the daemon's lifetime: a second agad on the same database
// would take the first one's running jobs for crashed ones and run them again. The kernel
// drops the lock when the process dies, kill -9 included, so a restart is never blocked.
class DatabaseLock {
public:
    // A PostgreSQL store is shared by design (leases keep hosts apart): no lock file then.
    explicit DatabaseLock(const std::string& db_path) : m_path(db_path + ".lock") {
        if (is_postgres_uri(db_path)) return;
        m_fd = ::open(m_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (m_fd < 0) throw std::runtime_error("cannot open " + m_path + ": " + std::strerror(errno));
        if (::flock(m_fd, LOCK_EX | LOCK_NB) != 0) {
            ::close(m_fd);
            throw std::runtime_error("another agad is using " + db_path + " (" + m_path + " is locked)");
        }
    }
    ~DatabaseLock() {
        if (m_fd >= 0) ::close(m_fd);
    }
    DatabaseLock(const DatabaseLock&) = delete;
    DatabaseLock& operator=(const DatabaseLock&) = delete;

private:
    std::string m_path;
    int m_fd = -1;
};

struct Service::Impl {
    struct Route {
        std::string method;
        std::regex pattern;
        std::string label;
        std::function<void(const httplib::Request&, httplib::Response&, const Params&)> handler;
    };

    ServerConfig config;
    DatabaseLock lock;
    std::unique_ptr<Store> store_owner;
    Store& store;
    Metrics metrics;
    WorkerPool workers;
    Viewer viewer;           // issue 16
    GuardedHttpServer http;  // headers wait in a poller, not in an HTTP thread
    std::vector<Route> routes;
    int port = -1;
    std::atomic<bool> stop_requested{false};
    std::atomic<bool> finished{false};

    explicit Impl(ServerConfig c)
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
                            .threads = config.http_threads}) {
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

    void route(const std::string& method, const std::string& pattern, const std::string& label,
               std::function<void(const httplib::Request&, httplib::Response&, const Params&)> h) {
        routes.push_back({method, std::regex(pattern), label, std::move(h)});
    }

    JobRecord require_job(const std::string& id) {
        auto rec = store.get(id);
        if (!rec)
            throw HttpError{404, "not_found", "no job with id '" + id + "'", std::nullopt, std::nullopt};
        return *rec;
    }

    // The result and the trajectory exist only for a job that succeeded.
    void require_succeeded(const JobRecord& rec) {
        if (rec.status == "succeeded") return;
        if (rec.status == "failed")
            throw HttpError{409, "job_failed", "job " + rec.id + " failed: " + rec.error_message.value_or(""),
                            std::nullopt, std::nullopt};
        if (rec.status == "cancelled")
            throw HttpError{409, "job_cancelled", "job " + rec.id + " was cancelled", std::nullopt,
                            std::nullopt};
        throw HttpError{409, "not_finished",
                        "job " + rec.id + " is " + rec.status + "; poll GET /v1/jobs/" + rec.id, std::nullopt,
                        std::nullopt};
    }

    // A job's status with `progress_detail` (docs/api.md): what a running job reported on this
    // host (generation, evaluations, ...) with elapsed_s and eta_s; for a job of cases (sweep,
    // corridor) its cases counted in the store, so any host answers; null otherwise.
    json status_document(const JobRecord& r) {
        json d = job_document(r);
        d["progress_detail"] = nullptr;
        if (r.status != "running") return d;
        json detail = workers.progress_detail(r.id);
        const aga::api::JobType* type = aga::api::find_job_type(r.type);
        if (detail.is_null() && type && type->tasks) {
            const auto tasks = store.tasks(r.id, false);
            std::size_t done = 0, failed = 0;
            for (const auto& t : tasks) {
                done += t.status == "succeeded" || t.status == "failed";
                failed += t.status == "failed";
            }
            detail = {{"cases_done", done}, {"cases_failed", failed}, {"cases", tasks.size()}};
            if (r.started_at_ms) {
                const long long now = std::chrono::duration_cast<std::chrono::milliseconds>(
                                          std::chrono::system_clock::now().time_since_epoch())
                                          .count();
                const double elapsed = std::max(0.0, static_cast<double>(now - *r.started_at_ms) / 1000.0);
                const double f =
                    tasks.empty() ? 0.0 : static_cast<double>(done) / static_cast<double>(tasks.size());
                detail["elapsed_s"] = elapsed;
                detail["eta_s"] = f >= 0.01 ? json(elapsed * (1.0 - f) / f) : json(nullptr);
            }
        }
        d["progress_detail"] = std::move(detail);
        return d;
    }

    void add_routes() {
        const std::string id = "([0-9a-f]{32})";
        route("POST", "/v1/jobs", "/v1/jobs", [this](auto& req, auto& res, auto&) { submit(req, res); });
        route("GET", "/v1/jobs", "/v1/jobs", [this](auto& req, auto& res, auto&) {
            JobFilter f;
            f.status = param(req, "status");
            if (f.status && std::find(k_statuses.begin(), k_statuses.end(), *f.status) == k_statuses.end())
                throw HttpError{400, "invalid_parameter",
                                "'status' must be one of queued, running, succeeded, failed, cancelled",
                                "status", std::nullopt};
            f.type = param(req, "type");
            f.limit = limit_param(req, 1000);
            json jobs = json::array();
            for (const auto& r : store.list(f)) jobs.push_back(status_document(r));
            send_json(res, 200, {{"jobs", jobs}});
        });
        route("GET", "/v1/jobs/" + id, "/v1/jobs/{id}",
              [this](auto&, auto& res, auto& m) { send_json(res, 200, status_document(require_job(m[1]))); });
        route("DELETE", "/v1/jobs/" + id, "/v1/jobs/{id}",
              [this](auto& req, auto& res, auto& m) { remove(req, res, m[1]); });
        route("GET", "/v1/jobs/" + id + "/result", "/v1/jobs/{id}/result", [this](auto&, auto& res, auto& m) {
            const JobRecord rec = require_job(m[1]);
            require_succeeded(rec);
            auto doc = store.result_document(rec.id);
            if (!doc)
                throw HttpError{404, "not_found", "job " + rec.id + " has no result", std::nullopt,
                                std::nullopt};
            res.status = 200;
            // The stored text is served as it is: no parse and re-dump of large documents.
            res.set_content(std::move(*doc), "application/json");
        });
        route("GET", "/v1/jobs/" + id + "/trajectory", "/v1/jobs/{id}/trajectory",
              [this](auto& req, auto& res, auto& m) { trajectory(req, res, m[1]); });
        route("GET", "/v1/jobs/" + id + "/runs", "/v1/jobs/{id}/runs", [this](auto&, auto& res, auto& m) {
            const JobRecord rec = require_job(m[1]);
            send_json(res, 200, {{"id", rec.id}, {"runs", store.runs(rec.id)}});
        });
        // An id of the wrong shape is an unknown id, not an unknown route.
        for (const char* suffix : {"", "/result", "/trajectory", "/runs"}) {
            const std::string p = std::string("/v1/jobs/[^/]+") + suffix;
            for (const char* method : {"GET", "DELETE"}) {
                if (std::string(method) == "DELETE" && *suffix) continue;
                route(method, p, std::string("/v1/jobs/{id}") + suffix, [](auto&, auto&, auto&) {
                    throw HttpError{404, "not_found", "no job with that id (ids are 32 hex digits)",
                                    std::nullopt, std::nullopt};
                });
            }
        }
        route("GET", "/v1/results", "/v1/results", [this](auto& req, auto& res, auto&) {
            // A misspelt filter must not silently widen the answer (issue 16).
            static const std::set<std::string> known = {
                "type", "body", "name", "name_prefix", "exit_reason", "outcome", "limit", "cursor", "inputs"};
            for (const auto& [key, value] : req.params)
                if (!known.count(key))
                    throw HttpError{400, "invalid_parameter",
                                    "unknown query parameter '" + key +
                                        "'; /v1/results takes type, body, name, name_prefix, exit_reason, "
                                        "outcome, limit, cursor, inputs",
                                    key, std::nullopt};
            ResultFilter f;
            f.type = param(req, "type");
            f.body = param(req, "body");
            f.name = param(req, "name");
            f.name_prefix = param(req, "name_prefix");
            f.exit_reason = param(req, "exit_reason");
            f.outcome = param(req, "outcome");
            f.limit = limit_param(req, 1000);
            if (const auto c = param(req, "cursor")) f.before_seq = parse_cursor(*c);
            const std::vector<std::vector<std::string>> inputs = parse_inputs(param(req, "inputs"));
            json out = json::array();
            const auto rows = store.results(f);
            for (const auto& r : rows) {
                json row = {{"id", r.job_id},
                            {"type", r.type},
                            {"name", r.name ? json(*r.name) : json(nullptr)},
                            {"body", r.body ? json(*r.body) : json(nullptr)},
                            {"finished_at", iso8601_ms(r.finished_at_ms)}};
                for (auto it = r.columns.begin(); it != r.columns.end(); ++it) row[it.key()] = it.value();
                row["outcome"] = r.outcome ? json(*r.outcome) : json(nullptr);
                row["summary"] = r.summary;
                if (!inputs.empty()) {
                    // The spec values a pipeline varied, from the job as it was validated.
                    json in = json::object();
                    const auto rec = store.get(r.job_id);
                    for (const auto& path : inputs) {
                        const json* v = rec && rec->job.contains("spec") ? &rec->job["spec"] : nullptr;
                        for (const auto& part : path) {
                            if (!v) break;
                            if (v->is_object() && v->contains(part)) {
                                v = &(*v)[part];
                            } else if (v->is_array() && !part.empty() &&
                                       part.find_first_not_of("0123456789") == std::string::npos &&
                                       part.size() < 7 && std::stoul(part) < v->size()) {
                                v = &(*v)[std::stoul(part)];
                            } else {
                                v = nullptr;
                            }
                        }
                        std::string key;
                        for (const auto& part : path) key += (key.empty() ? "" : ".") + part;
                        in[key] = v ? *v : json(nullptr);
                    }
                    row["inputs"] = std::move(in);
                }
                out.push_back(std::move(row));
            }
            // A full page has a next one (perhaps empty); the cursor is opaque to clients.
            json next = rows.size() == static_cast<std::size_t>(f.limit) && !rows.empty()
                            ? json(make_cursor(rows.back().seq))
                            : json(nullptr);
            send_json(res, 200, {{"results", out}, {"next_cursor", next}});
        });
        add_viewer_routes();
        route("GET", "/v1/health", "/v1/health", [this](auto&, auto& res, auto&) {
            // auth_required: the viewer asks for the token before its first /v1 request.
            send_json(res, 200,
                      {{"status", "ok"},
                       {"version", aga::version_string},
                       {"auth_required", config.token.has_value()}});
        });
        route("GET", "/v1/version", "/v1/version", [this](auto&, auto& res, auto&) {
            send_json(res, 200,
                      {{"version", aga::version_string},
                       {"api", "v1"},
                       {"schema_version", store.schema_version()},
                       {"store", store.kind()},
                       {"host_id", config.host_id},
                       {"lease_ms", config.lease_ms},
                       {"job_types", aga::api::job_type_names()},
                       {"kernels", config.kernels_path ? json(*config.kernels_path) : json(nullptr)},
                       {"limits",
                        {{"max_body_bytes", config.max_body_bytes},
                         {"max_queue", config.max_queue},
                         {"max_trajectory_points", config.max_trajectory_points},
                         {"max_attempts", config.max_attempts},
                         {"max_sweep_cases", config.limits.max_sweep_cases},
                         {"max_json_depth", config.max_json_depth},
                         {"max_job_seconds", config.max_job_seconds}}},
                       {"files", config.files.describe()},
                       {"job_limits", config.limits.describe()}});
        });
        add_study_routes();
        route("GET", "/metrics", "/metrics", [this](auto&, auto& res, auto&) {
            res.status = 200;
            res.set_content(metrics.render(store.counts_by_type_and_status(), store.count_status("queued"),
                                           workers.running(), workers.size()) +
                                host_metrics(),
                            "text/plain; version=0.0.4");
        });
    }

    // --- viewer (issue 16): the page at / and /jobs/{id}, its assets, the examples list. The page
    // and its assets are public (they hold no data; with --token the page asks for the token and
    // sends it as a bearer header); /v1/examples is behind the token like the rest of /v1.
    static bool is_public_viewer_path(const std::string& path) {
        return path == "/" || path == "/index.html" || path.rfind("/jobs/", 0) == 0 ||
               path.rfind("/assets/", 0) == 0;
    }

    void add_viewer_routes() {
        const auto page = [this](auto&, auto& res, auto&) {
            auto f = viewer.page();
            if (!f)
                throw HttpError{404, "not_found", "the viewer's index.html is missing", std::nullopt,
                                std::nullopt};
            res.status = 200;
            res.set_header("Cache-Control", "no-cache");
            res.set_content(std::move(f->body), f->content_type);
        };
        route("GET", "/", "/", page);
        route("GET", "/index\\.html", "/", page);
        route("GET", "/jobs/[^/]+", "/jobs/{id}", page);
        route("GET", "/assets/(.+)", "/assets/{file}", [this](auto&, auto& res, auto& m) {
            auto f = viewer.asset(m[1]);
            if (!f)
                throw HttpError{404, "not_found", "no viewer asset '" + std::string(m[1]) + "'", std::nullopt,
                                std::nullopt};
            res.status = 200;
            res.set_content(std::move(f->body), f->content_type);
        });
        route("GET", "/v1/examples", "/v1/examples", [this](auto&, auto& res, auto&) {
            send_json(res, 200, {{"examples", viewer.examples()}});
        });
        route("GET", "/v1/examples/([A-Za-z0-9_.-]+)", "/v1/examples/{name}",
              [this](auto&, auto& res, auto& m) {
                  auto text = viewer.example(m[1]);
                  if (!text)
                      throw HttpError{404, "not_found",
                                      "no example '" + std::string(m[1]) + "' (GET /v1/examples lists them)",
                                      std::nullopt, std::nullopt};
                  res.status = 200;
                  res.set_content(std::move(*text), "application/json");
              });
        // JSON Schema 2020-12 of each job type, generated from the validating readers
        // (aga/api/schema.hpp); behind the token like the rest of /v1.
        route("GET", "/v1/schemas", "/v1/schemas",
              [](auto&, auto& res, auto&) { send_json(res, 200, aga::api::job_schema_index()); });
        route("GET", "/v1/schemas/([A-Za-z0-9_-]{1,64})", "/v1/schemas/{type}",
              [](auto&, auto& res, auto& m) {
                  const aga::api::json* s = aga::api::job_schema(m[1]);
                  if (!s)
                      throw HttpError{404, "not_found",
                                      "no job type '" + std::string(m[1]) + "' (GET /v1/schemas lists them)",
                                      std::nullopt, std::nullopt};
                  res.status = 200;
                  res.set_content(s->dump(), "application/schema+json");
              });
    }
    // --- end viewer

    // Which host and store this is, and the runs of every host sharing the store (running now,
    // and finished by outcome), so one scrape of any host shows the whole cluster's split.
    std::string host_metrics() {
        std::string out;
        out += "# HELP aga_host_info This agad's host id and store kind.\n# TYPE aga_host_info gauge\n";
        out += "aga_host_info{host_id=\"" + label_escape(config.host_id) + "\",store=\"" + store.kind() +
               "\"} 1\n";
        out +=
            "# HELP aga_host_runs Runs by host: running now, and finished by outcome.\n# TYPE aga_host_runs "
            "gauge\n";
        const json hosts = store.counts_by_host();
        for (auto h = hosts.begin(); h != hosts.end(); ++h)
            for (auto o = h.value().begin(); o != h.value().end(); ++o)
                out += "aga_host_runs{host_id=\"" + label_escape(h.key()) + "\",outcome=\"" +
                       label_escape(o.key()) + "\"} " + std::to_string(o.value().get<long long>()) + "\n";
        return out;
    }

    // References to other jobs in a posted job (a drag-tracking reference by optimize job id)
    // are resolved by its job type (aga/api/job_index.hpp) from the jobs in this store.
    void resolve_references(json& body) {
        aga::api::resolve_job_references(
            body, [this](const std::string& id) -> std::optional<aga::api::ReferencedJob> {
                const auto rec = store.get(id);
                if (!rec) return std::nullopt;
                aga::api::ReferencedJob ref{rec->type, rec->status, std::nullopt};
                if (rec->status == "succeeded")
                    if (const auto doc = store.result_document(id)) ref.result = json::parse(*doc);
                return ref;
            });
    }

    // Validation in the HTTP thread builds no aerodynamic model (issue 13: a large waverider mesh
    // took 56 s to its 202). When a build was deferred, the normalised spec holds placeholders, so
    // the job is stored as posted and the worker validates it, building the model, before it runs
    // (a problem found only then fails the job as invalid_job). A type that fans out into tasks
    // (sweep) needs the real normalised spec for them, so it is validated in full.
    json validate_cheaply(const json& body) {
        json job;
        bool deferred = false;
        {
            const aga::api::DeferModelBuilds defer;
            job = aga::api::validate_job(body, config.files, config.limits, config.ephemeris.get());
            deferred = defer.deferred();
        }
        if (!deferred) return job;
        const aga::api::JobType* type = aga::api::find_job_type(job.at("type").get<std::string>());
        if (type && type->tasks)
            return aga::api::validate_job(body, config.files, config.limits, config.ephemeris.get());
        json as_posted = {{"type", job["type"]}, {"spec", body.at("spec")}};
        if (job.contains("name")) as_posted["name"] = job["name"];
        return as_posted;
    }

    void submit(const httplib::Request& req, httplib::Response& res) {
        json body;
        if (json_nesting_depth(req.body, config.max_json_depth) > config.max_json_depth)
            throw HttpError{400, "malformed_json",
                            "the body nests arrays and objects deeper than " +
                                std::to_string(config.max_json_depth) + " levels",
                            std::nullopt, std::nullopt};
        try {
            body = json::parse(req.body);
        } catch (const json::exception& e) {
            // parse_error for bad syntax, out_of_range for a number like 1e999 that overflows.
            throw HttpError{400, "malformed_json", std::string("the body is not valid JSON: ") + e.what(),
                            std::nullopt, std::nullopt};
        }
        if (auto p = find_non_finite(body))
            throw HttpError{400, "invalid_job", "numbers must be finite", *p, std::nullopt};
        resolve_references(body);
        const json job = validate_cheaply(body);  // ValidationError -> 400 with field

        std::optional<std::string> key;
        if (req.has_header("Idempotency-Key")) {
            key = req.get_header_value("Idempotency-Key");
            if (key->empty() || key->size() > 200)
                throw HttpError{400, "invalid_header", "Idempotency-Key must have 1 to 200 characters",
                                "Idempotency-Key", std::nullopt};
        }
        const SubmitRequest request = submit_request(job, key);
        const SubmitOutcome out = store.submit_many({request}, config.max_queue).front();
        switch (out.kind) {
            case SubmitOutcome::Kind::queue_full:
                throw HttpError{503, "queue_full",
                                "the queue holds " + std::to_string(config.max_queue) + " jobs; retry later",
                                std::nullopt, config.retry_after_s};
            case SubmitOutcome::Kind::key_conflict:
                throw HttpError{409, "idempotency_key_reused",
                                "this Idempotency-Key was used for a different job (" + out.id + ")",
                                "Idempotency-Key", std::nullopt};
            case SubmitOutcome::Kind::existing: {
                const JobRecord rec = require_job(out.id);
                res.set_header("Idempotent-Replayed", "true");
                res.set_header("Location", "/v1/jobs/" + out.id);
                send_json(res, 202, {{"id", out.id}, {"status", rec.status}});
                return;
            }
            case SubmitOutcome::Kind::created:
                break;
        }
        log_event("job.queued", {{"id", out.id}, {"type", job["type"]}});
        workers.notify();
        // A job with tasks (a sweep) has work for every worker at once.
        for (std::size_t i = 1; i < std::min<std::size_t>(request.tasks.size(), workers.size()); ++i)
            workers.notify();
        res.set_header("Location", "/v1/jobs/" + out.id);
        send_json(res, 202, {{"id", out.id}, {"status", "queued"}});
    }

    // ---- studies (issue 14): tasks of fanned-out jobs, the batch submission, tables ----

    // A validated job and its tasks, when its type fans out (the job layer expands them; the
    // daemon only stores what it is given).
    SubmitRequest submit_request(const json& job, const std::optional<std::string>& key) {
        SubmitRequest r;
        r.job = job;
        r.idempotency_key = key;
        r.request_hash = hex_hash(job.dump());
        const aga::api::JobType* type = aga::api::find_job_type(job.at("type").get<std::string>());
        if (type && type->tasks) {
            const aga::api::EphemerisScope ephemeris(config.ephemeris.get());
            r.tasks = type->tasks(job.at("spec"));
        }
        return r;
    }

    // POST /v1/jobs:batch: [{"job": {...}, "idempotency_key": "..."}, ...], all accepted or none.
    void submit_batch(const httplib::Request& req, httplib::Response& res) {
        json body;
        try {
            body = json::parse(req.body);
        } catch (const json::exception& e) {
            throw HttpError{400, "malformed_json", std::string("the body is not valid JSON: ") + e.what(),
                            std::nullopt, std::nullopt};
        }
        if (!body.is_array() || body.empty())
            throw HttpError{
                400, "invalid_batch",
                "the body must be a non-empty array of {\"job\": {...}, \"idempotency_key\": \"...\"}",
                std::nullopt, std::nullopt};
        if (body.size() > std::max<std::size_t>(1, config.max_queue))
            throw HttpError{
                400, "invalid_batch",
                "a batch holds at most " + std::to_string(config.max_queue) + " jobs (--max-queue)",
                std::nullopt, std::nullopt};
        if (auto p = find_non_finite(body))
            throw HttpError{400, "invalid_job", "numbers must be finite", *p, std::nullopt};
        std::vector<SubmitRequest> requests;
        std::set<std::string> keys;
        for (std::size_t i = 0; i < body.size(); ++i) {
            const std::string at = "[" + std::to_string(i) + "]";
            json& item = body[i];
            if (!item.is_object() || !item.contains("job"))
                throw HttpError{400, "invalid_batch",
                                at + " must be an object with 'job' (and 'idempotency_key')", at,
                                std::nullopt};
            for (auto it = item.begin(); it != item.end(); ++it)
                if (it.key() != "job" && it.key() != "idempotency_key")
                    throw HttpError{400, "invalid_batch", "unknown key '" + it.key() + "' in " + at,
                                    at + "." + it.key(), std::nullopt};
            std::optional<std::string> key;
            if (item.contains("idempotency_key")) {
                const json& k = item["idempotency_key"];
                if (!k.is_string() || k.get<std::string>().empty() || k.get<std::string>().size() > 200)
                    throw HttpError{400, "invalid_batch", "an idempotency_key has 1 to 200 characters",
                                    at + ".idempotency_key", std::nullopt};
                key = k.get<std::string>();
                if (!keys.insert(*key).second)
                    throw HttpError{400, "invalid_batch",
                                    "idempotency_key '" + *key + "' is used twice in the batch",
                                    at + ".idempotency_key", std::nullopt};
            }
            json job;
            try {
                resolve_references(item["job"]);
                job = validate_cheaply(item["job"]);
            } catch (const HttpError& e) {
                HttpError named = e;
                named.field = at + ".job" + (e.field ? "." + *e.field : "");
                named.message = at + ": " + e.message;
                throw named;
            } catch (const aga::api::ValidationError& e) {
                throw HttpError{400, "invalid_job", at + ": " + e.what(),
                                at + ".job" + (e.field().empty() ? "" : "." + e.field()), std::nullopt};
            }
            requests.push_back(submit_request(job, key));
        }
        const auto outcomes = store.submit_many(requests, config.max_queue);
        json jobs = json::array();
        for (std::size_t i = 0; i < outcomes.size(); ++i) {
            const auto& out = outcomes[i];
            const std::string at = "[" + std::to_string(i) + "]";
            switch (out.kind) {
                case SubmitOutcome::Kind::queue_full:
                    throw HttpError{503, "queue_full",
                                    "the batch does not fit in the queue (" +
                                        std::to_string(config.max_queue) + " jobs); nothing was accepted",
                                    std::nullopt, config.retry_after_s};
                case SubmitOutcome::Kind::key_conflict:
                    throw HttpError{409, "idempotency_key_reused",
                                    at + ": this idempotency_key was used for a different job (" + out.id +
                                        "); nothing was accepted",
                                    at + ".idempotency_key", std::nullopt};
                case SubmitOutcome::Kind::existing:
                    jobs.push_back(
                        {{"id", out.id}, {"status", require_job(out.id).status}, {"replayed", true}});
                    break;
                case SubmitOutcome::Kind::created:
                    log_event("job.queued",
                              {{"id", out.id}, {"type", requests[i].job["type"]}, {"batch", true}});
                    jobs.push_back({{"id", out.id}, {"status", "queued"}, {"replayed", false}});
                    break;
            }
        }
        for (unsigned i = 0; i < workers.size(); ++i) workers.notify();
        send_json(res, 202, {{"jobs", jobs}});
    }

    void add_study_routes() {
        const std::string id = "([0-9a-f]{32})";
        route("POST", "/v1/jobs:batch", "/v1/jobs:batch",
              [this](auto& req, auto& res, auto&) { submit_batch(req, res); });
        // The job's result.table, which a job type that tabulates puts there ({"columns", "rows"}).
        route("GET", "/v1/jobs/" + id + "/table", "/v1/jobs/{id}/table",
              [this](auto& req, auto& res, auto& m) {
                  const std::string format = param(req, "format").value_or("json");
                  if (format != "json" && format != "csv")
                      throw HttpError{400, "invalid_parameter", "'format' must be csv or json", "format",
                                      std::nullopt};
                  const JobRecord rec = require_job(m[1]);
                  require_succeeded(rec);
                  const auto doc = store.result_document(rec.id);
                  const json result = doc ? json::parse(*doc, nullptr, false) : json();
                  const json* table = aga::api::result_table(result);
                  if (!table)
                      throw HttpError{404, "no_table",
                                      "job " + rec.id + " (" + rec.type + ") has no result table",
                                      std::nullopt, std::nullopt};
                  if (format == "csv") {
                      res.status = 200;
                      res.set_content(aga::api::table_to_csv(*table), "text/csv");
                  } else {
                      send_json(res, 200, *table);
                  }
              });
        route("GET", "/v1/jobs/" + id + "/cases", "/v1/jobs/{id}/cases", [this](auto&, auto& res, auto& m) {
            const JobRecord rec = require_job(m[1]);
            json cases = json::array();
            for (const auto& t : store.tasks(rec.id, false))
                cases.push_back({{"index", t.index},
                                 {"status", t.status},
                                 {"attempt", t.attempt},
                                 {"started_at", optional_time(t.started_at_ms)},
                                 {"finished_at", optional_time(t.finished_at_ms)},
                                 {"error", t.error ? json(*t.error) : json(nullptr)}});
            send_json(res, 200, {{"id", rec.id}, {"cases", cases}});
        });
        route("GET", "/v1/jobs/" + id + "/cases/([0-9]{1,9})/result", "/v1/jobs/{id}/cases/{k}/result",
              [this](auto&, auto& res, auto& m) {
                  const JobRecord rec = require_job(m[1]);
                  const int k = std::stoi(m[2]);
                  const auto t = store.task(rec.id, k);
                  if (!t)
                      throw HttpError{404, "not_found", "job " + rec.id + " has no case " + std::to_string(k),
                                      std::nullopt, std::nullopt};
                  if (t->status == "failed")
                      throw HttpError{409, "case_failed",
                                      "case " + std::to_string(k) + " failed: " + t->error.value_or(""),
                                      std::nullopt, std::nullopt};
                  if (t->status != "succeeded" || !t->result)
                      throw HttpError{409, "not_finished", "case " + std::to_string(k) + " is " + t->status,
                                      std::nullopt, std::nullopt};
                  res.status = 200;
                  res.set_content(*t->result, "application/json");
              });
        for (const char* suffix : {"/table", "/cases", "/cases/[^/]+/result"})
            route("GET", std::string("/v1/jobs/[^/]+") + suffix, std::string("/v1/jobs/{id}") + suffix,
                  [](auto&, auto&, auto&) {
                      throw HttpError{404, "not_found",
                                      "no job or case with that id (ids are 32 hex digits, cases numbers)",
                                      std::nullopt, std::nullopt};
                  });
    }

    void remove(const httplib::Request& req, httplib::Response& res, const std::string& id) {
        const auto purge = param(req, "purge");
        if (purge && *purge != "0" && *purge != "false") {
            require_job(id);
            workers.cancel(id);
            if (!store.purge(id))
                throw HttpError{404, "not_found", "no job with id '" + id + "'", std::nullopt, std::nullopt};
            log_event("job.purged", {{"id", id}});
            send_json(res, 200, {{"id", id}, {"deleted", true}});
            return;
        }
        switch (store.cancel(id)) {
            case CancelOutcome::not_found:
                throw HttpError{404, "not_found", "no job with id '" + id + "'", std::nullopt, std::nullopt};
            case CancelOutcome::finished:
                throw HttpError{
                    409, "job_finished",
                    "job " + id + " has already finished; DELETE /v1/jobs/" + id + "?purge=1 deletes it",
                    std::nullopt, std::nullopt};
            case CancelOutcome::cancelled:
                workers.cancel(id);
                log_event("job.cancel_requested", {{"id", id}});
                [[fallthrough]];
            case CancelOutcome::already_cancelled:
                send_json(res, 200, {{"id", id}, {"status", "cancelled"}});
        }
    }

    void trajectory(const httplib::Request& req, httplib::Response& res, const std::string& id) {
        // format: csv; json (a list of {column: value}, the original form); table
        // ({"columns": [...], "rows": [[...]]}, column order kept). pass: aga (default) or ga.
        const std::string format = param(req, "format").value_or("json");
        if (format != "json" && format != "csv" && format != "table")
            throw HttpError{400, "invalid_parameter", "'format' must be csv, json or table", "format",
                            std::nullopt};
        const std::string pass = param(req, "pass").value_or("aga");
        if (pass != "aga" && pass != "ga")
            throw HttpError{400, "invalid_parameter", "'pass' must be aga or ga", "pass", std::nullopt};
        const JobRecord rec = require_job(id);
        require_succeeded(rec);
        auto blob = store.trajectory_blob(id, pass);
        if (!blob)
            throw HttpError{404, "no_trajectory",
                            "job " + id + " produced no " + (pass == "ga" ? "GA " : "") + "trajectory",
                            std::nullopt, std::nullopt};
        // What the numbers mean, from the result document (absent on older results).
        if (auto doc = store.result_document(id)) {
            const json r = json::parse(*doc, nullptr, false);
            if (const auto frame = aga::api::trajectory_frame(r)) res.set_header("AGA-Frame", *frame);
            if (const auto epoch = aga::api::trajectory_epoch(r)) res.set_header("AGA-Epoch", *epoch);
        }
        auto table = std::make_shared<const aga::api::TrajectoryTable>(decode_trajectory(*blob));
        blob.reset();
        res.status = 200;
        // Streamed in slices of rows, each rendered by the job layer's own to_csv/to_json (so
        // the text is the one `aga run` writes), instead of one string of the whole series:
        // a long trajectory costs its decoded table, not also its several-times-larger text.
        const bool csv = format == "csv";
        const bool columns = format == "table";
        res.set_chunked_content_provider(
            csv ? "text/csv" : "application/json",
            [table, csv, columns, next = std::size_t{0}](std::size_t, httplib::DataSink& sink) mutable {
                constexpr std::size_t slice = 2000;
                const std::size_t n = table->rows.size();
                aga::api::TrajectoryTable part;
                part.columns = table->columns;
                const std::size_t end = std::min(n, next + slice);
                part.rows.assign(table->rows.begin() + static_cast<std::ptrdiff_t>(next),
                                 table->rows.begin() + static_cast<std::ptrdiff_t>(end));
                std::string text;
                if (csv) {
                    text = part.to_csv();
                    if (next > 0) text.erase(0, text.find('\n') + 1);  // header once
                } else if (columns) {
                    const json t = part.to_table_json();
                    text = t["rows"].dump();
                    text = text.substr(1, text.size() - 2);
                    if (next == 0)
                        text = "{\"columns\":" + t["columns"].dump() + ",\"rows\":[" + text;
                    else if (!text.empty())
                        text = "," + text;
                    if (end == n) text += "]}";
                } else {
                    text = part.to_json().dump();  // "[...]": keep the inside
                    text =
                        (next == 0 ? "[" : (part.rows.empty() ? "" : ",")) + text.substr(1, text.size() - 2);
                    if (end == n) text += "]";
                }
                next = end;
                if (!text.empty() && !sink.write(text.data(), text.size())) return false;
                if (next >= n) sink.done();
                return true;
            });
    }

    // The route for a request, or nullptr after answering 404 or 405 itself.
    const Route* match(const httplib::Request& req, httplib::Response& res, std::smatch& m) {
        std::string allowed;
        for (const auto& r : routes) {
            if (!std::regex_match(req.path, m, r.pattern)) continue;
            if (r.method == req.method || (r.method == "GET" && req.method == "HEAD")) {
                t_route = r.label;
                return &r;
            }
            if (allowed.find(r.method) == std::string::npos)
                allowed += (allowed.empty() ? "" : ", ") + r.method;
        }
        if (!allowed.empty()) {
            res.set_header("Allow", allowed);
            send_error(res, {405, "method_not_allowed",
                             req.method + " is not allowed on " + req.path + "; allowed: " + allowed,
                             std::nullopt, std::nullopt});
        } else {
            send_error(res, {404, "not_found", "no route " + req.method + " " + req.path, std::nullopt,
                             std::nullopt});
        }
        return nullptr;
    }

    void dispatch(const httplib::Request& req, httplib::Response& res) {
        std::smatch m;
        const Route* r = match(req, res, m);
        if (!r) return;
        try {
            r->handler(req, res, m);
        } catch (...) {
            res.headers.clear();
            send_error(res, error_for(std::current_exception()));
        }
    }

    std::optional<HttpError> check_token(const httplib::Request& req) const {
        const std::string auth = req.get_header_value("Authorization");
        if (auth.empty())
            return HttpError{401, "unauthorized", "this daemon needs 'Authorization: Bearer TOKEN'",
                             std::nullopt, std::nullopt};
        if (!constant_time_equal(auth, "Bearer " + *config.token))
            return HttpError{401, "unauthorized", "wrong token", std::nullopt, std::nullopt};
        return std::nullopt;
    }

    void configure_http() {
        http.set_payload_max_length(config.max_body_bytes);
        // Without TCP_NODELAY, small JSON replies wait for the peer's delayed ACK (~40 ms per
        // request on Linux); longer keep-alive spares clients a reconnect every 5 requests.
        http.set_tcp_nodelay(true);
        http.set_keep_alive_max_count(1000);
        http.set_keep_alive_timeout(static_cast<time_t>(std::ceil(config.idle_timeout_s)));
        http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
            t_started = steady::now();
            t_route = "unmatched";
            if (config.token && req.path != "/v1/health" &&
                !((req.method == "GET" || req.method == "HEAD") && is_public_viewer_path(req.path))) {
                if (auto e = check_token(req)) {
                    send_error(res, *e);
                    if (has_body(req)) GuardedHttpServer::close_after_response();
                    return httplib::Server::HandlerResponse::Handled;
                }
            }
            // Route before cpp-httplib reads the body, so an unknown route or a wrong method is
            // answered without receiving what came with it.
            std::smatch m;
            if (!match(req, res, m)) {
                if (has_body(req)) GuardedHttpServer::close_after_response();
                return httplib::Server::HandlerResponse::Handled;
            }
            // A declared body beyond the limit gets its 413 now: cpp-httplib would first read
            // (and discard) all of it, or wait for the read timeout when it never comes.
            if (const std::string cl = req.get_header_value("Content-Length"); !cl.empty()) {
                std::uint64_t n = 0;
                const auto [p, ec] = std::from_chars(cl.data(), cl.data() + cl.size(), n);
                if (ec != std::errc() || p != cl.data() + cl.size() || n > config.max_body_bytes) {
                    send_error(res, ec != std::errc() || p != cl.data() + cl.size()
                                        ? HttpError{400, "invalid_header", "Content-Length is not a number",
                                                    "Content-Length", std::nullopt}
                                        : HttpError{413, "payload_too_large",
                                                    "the request body (" + cl +
                                                        " bytes) is larger than the limit of " +
                                                        std::to_string(config.max_body_bytes) +
                                                        " bytes (agad --max-body-bytes)",
                                                    std::nullopt, std::nullopt});
                    res.set_header("Connection", "close");
                    GuardedHttpServer::close_after_response();
                    return httplib::Server::HandlerResponse::Handled;
                }
            }
            return httplib::Server::HandlerResponse::Unhandled;
        });
        const auto handler = [this](const httplib::Request& req, httplib::Response& res) {
            dispatch(req, res);
        };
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
        http.set_exception_handler(
            [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
                res.headers.clear();
                send_error(res, error_for(ep));
            });
        http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
            const double seconds = t_started == steady::time_point{}
                                       ? 0.0
                                       : std::chrono::duration<double>(steady::now() - t_started).count();
            const std::string route = t_route.empty() ? "unmatched" : t_route;
            metrics.record_request(req.method, route, res.status, seconds);
            log_event("http.request", {{"method", req.method},
                                       {"path", req.path},
                                       {"route", route},
                                       {"status", res.status},
                                       {"duration_ms", seconds * 1e3},
                                       {"bytes", res.body.size()},
                                       {"remote", req.remote_addr}});
            t_started = {};
            t_route.clear();
        });
    }
};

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
    return impl.port;
}

bool Service::run() {
    auto& impl = *m_impl;
    impl.workers.start();
    if (!impl.stop_requested) impl.http.listen_after_bind();
    impl.http.close_connections();
    impl.finished = true;
    log_event("shutdown.http_stopped", {{"running_jobs", impl.workers.running()}});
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
