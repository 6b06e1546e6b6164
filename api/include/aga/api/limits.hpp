#pragma once
// How much work one job may ask for (issue 13): every count and size a spec controls has a limit,
// so that a 33 KB request cannot ask for a 100 MB result or hours of a worker. The values are the
// caller's (agad's flags, shown by /v1/version under "limits"; `aga run` uses the defaults) and
// reach the spec readers through LimitsScope, set by validate_job and run_job like FilePolicyScope.
// h-studies: sweep and corridor case counts belong here too (max_sweep_cases).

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
    std::size_t max_sweep_cases = 10000;         // reserved for sweep / corridor jobs

    nlohmann::json describe() const {
        return {{"max_samples", max_samples},
                {"max_evaluations", max_evaluations},
                {"max_nodes", max_nodes},
                {"max_grid_points", max_grid_points},
                {"max_trajectory_points", max_trajectory_points},
                {"max_sweep_cases", max_sweep_cases}};
    }
};

namespace detail {
inline const JobLimits*& limits_slot() {
    thread_local const JobLimits* current = nullptr;
    return current;
}
}  // namespace detail

// The limits the spec readers on this thread use until the scope ends; the defaults outside any.
inline const JobLimits& current_limits() {
    static const JobLimits defaults;
    const JobLimits* p = detail::limits_slot();
    return p ? *p : defaults;
}

class LimitsScope {
public:
    explicit LimitsScope(const JobLimits& limits) : m_previous(detail::limits_slot()) {
        detail::limits_slot() = &limits;
    }
    ~LimitsScope() { detail::limits_slot() = m_previous; }
    LimitsScope(const LimitsScope&) = delete;
    LimitsScope& operator=(const LimitsScope&) = delete;

private:
    const JobLimits* m_previous;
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
