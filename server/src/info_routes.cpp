#include "aga/api/job.hpp"
#include "aga/version.hpp"
#include "service_impl.hpp"

namespace aga::server {

namespace {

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

void Service::Impl::add_info_routes() {
    // auth_required: the viewer asks for the token before its first /v1 request.
    // Liveness: answers whatever the store does; `store` is how its last call went (no round
    // trip), so a load balancer's health check never waits on the database.
    const auto health = [this](json store_state) {
        return json{{"status", "ok"},
                    {"version", aga::version_string},
                    {"auth_required", config.token.has_value()},
                    {"store", std::move(store_state)}};
    };
    // The document of a working store never changes: serialised once, not for every check.
    std::string healthy = health({{"status", "ok"}}).dump(-1, ' ', false, json::error_handler_t::replace);
    route("GET", "/v1/health", "/v1/health",
          [this, health, healthy = std::move(healthy)](auto&, auto& res, auto&) {
              if (store.available()) {
                  res.status = 200;
                  res.set_content(healthy, "application/json");
                  return;
              }
              send_json(res, 200, health(store.availability()));
          });
    route("GET", "/v1/ready", "/v1/ready", [this](auto&, auto& res, auto&) {
        // Readiness: asks the store now (one round trip) whether this host can take jobs.
        bool ready = true;
        try {
            store.probe();
        } catch (const StoreUnavailable&) {
            ready = false;
        }
        json body = {{"status", ready ? "ready" : "store_unavailable"},
                     {"store_kind", store.kind()},
                     {"store", store.availability()}};
        if (!ready) {
            // As every 4xx/5xx: the error document, beside the readiness fields.
            const HttpError e = store_unavailable_error();
            body["error"] = error_document(e.code, e.message)["error"];
            res.set_header("Retry-After", std::to_string(k_store_retry_after_s));
        }
        send_json(res, ready ? 200 : 503, body);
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
}

void Service::Impl::add_metrics_route() {
    route("GET", "/metrics", "/metrics", [this](auto&, auto& res, auto&) {
        res.status = 200;
        res.set_content(metrics.render(store.counts_by_type_and_status(), store.count_status(Status::queued),
                                       workers.running(), workers.size()) +
                            host_metrics() + refusal_metrics(),
                        "text/plain; version=0.0.4");
    });
}

// The connections the HTTP poller refused or dropped before a handler saw a request (they are
// not in aga_http_requests_total, but for a declared body beyond --max-body-bytes, which a
// route answers 413); every reason is listed, with 0 until it happens.
std::string Service::Impl::refusal_metrics() const {
    std::string out =
        "# HELP aga_http_refused_total Connections refused or dropped by the HTTP poller, by reason.\n"
        "# TYPE aga_http_refused_total counter\n";
    const auto counts = http.refusals();
    for (std::size_t k = 0; k < counts.size(); ++k)
        out += std::string("aga_http_refused_total{reason=\"") + refusal_name(static_cast<Refusal>(k)) +
               "\"} " + std::to_string(counts[k]) + "\n";
    return out;
}

// Which host and store this is, and the runs of every host sharing the store (running now,
// and finished by outcome), so one scrape of any host shows the whole cluster's split.
std::string Service::Impl::host_metrics() {
    std::string out;
    out += "# HELP aga_host_info This agad's host id and store kind.\n# TYPE aga_host_info gauge\n";
    out +=
        "aga_host_info{host_id=\"" + label_escape(config.host_id) + "\",store=\"" + store.kind() + "\"} 1\n";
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

}  // namespace aga::server
