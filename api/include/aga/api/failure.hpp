#pragma once
// What a failed job, task or command says, decided in one place for every boundary that turns an
// exception into an outcome: agad's worker pool (a job's stored error, a fanned-out job's
// aggregate), run_task (a case's outcome) and `aga` (its exit code). The policy is
// aga/api/errors.hpp's; the codes are a failed job's `error.code` of docs/api.md ("Routes"):
//   ValidationError  validation  invalid_spec    its message, with its field
//   Cancelled        cancelled   cancelled       "cancelled by request"
//   RunError         run_failed  run_failed      its message, written for users
//   anything else    internal    internal_error  the boundary's generic message; the exception's
//                                                text is only for the log
// A boundary with outcomes of its own (agad's time_limit, a store that fails) decides those
// before it asks here.
#include <exception>
#include <string>

namespace aga::api {

struct Failure {
    enum class Kind { validation, cancelled, run_failed, internal };
    Kind kind = Kind::internal;
    std::string code;     // the error code of docs/api.md
    std::string message;  // for users (a validation error's without its field)
    std::string field;    // a validation error's dotted path ("spec.entry.altitude_m"), else empty
    // The exception's own text ("non-standard exception" for one that is not a std::exception):
    // what the log may record. Boundaries show it only for the kinds other than internal, through
    // `message`.
    std::string detail;

    // The message as a stored error or a task's outcome carries it: "field: message" when there
    // is a field.
    std::string message_with_field() const { return field.empty() ? message : field + ": " + message; }
};

// The message of an internal failure where the boundary has none of its own.
inline constexpr const char* internal_job_error = "the job failed with an internal error";

// Classifies `e` (not null). `internal_message` is what users are told of an internal failure.
Failure classify_failure(std::exception_ptr e, const std::string& internal_message = internal_job_error);

}  // namespace aga::api
