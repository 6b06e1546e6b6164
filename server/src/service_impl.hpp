#pragma once
// agad's service, inside (server/src only): the state of Service::Impl and the routes' shared
// helpers. The routes are split by concern, each file adding its own to the one table that
// Service::Impl::match walks once per request:
//   service.cpp        the table, matching, the HTTP server's configuration, start and stop
//   http_errors.cpp    error documents, exceptions to HTTP errors, request checks, replies
//   job_routes.cpp     submitting (one and batch), status, results, trajectories, cancel, cases
//   results_routes.cpp GET /v1/results (filters, cursor, inputs)
//   viewer_routes.cpp  the viewer page and assets, the examples, the JSON Schemas
//   info_routes.cpp    health, version, metrics
#include <fcntl.h>
#include <httplib.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "aga/server/database_lock.hpp"
#include "aga/server/log.hpp"
#include "aga/server/metrics.hpp"
#include "aga/server/service.hpp"
#include "aga/server/slurm_executor.hpp"
#include "aga/server/store.hpp"
#include "aga/server/viewer.hpp"
#include "aga/server/worker_pool.hpp"
#include "guarded_http.hpp"

namespace aga::server {

using json = nlohmann::json;
using Params = std::smatch;

// --- replies and request parameters (http_errors.cpp)
void send_json(httplib::Response& res, int status, const json& body);
void send_error(httplib::Response& res, const HttpError& e);
// The error code of a status cpp-httplib answers by itself ("payload_too_large", ...).
const char* status_reason_code(int status);
// A request that came with a body the handler did not read (answered before routing).
bool has_body(const httplib::Request& req);
std::optional<std::string> param(const httplib::Request& req, const char* key);
// ?limit=N in [1, max] (default min(100, max)); 400 naming 'limit' otherwise.
int limit_param(const httplib::Request& req, int max);
json optional_time(const std::optional<long long>& ms);

struct Service::Impl {
    using Handler = std::function<void(const httplib::Request&, httplib::Response&, const Params&)>;
    struct Route {
        std::string method;
        std::regex pattern;
        std::string label;
        Handler handler;
        // What every path the pattern matches begins with (literal_prefix): the routes whose
        // prefix a path lacks are passed over without running their regex.
        std::string prefix;
    };

    ServerConfig config;
    DatabaseLock lock;
    std::unique_ptr<Store> store_owner;
    Store& store;
    Metrics metrics;
    WorkerPool workers;
    std::unique_ptr<SlurmExecutor> slurm;  // --executor slurm only
    Viewer viewer;                         // the web viewer's static files
    GuardedHttpServer http;                // headers wait in a poller, not in an HTTP thread
    std::vector<Route> routes;
    int port = -1;
    std::atomic<bool> stop_requested{false};
    std::atomic<bool> finished{false};

    explicit Impl(ServerConfig c);

    // --- the route table (service.cpp)
    void route(const std::string& method, const std::string& pattern, const std::string& label, Handler h);
    void add_routes();
    // The route for a request, or nullptr after answering 404 or 405 itself.
    const Route* match(const httplib::Request& req, httplib::Response& res, std::smatch& m);
    void dispatch(const httplib::Request& req, httplib::Response& res);
    std::optional<HttpError> check_token(const httplib::Request& req) const;
    void configure_http();

    // --- jobs (job_routes.cpp)
    void add_job_routes();
    void add_study_routes();
    JobRecord require_job(const std::string& id);
    void require_succeeded(const JobRecord& rec);
    json status_document(const JobRecord& r);
    void resolve_references(json& body);
    void submit(const httplib::Request& req, httplib::Response& res);
    SubmitRequest submit_request(const json& body, const std::optional<std::string>& key);
    void submit_batch(const httplib::Request& req, httplib::Response& res);
    void remove(const httplib::Request& req, httplib::Response& res, const std::string& id);
    void trajectory(const httplib::Request& req, httplib::Response& res, const std::string& id);

    // --- the results index (results_routes.cpp)
    void add_results_route();

    // --- the viewer and the schemas (viewer_routes.cpp)
    static bool is_public_viewer_path(const std::string& path);
    void add_viewer_routes();

    // --- health, version, metrics (info_routes.cpp)
    void add_info_routes();
    void add_metrics_route();
    std::string host_metrics();
    std::string refusal_metrics() const;
};

}  // namespace aga::server
