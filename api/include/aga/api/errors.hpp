#pragma once
// Errors with one meaning at the job layer's boundary (docs/architecture.md, "Errors"):
//   api::ValidationError (job.hpp)  the spec is wrong; field is its dotted path
//   api::Cancelled (job.hpp)        the job's cancellation flag was seen
//   api::RunError                   an expected run failure, with a message written for users
//                                   (a reference pass that never meets the atmosphere, a
//                                   collapsing step size, a failed task of a fanned-out job)
//   anything else                   a bug: internal_error, the message only in the log
// Runners throw RunError for user-facing failures; core reports expected outcomes as values
// (SimulationResult's exit_reason and message) and the runners turn the failed ones into RunError.
// The expected failures the layers below throw -- core's aga::ComputationError (an iteration that
// does not converge, the optimiser's module missing, a drag reference that never meets the
// atmosphere) and the ephemeris' EphemerisError (a kernel that does not cover an epoch of the run)
// -- become RunError at the job boundary: every registered type's `run` and `aggregate` is
// wrapped so (api/src/registry.cpp), whoever calls it (agad's worker pool, run_task, `aga run`).
// Only RunError means run_failed at those callers; they treat any other exception as internal.

#include <stdexcept>

namespace aga::api {

class RunError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace aga::api
