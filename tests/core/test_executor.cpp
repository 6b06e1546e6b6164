// aga::parallel_for (aga/executor.hpp): every index once, the lowest failed index's exception,
// one thread inline and in order, cancellation and the supervising caller.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "aga/executor.hpp"

using namespace aga;

namespace {

struct Failed : std::runtime_error {
    explicit Failed(std::size_t i) : std::runtime_error("index " + std::to_string(i)), index(i) {}
    std::size_t index;
};

TEST(Executor, EveryIndexRunsExactlyOnce) {
    for (unsigned threads : {0u, 1u, 2u, 3u, 8u}) {
        for (std::size_t count : {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{2000}}) {
            std::vector<std::atomic<int>> runs(count);
            const bool all = parallel_for(
                count, [&](std::size_t i) { ++runs[i]; }, with_threads(threads));
            EXPECT_TRUE(all);
            for (std::size_t i = 0; i < count; ++i)
                ASSERT_EQ(runs[i].load(), 1) << "index " << i << " of " << count << " on " << threads;
        }
    }
}

TEST(Executor, ZeroThreadsIsTheHardwareConcurrency) {
    EXPECT_EQ(resolve_threads(0), std::max(1u, std::thread::hardware_concurrency()));
    EXPECT_EQ(resolve_threads(3), 3u);
}

TEST(Executor, OneThreadRunsInlineInOrder) {
    std::vector<std::size_t> order;
    std::vector<std::thread::id> where;
    parallel_for(
        50,
        [&](std::size_t i) {
            order.push_back(i);  // no lock: the caller's thread alone runs the bodies
            where.push_back(std::this_thread::get_id());
        },
        with_threads(1));
    ASSERT_EQ(order.size(), 50u);
    for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
    for (const auto& id : where) EXPECT_EQ(id, std::this_thread::get_id());
}

TEST(Executor, TheCallerWorksAlongsideItsThreads) {
    // Without a supervisor the calling thread is one of the `threads`: with 2 threads and bodies
    // that wait for each other, both threads must be in a body at once.
    std::atomic<int> inside{0};
    std::atomic<bool> met{false};
    std::vector<std::thread::id> where(2);
    parallel_for(
        2,
        [&](std::size_t i) {
            where[i] = std::this_thread::get_id();
            ++inside;
            const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
            while (inside.load() < 2 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
            if (inside.load() == 2) met = true;
        },
        with_threads(2));
    EXPECT_TRUE(met);
    EXPECT_NE(where[0], where[1]);
    EXPECT_TRUE(where[0] == std::this_thread::get_id() || where[1] == std::this_thread::get_id());
}

TEST(Executor, TheLowestFailedIndexIsRethrown) {
    for (unsigned threads : {1u, 2u, 4u}) {
        // Indices 700, 300 and 301 fail; 700 may well fail first in time on several threads.
        std::vector<std::atomic<int>> runs(1000);
        try {
            parallel_for(
                runs.size(),
                [&](std::size_t i) {
                    ++runs[i];
                    if (i == 700) throw Failed(i);
                    if (i == 300 || i == 301) {
                        std::this_thread::sleep_for(std::chrono::milliseconds(20));
                        throw Failed(i);
                    }
                },
                with_threads(threads));
            FAIL() << "no exception on " << threads << " threads";
        } catch (const Failed& e) {
            EXPECT_EQ(e.index, 300u) << "on " << threads << " threads";
        }
        // Every index below the failure ran (those a plain loop would have run), each once.
        for (std::size_t i = 0; i < 300; ++i) ASSERT_EQ(runs[i].load(), 1) << i;
        for (const auto& r : runs) ASSERT_LE(r.load(), 1);
        if (threads == 1) {
            // Inline: nothing after the failing index.
            for (std::size_t i = 301; i < runs.size(); ++i) ASSERT_EQ(runs[i].load(), 0) << i;
        }
    }
}

TEST(Executor, AFailureStartsNoFurtherIndex) {
    // Index 0 fails at once; the other thread may be in one body, and takes no index after it
    // has seen the failure: far fewer than the 100000 run.
    std::atomic<std::size_t> ran{0};
    EXPECT_THROW(parallel_for(
                     100000,
                     [&](std::size_t i) {
                         if (i == 0) throw std::logic_error("zero");
                         ++ran;
                         std::this_thread::sleep_for(std::chrono::microseconds(200));
                     },
                     with_threads(2)),
                 std::logic_error);
    EXPECT_LT(ran.load(), 1000u);
}

TEST(Executor, ANonStandardExceptionPropagates) {
    EXPECT_THROW(parallel_for(3,
                              [](std::size_t i) {
                                  if (i == 1) throw 42;
                              }),
                 int);
}

TEST(Executor, CancellationStopsEarly) {
    // One thread: `cancelled` is asked before each index, so exactly the indices before it turned
    // true ran.
    std::size_t ran = 0;
    ParallelOptions one = with_threads(1);
    one.cancelled = [&] { return ran == 5; };
    EXPECT_FALSE(parallel_for(
        100, [&](std::size_t) { ++ran; }, one));
    EXPECT_EQ(ran, 5u);

    // Several threads, cancelled from inside a body: the run returns false having started far
    // fewer than all, each at most once.
    std::atomic<bool> cancel{false};
    std::vector<std::atomic<int>> runs(20000);
    ParallelOptions many = with_threads(4);
    many.cancelled = [&] { return cancel.load(); };
    const bool all = parallel_for(
        runs.size(),
        [&](std::size_t i) {
            ++runs[i];
            if (i == 50) cancel = true;
            std::this_thread::sleep_for(std::chrono::microseconds(100));
        },
        many);
    EXPECT_FALSE(all);
    std::size_t started = 0;
    for (const auto& r : runs) {
        ASSERT_LE(r.load(), 1);
        started += static_cast<std::size_t>(r.load());
    }
    EXPECT_GE(started, 51u);
    EXPECT_LT(started, 2000u);
}

TEST(Executor, ASupervisorRunsOnTheCallingThreadWhileThreadsRunTheBodies) {
    for (unsigned threads : {1u, 3u}) {
        const auto caller = std::this_thread::get_id();
        std::atomic<bool> body_on_caller{false};
        std::vector<std::atomic<int>> runs(200);
        bool supervised_on_caller = false;
        std::size_t seen_done = 0;
        ParallelOptions o = with_threads(threads);
        o.supervise = [&](const ParallelRun& run) {
            supervised_on_caller = std::this_thread::get_id() == caller;
            while (!run.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
            seen_done = run.done();
        };
        EXPECT_TRUE(parallel_for(
            runs.size(),
            [&](std::size_t i) {
                ++runs[i];
                if (std::this_thread::get_id() == caller) body_on_caller = true;
            },
            o));
        EXPECT_TRUE(supervised_on_caller);
        EXPECT_FALSE(body_on_caller) << "with " << threads << " threads";
        EXPECT_EQ(seen_done, runs.size());
        for (const auto& r : runs) ASSERT_EQ(r.load(), 1);
    }
}

TEST(Executor, ASupervisorSeesAFailedRunFinishAndTheFailureIsRethrown) {
    ParallelOptions o = with_threads(2);
    bool finished = false;
    o.supervise = [&](const ParallelRun& run) {
        while (!run.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        finished = true;
    };
    EXPECT_THROW(parallel_for(
                     1000,
                     [](std::size_t i) {
                         if (i == 3) throw Failed(i);
                     },
                     o),
                 Failed);
    EXPECT_TRUE(finished);
}

TEST(Executor, ASupervisorsExceptionStopsTheRunAndIsRethrown) {
    std::atomic<std::size_t> ran{0};
    ParallelOptions o = with_threads(2);
    o.supervise = [](const ParallelRun&) { throw std::runtime_error("supervisor"); };
    EXPECT_THROW(parallel_for(
                     100000,
                     [&](std::size_t) {
                         ++ran;
                         std::this_thread::sleep_for(std::chrono::microseconds(200));
                     },
                     o),
                 std::runtime_error);
    EXPECT_LT(ran.load(), 1000u);
}

}  // namespace
