// The `patch` job end to end through the API (validation, targeting, GA and AGA passes,
// heliocentric patching): the target is under 50 ms with a given control (docs/patch.md,
// "Performance").
//   BM_PatchRosetta...         the model cached (a daemon's second job on the same vehicle)
//   BM_PatchRosettaColdModel   the process-wide waverider cache cleared before every run: what
//                              `aga run` pays (mesh, properties, the database cells the passes
//                              read; target: the whole run <= 30 ms, docs/performance.md,
//                              "Start-up")
//   BM_WaveriderAllCells       the same model with every database cell computed (what a table
//                              filled up front costs, as the aerodb job fills it)
#include <benchmark/benchmark.h>

#include <fstream>

#include "aga/aero/waverider_aerodynamics.hpp"
#include "aga/api/aero_json.hpp"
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
void BM_PatchRosettaColdModel(benchmark::State& state) {
    const auto job = example("patch_rosetta_mars.json");
    for (auto _ : state) {
        aga::api::waverider_cache().clear();
        benchmark::DoNotOptimize(aga::api::run_job(job));
    }
}
void BM_WaveriderAllCells(benchmark::State& state) {
    const auto job = example("patch_rosetta_mars.json");
    const auto& aero = job["spec"]["vehicle"]["aerodynamics"];
    for (auto _ : state) {
        aga::api::waverider_cache().clear();
        const auto w = aga::api::parse_waverider_aerodynamics(aero, "spec.vehicle.aerodynamics", {});
        w.waverider->complete_tables();
        benchmark::DoNotOptimize(w.waverider->continuum().cl.data());
    }
}
void BM_PatchRosettaVinf(benchmark::State& s) { run(s, "patch_rosetta_mars_vinf.json"); }
void BM_PatchUlysses(benchmark::State& s) { run(s, "patch_ulysses_jupiter.json"); }
// The optimised altitude-hold AGAs (the examples the optimisations return).
void BM_PatchRosettaAga(benchmark::State& s) { run(s, "patch_rosetta_mars_aga.json"); }
void BM_PatchUlyssesAga(benchmark::State& s) { run(s, "patch_ulysses_jupiter_aga.json"); }
// The embedded optimisation itself (SADE, 2 islands, 8,080 passes): one run per iteration.
void BM_PatchRosettaOptimise(benchmark::State& s) {
    aga::api::run_job(example("patch_rosetta_mars_aga.json"));  // the same waverider database, built once
    const auto job = example("patch_rosetta_mars_optimize.json");
    for (auto _ : s) benchmark::DoNotOptimize(aga::api::run_job(job));
    s.counters["passes_per_s"] =
        benchmark::Counter(8080.0 * static_cast<double>(s.iterations()), benchmark::Counter::kIsRate);
}
}  // namespace

BENCHMARK(BM_PatchRosetta)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchRosettaColdModel)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WaveriderAllCells)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchRosettaVinf)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchUlysses)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchRosettaAga)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchUlyssesAga)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PatchRosettaOptimise)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_MAIN();
