// Monte Carlo and sweeps (figures and targets in docs/performance.md, "Monte Carlo and sweeps"):
// - BM_MonteCarloMars/N: the guided Mars Monte Carlo of examples/montecarlo_mars_drag_tracking.json
//   (drag tracking, five dispersions) with N samples on 2 threads, samples not kept, as `aga run`
//   runs it (target: 10,000 samples in 15 s on the 2 cores).
// - BM_SweepOverheadPerCase/N: a sweep of N `sleep` cases of 0 s (no physics), in-process on 2
//   threads: what a case costs beyond its physics (expansion, validation, running, tabulating;
//   target 1 ms). The store's share of a case is bench_store's BM_StoreTaskCycle.
// Built the same against main's libraries for the A/B (the source uses only the public job API).
#include <benchmark/benchmark.h>

#include <fstream>

#include "aga/api/job.hpp"

namespace {

aga::api::json example(const char* name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    return aga::api::json::parse(in);
}

void BM_MonteCarloMars(benchmark::State& state) {
    auto job = example("montecarlo_mars_drag_tracking.json");
    job["spec"]["samples"] = state.range(0);
    job["spec"]["threads"] = 2;
    job["spec"]["keep_samples"] = false;
    aga::api::JobContext ctx;
    ctx.threads = 2;
    for (auto _ : state) benchmark::DoNotOptimize(aga::api::run_job(job, ctx));
    state.SetItemsProcessed(state.iterations() * state.range(0));
}

void BM_SweepOverheadPerCase(benchmark::State& state) {
    const auto n = state.range(0);
    aga::api::json values = aga::api::json::array();
    for (long i = 0; i < n; ++i) values.push_back(0.0);
    const aga::api::json job = {{"type", "sweep"},
                                {"spec",
                                 {{"base", {{"type", "sleep"}, {"spec", {{"seconds", 0.0}}}}},
                                  {"axes", {{{"path", "seconds"}, {"values", values}}}},
                                  {"outputs", {"summary.slept_s"}}}}};
    aga::api::JobContext ctx;
    ctx.threads = 2;
    for (auto _ : state) benchmark::DoNotOptimize(aga::api::run_job(job, ctx));
    state.SetItemsProcessed(state.iterations() * n);
}

}  // namespace

BENCHMARK(BM_MonteCarloMars)->Arg(20)->Arg(1000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_SweepOverheadPerCase)->Arg(400)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
