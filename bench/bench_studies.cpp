// Studies (docs/studies.md): a 20 x 20 Earth -> Mars window of `patch` cases with a given control
// (target: under 30 s on this 2-core machine) and the corridor of the Rosetta arrival (under
// 2 s), both in-process on 2 threads as `aga run` runs them. Figures in docs/performance.md.
#include <benchmark/benchmark.h>

#include <fstream>

#include "aga/api/job.hpp"

namespace {
aga::api::json example(const char* name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    return aga::api::json::parse(in);
}

void run(benchmark::State& state, const char* name) {
    const auto job = example(name);
    aga::api::JobContext ctx;
    ctx.threads = 2;
    aga::api::run_job(example("patch_rosetta_mars.json"));  // the waverider database, built once per process
    for (auto _ : state) benchmark::DoNotOptimize(aga::api::run_job(job, ctx));
}
void BM_WindowEarthMars20x20(benchmark::State& s) { run(s, "sweep_window_earth_mars.json"); }
void BM_CorridorRosetta(benchmark::State& s) { run(s, "corridor_rosetta_mars.json"); }
}  // namespace

BENCHMARK(BM_WindowEarthMars20x20)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_CorridorRosetta)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
