// The `patch` job end to end through the API (validation, targeting, GA and AGA passes,
// heliocentric patching): issue 7's target is under 50 ms with a given control.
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
    aga::api::run_job(job);  // builds the waverider database once (cached per process)
    for (auto _ : state) benchmark::DoNotOptimize(aga::api::run_job(job));
}
void BM_PatchRosetta(benchmark::State& s) { run(s, "patch_rosetta_mars.json"); }
void BM_PatchRosettaVinf(benchmark::State& s) { run(s, "patch_rosetta_mars_vinf.json"); }
void BM_PatchUlysses(benchmark::State& s) { run(s, "patch_ulysses_jupiter.json"); }
}  // namespace

BENCHMARK(BM_PatchRosetta)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchRosettaVinf)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchUlysses)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
