#include "aga/server/metrics.hpp"

#include <sstream>

namespace aga::server {

namespace {

std::string escape_label(const std::string& v) {
    std::string out;
    for (char c : v) {
        if (c == '\\' || c == '"') out += '\\';
        if (c == '\n') {
            out += "\\n";
            continue;
        }
        out += c;
    }
    return out;
}

template <class H>
void observe(H& h, double seconds, const std::vector<double>& bounds) {
    if (h.buckets.empty()) h.buckets.assign(bounds.size(), 0);
    for (std::size_t i = 0; i < bounds.size(); ++i)
        if (seconds <= bounds[i]) ++h.buckets[i];
    ++h.count;
    h.sum += seconds;
}

template <class H>
void write_histogram(std::ostringstream& os, const std::string& name, const std::string& label,
                     const std::string& value, const H& h, const std::vector<double>& bounds) {
    const std::string l = label + "=\"" + escape_label(value) + "\"";
    for (std::size_t i = 0; i < bounds.size(); ++i)
        os << name << "_bucket{" << l << ",le=\"" << bounds[i] << "\"} " << h.buckets[i] << '\n';
    os << name << "_bucket{" << l << ",le=\"+Inf\"} " << h.count << '\n';
    os << name << "_sum{" << l << "} " << h.sum << '\n';
    os << name << "_count{" << l << "} " << h.count << '\n';
}

}  // namespace

const std::vector<double>& Metrics::duration_buckets() {
    static const std::vector<double> b = {0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1, 5, 10, 60, 300, 1800};
    return b;
}

void Metrics::record_request(const std::string& method, const std::string& route, int status,
                             double seconds) {
    std::lock_guard lock(m_mutex);
    ++m_requests[{method, route, status}];
    observe(m_request_seconds[route], seconds, duration_buckets());
}

void Metrics::record_job(const std::string& type, const std::string& outcome, double seconds) {
    std::lock_guard lock(m_mutex);
    ++m_jobs_finished[{type, outcome}];
    observe(m_job_seconds[type], seconds, duration_buckets());
}

std::string Metrics::render(const nlohmann::json& jobs, std::size_t queue_depth, std::size_t running,
                            unsigned workers) const {
    std::ostringstream os;
    os << "# HELP aga_jobs Jobs in the store by type and status.\n# TYPE aga_jobs gauge\n";
    for (auto t = jobs.begin(); t != jobs.end(); ++t)
        for (auto s = t.value().begin(); s != t.value().end(); ++s)
            os << "aga_jobs{type=\"" << escape_label(t.key()) << "\",status=\"" << escape_label(s.key())
               << "\"} " << s.value().get<long long>() << '\n';
    os << "# HELP aga_queue_depth Jobs waiting for a worker.\n# TYPE aga_queue_depth gauge\n";
    os << "aga_queue_depth " << queue_depth << '\n';
    os << "# HELP aga_jobs_running Jobs running in this process.\n# TYPE aga_jobs_running gauge\n";
    os << "aga_jobs_running " << running << '\n';
    os << "# HELP aga_workers Worker threads.\n# TYPE aga_workers gauge\n";
    os << "aga_workers " << workers << '\n';
    std::lock_guard lock(m_mutex);
    os << "# HELP aga_jobs_finished_total Job runs finished by this process, by outcome.\n"
          "# TYPE aga_jobs_finished_total counter\n";
    for (const auto& [k, v] : m_jobs_finished)
        os << "aga_jobs_finished_total{type=\"" << escape_label(k.first) << "\",outcome=\""
           << escape_label(k.second) << "\"} " << v << '\n';
    os << "# HELP aga_job_duration_seconds Wall time of job runs.\n# TYPE aga_job_duration_seconds "
          "histogram\n";
    for (const auto& [type, h] : m_job_seconds)
        write_histogram(os, "aga_job_duration_seconds", "type", type, h, duration_buckets());
    os << "# HELP aga_http_requests_total HTTP requests by method, route and status.\n"
          "# TYPE aga_http_requests_total counter\n";
    for (const auto& [k, v] : m_requests)
        os << "aga_http_requests_total{method=\"" << escape_label(std::get<0>(k)) << "\",route=\""
           << escape_label(std::get<1>(k)) << "\",status=\"" << std::get<2>(k) << "\"} " << v << '\n';
    os << "# HELP aga_http_request_duration_seconds HTTP handling time by route.\n"
          "# TYPE aga_http_request_duration_seconds histogram\n";
    for (const auto& [route, h] : m_request_seconds)
        write_histogram(os, "aga_http_request_duration_seconds", "route", route, h, duration_buckets());
    return os.str();
}

}  // namespace aga::server
