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

#include <stdexcept>

namespace aga::api {

// RunError is a std::runtime_error, so a worker that still catches std::runtime_error as
// run_failed keeps working; the policy is to catch RunError for run_failed.
class RunError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace aga::api
