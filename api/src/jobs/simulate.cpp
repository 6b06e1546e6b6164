// placeholder, replaced by the simulate runner
#include "aga/api/jobs.hpp"
namespace aga::api {
JobType make_simulate_job() {
    JobType t;
    t.name = "simulate";
    t.description = "one atmospheric pass";
    t.validate = [](const json& s) { return s; };
    t.run = [](const json&, const JobContext&) -> JobOutput { throw std::runtime_error("not implemented"); };
    return t;
}
JobType make_compare_job() {
    JobType t = make_simulate_job();
    t.name = "compare";
    return t;
}
}  // namespace aga::api
