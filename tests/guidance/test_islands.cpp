// The island runner (aga/planning/islands.hpp) without a barrier between steps, so that a free
// thread never waits for a slow island (bench/bench_planner.cpp's schedule replay): an island's
// outcome depends on its seed only -- not on the thread count nor on how long the other islands'
// steps take -- and the callbacks keep their order and meaning.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

#include "aga/planning/islands.hpp"

using namespace aga::planning;

namespace {

// Two objectives over a box, with a cost that varies from point to point (up to 0.2 ms), so that
// the islands' steps take unequal times and finish in varying orders.
Problem uneven_problem() {
    Problem p;
    p.lo = {-5.0, 0.0, -1.0};
    p.hi = {0.0, 5.0, 1.0};
    p.objectives = 2;
    p.fitness = [](const std::vector<double>& v) {
        const double x = v[0], y = v[1], z = v[2];
        const double f = (x * x + y - 11.0) * (x * x + y - 11.0) + (x + y * y - 7.0) * (x + y * y - 7.0);
        const auto us = static_cast<int>(std::fmod(std::abs(1e4 * (x + 3 * y + 7 * z)), 200.0));
        std::this_thread::sleep_for(std::chrono::microseconds(us));
        return std::vector<double>{f + z * z, (x + 2) * (x + 2) + z};
    };
    return p;
}

IslandsSettings settings(std::size_t threads, std::size_t steps) {
    IslandsSettings s;
    Moead m;
    m.neighbourhood = 4;
    s.algorithm = m;
    s.population = 12;
    s.seeds = {3, 1, 4, 1 + 5, 9};
    s.steps = steps;
    s.threads = threads;
    return s;
}

void expect_same(const IslandsResult& a, const IslandsResult& b) {
    ASSERT_EQ(a.islands.size(), b.islands.size());
    for (std::size_t k = 0; k < a.islands.size(); ++k) {
        EXPECT_EQ(a.islands[k].seed, b.islands[k].seed);
        EXPECT_EQ(a.islands[k].x, b.islands[k].x) << "island " << k;
        EXPECT_EQ(a.islands[k].f, b.islands[k].f) << "island " << k;
        EXPECT_EQ(a.islands[k].evaluations, b.islands[k].evaluations) << "island " << k;
    }
}

}  // namespace

TEST(Islands, TheOutcomeDoesNotDependOnTheThreadCount) {
    const Problem p = uneven_problem();
    const IslandsResult one = run_islands(p, settings(1, 8));
    EXPECT_EQ(one.steps_done, 8u);
    EXPECT_FALSE(one.cancelled);
    ASSERT_EQ(one.islands.size(), 5u);
    for (const auto& isl : one.islands) EXPECT_EQ(isl.evaluations, 12 * 9);
    expect_same(one, run_islands(p, settings(2, 8)));
    expect_same(one, run_islands(p, settings(5, 8)));
    // Each island is its seed run alone.
    IslandsSettings alone = settings(1, 8);
    alone.seeds = {4};
    EXPECT_EQ(run_islands(p, alone).islands.front().x, one.islands[2].x);
}

TEST(Islands, AfterStepSeesEveryIslandAtThatStepInOrder) {
    const Problem p = uneven_problem();
    IslandsSettings s = settings(2, 6);
    std::vector<std::size_t> order;
    std::vector<std::vector<Island>> seen;
    s.after_step = [&](std::size_t g, const std::vector<Island>& now) {
        order.push_back(g);
        seen.push_back(now);
    };
    const IslandsResult r = run_islands(p, s);
    ASSERT_EQ(order, (std::vector<std::size_t>{1, 2, 3, 4, 5, 6}));
    // The populations after step 3 are those of a run of 3 steps.
    IslandsResult three;
    three.islands = seen[2];
    expect_same(three, run_islands(p, settings(1, 3)));
    for (const auto& isl : seen[2]) EXPECT_EQ(isl.evaluations, 12 * 4);
    three.islands = seen.back();
    expect_same(three, r);
}

TEST(Islands, ACancelledRunReturnsTheLastStepEveryIslandFinished) {
    const Problem p = uneven_problem();
    IslandsSettings s = settings(2, 50);
    int asked = 0;
    s.cancelled = [&] { return ++asked > 3; };  // asked before steps 1, 2, 3, 4: stops after 3
    const IslandsResult r = run_islands(p, s);
    EXPECT_TRUE(r.cancelled);
    EXPECT_EQ(r.steps_done, 3u);
    expect_same(r, run_islands(p, settings(1, 3)));
}

TEST(Islands, AFailingIslandIsReported) {
    Problem p = uneven_problem();
    const auto inner = p.fitness;
    auto calls = std::make_shared<std::atomic<int>>(0);
    p.fitness = [inner, calls](const std::vector<double>& v) {
        if (++*calls == 200) throw std::runtime_error("bad point");  // in a step of some island
        return inner(v);
    };
    EXPECT_THROW(run_islands(p, settings(2, 8)), std::runtime_error);
    EXPECT_LT(calls->load(), 5 * 12 * 9);  // the other islands stopped
}
