#pragma once
// Process-lifetime counters for GET /metrics; the job counts by status come from the store at
// scrape time, so they stay right across restarts.
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

namespace aga::server {

class Metrics {
public:
    void record_request(const std::string& method, const std::string& route, int status, double seconds);
    void record_job(const std::string& type, const std::string& outcome, double seconds);

    // Prometheus text exposition format, version 0.0.4. `jobs` is {type: {status: count}}.
    std::string render(const nlohmann::json& jobs, std::size_t queue_depth, std::size_t running,
                       unsigned workers) const;

    static const std::vector<double>& duration_buckets();

private:
    struct Histogram {
        std::vector<unsigned long long> buckets;  // cumulative counts per upper bound
        unsigned long long count = 0;
        double sum = 0.0;
    };
    mutable std::mutex m_mutex;
    std::map<std::tuple<std::string, std::string, int>, unsigned long long> m_requests;
    std::map<std::string, Histogram> m_request_seconds;  // by route
    std::map<std::pair<std::string, std::string>, unsigned long long> m_jobs_finished;
    std::map<std::string, Histogram> m_job_seconds;  // by type
};

}  // namespace aga::server
