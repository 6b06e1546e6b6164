// "No per-step heap allocation in the integrator": the number of allocations made by a pass does
// not depend on how many steps it takes.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <new>

#include "aga/api/simulate_spec.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

// The replacements pair malloc with free, which is correct; but once a delete is inlined where GCC
// can see the pointer came from `new`, -Wmismatched-new-delete reports free() on it. The pragma
// covers these three functions only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
    ++g_allocations;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

long allocations_of_a_pass(double max_time_s, long* steps) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_long_pass.json");
    const auto job = aga::api::json::parse(in);
    aga::api::SimulateSpec spec = aga::api::read_simulate_spec(job["spec"], {});
    spec.settings.record_trajectory = false;
    spec.settings.integrator.max_time_s = max_time_s;
    const aga::PassModels models = aga::api::build_pass_models(spec);
    auto controller = aga::api::make_controller(spec.control, spec.settings, models);
    const long before = g_allocations.load();
    const auto r = aga::simulate(spec.settings, models, *controller);
    const long after = g_allocations.load();
    *steps = r.summary.steps;
    return after - before;
}

}  // namespace

TEST(Allocation, AllocationsDoNotGrowWithTheNumberOfSteps) {
    long steps_short = 0, steps_long = 0;
    const long a_short = allocations_of_a_pass(20.0, &steps_short);
    const long a_long = allocations_of_a_pass(300.0, &steps_long);
    ASSERT_GT(steps_long, 10 * steps_short);
    EXPECT_EQ(a_short, a_long) << steps_short << " vs " << steps_long << " steps";
}
