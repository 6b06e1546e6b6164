#pragma once
// Factories of the job types, one per file in api/src/jobs/.
#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"

namespace aga::api {
JobType make_simulate_job();
JobType make_compare_job();
JobType make_sleep_job();  // diagnostic, used by the service tests
JobType make_aerodb_job();
JobType make_optimize_job();
JobType make_optimize_island_job();  // one island of an optimize, a task
JobType make_montecarlo_job();
JobType make_montecarlo_chunk_job();  // one chunk of a montecarlo's samples, a task
JobType make_patch_job();
JobType make_patch_island_job();  // one island of a patch's optimisation, a task
JobType make_sweep_job();         // a base job over axes of values, one task per case
JobType make_corridor_job();      // entry flight-path angle corridor by scan and bisection
JobType make_tour_job();          // multiple gravity-assist tour (Lambert legs, GA / powered GA / AGA flybys)

// Shared by the job runners: one pass with the spec's control, polling the job's cancellation
// (throws Cancelled); and the gravity assist of the same arrival, the atmosphere switched off and
// nothing recorded (the seed's GA, Section 8.1).
// `pass` is prepared (prepare_pass, simulate_spec.hpp): its models built, its control complete.
SimulationResult fly_pass(PreparedPass& pass, const JobContext& ctx);
// The settings without the atmosphere and the models with an empty one (the aerodynamics shared).
PreparedPass without_atmosphere(const PreparedPass& pass);
// prepare_pass with the job's context: its files and limits, a build polling its cancellation.
PreparedPass prepare_pass(const SimulateSpec& spec, const JobContext& ctx);
}  // namespace aga::api
