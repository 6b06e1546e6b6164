#pragma once
// Factories of the job types, one per file in api/src/jobs/.
#include "aga/api/job.hpp"

namespace aga::api {
JobType make_simulate_job();
JobType make_compare_job();
JobType make_sleep_job();  // diagnostic, used by the service tests
JobType make_aerodb_job();
JobType make_optimize_job();
JobType make_montecarlo_job();
JobType make_patch_job();
}  // namespace aga::api
