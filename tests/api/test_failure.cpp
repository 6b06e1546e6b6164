// classify_failure (aga/api/failure.hpp): the kind, code, message, field and log detail of each
// exception the job layer's boundaries meet (docs/api.md, "Routes": a failed job's error.code).
#include <gtest/gtest.h>

#include <stdexcept>

#include "aga/api/errors.hpp"
#include "aga/api/failure.hpp"
#include "aga/api/job.hpp"

using namespace aga::api;

namespace {

template <class E>
Failure of(E e, const std::string& internal = internal_job_error) {
    return classify_failure(std::make_exception_ptr(std::move(e)), internal);
}

TEST(Failure, AValidationErrorIsInvalidSpecWithItsField) {
    const Failure f = of(ValidationError("spec.initial_state.velocity_mps", "is out of range"));
    EXPECT_EQ(f.kind, Failure::Kind::validation);
    EXPECT_EQ(f.code, "invalid_spec");
    EXPECT_EQ(f.message, "is out of range");
    EXPECT_EQ(f.field, "spec.initial_state.velocity_mps");
    EXPECT_EQ(f.message_with_field(), "spec.initial_state.velocity_mps: is out of range");
    EXPECT_EQ(of(ValidationError("", "no field")).message_with_field(), "no field");
}

TEST(Failure, CancelledIsCancelledByRequest) {
    const Failure f = of(Cancelled());
    EXPECT_EQ(f.kind, Failure::Kind::cancelled);
    EXPECT_EQ(f.code, "cancelled");
    EXPECT_EQ(f.message, "cancelled by request");
    EXPECT_TRUE(f.field.empty());
}

TEST(Failure, ARunErrorKeepsItsMessageForUsers) {
    const Failure f = of(RunError("the step size collapsed"));
    EXPECT_EQ(f.kind, Failure::Kind::run_failed);
    EXPECT_EQ(f.code, "run_failed");
    EXPECT_EQ(f.message, "the step size collapsed");
    EXPECT_EQ(f.message_with_field(), "the step size collapsed");
}

TEST(Failure, AnythingElseIsInternalItsTextOnlyInTheDetail) {
    const Failure f = of(std::out_of_range("vector::_M_range_check: __n (which is 7)"));
    EXPECT_EQ(f.kind, Failure::Kind::internal);
    EXPECT_EQ(f.code, "internal_error");
    EXPECT_EQ(f.message, "the job failed with an internal error");
    EXPECT_EQ(f.detail, "vector::_M_range_check: __n (which is 7)");
    EXPECT_EQ(f.message_with_field().find("vector"), std::string::npos);

    const Failure task = of(std::logic_error("bug"), internal_task_error);
    EXPECT_EQ(task.message, internal_task_error);
    EXPECT_EQ(task.detail, "bug");

    const Failure odd = of(42);
    EXPECT_EQ(odd.kind, Failure::Kind::internal);
    EXPECT_EQ(odd.message, "the job failed with an internal error");
    EXPECT_EQ(odd.detail, "non-standard exception");
}

TEST(Failure, RunTaskRecordsTheClassifiedOutcome) {
    // An unknown type: a validation error of field "type", as agad stores it.
    const TaskResult bad = run_task({{"type", "no_such_type"}, {"spec", json::object()}});
    EXPECT_FALSE(bad.succeeded);
    EXPECT_EQ(bad.error.rfind("type: ", 0), 0u) << bad.error;
    EXPECT_TRUE(bad.internal_detail.empty());
    EXPECT_TRUE(bad.result.is_null());
}

}  // namespace
