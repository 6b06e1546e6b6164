#pragma once
// An expected failure of a computation on input that passed validation, with a message written
// for users: an iteration that does not converge (propagate_kepler), the optimiser's module that
// cannot be loaded (planning::run_islands), a drag-tracking reference pass that never meets the
// atmosphere (guidance::DragReferenceError). Core knows no job layer (docs/architecture.md), so
// it throws this type and the job layer reports it as a run failure (api::RunError, the job's
// `run_failed`); any other exception out of core (std::invalid_argument and the rest) is either
// turned into a ValidationError by the spec readers or is a bug (`internal_error`).

#include <stdexcept>

namespace aga {

class ComputationError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace aga
