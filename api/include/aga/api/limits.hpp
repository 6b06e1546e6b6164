#pragma once
// How much work one job may ask for: every count and size a spec controls has a limit, so that a
// request of a few kilobytes cannot ask for a result of hundreds of megabytes or hours of a
// worker. The values are the caller's (agad's flags, shown by /v1/version under "limits"; `aga run`
// uses the defaults) and reach the spec readers in their ValidationContext (context.hpp).

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

namespace aga::api {

struct JobLimits {
    std::size_t max_samples = 100000;            // montecarlo `samples`
    double max_evaluations = 2e7;                // population x (generations + 1) x islands (x cases)
    std::size_t max_nodes = 100;                 // control nodes of optimize / patch
    std::size_t max_grid_points = 1000000;       // aerodb alpha x (mach + speed_ratio)
    std::size_t max_trajectory_points = 200000;  // max_time_s / output_interval_s, before running
    std::size_t max_sweep_cases = 10000;         // sweep cases, corridor passes

    nlohmann::json describe() const {
        return {{"max_samples", max_samples},
                {"max_evaluations", max_evaluations},
                {"max_nodes", max_nodes},
                {"max_grid_points", max_grid_points},
                {"max_trajectory_points", max_trajectory_points},
                {"max_sweep_cases", max_sweep_cases}};
    }
};

// A ValidationError at `key` when `value` exceeds `limit`: "'spec.samples' = 1000000 is more than
// this service allows (100000; agad --max-samples raises it)".
// (Reader is a template parameter so that job.hpp can include this header.)
template <class Reader>
void check_limit(const Reader& r, const std::string& key, double value, double limit,
                 const std::string& flag) {
    if (value <= limit) return;
    auto fmt = [](double v) {
        nlohmann::json j = v;
        if (v == static_cast<double>(static_cast<long long>(v)) && v < 9e15) j = static_cast<long long>(v);
        return j.dump();
    };
    r.fail(key, "'" + r.field(key) + "' asks for " + fmt(value) + ", more than this service allows (" +
                    fmt(limit) + "; " + flag + " raises it)");
}

}  // namespace aga::api
