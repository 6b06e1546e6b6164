// Google Benchmark: the chapter-7 planner and the chapter-9 Monte Carlo on this machine.
//   BM_PlannerGeneration       one MOEA/D generation of 100 trajectories (10 nodes, Mars 9 km/s)
//   BM_PlannerIslands/N        10 generations of population 100 on N thread islands (speed-up)
//   BM_PlannerFullRun          population 100, 10 nodes, 300 generations, 4 seeds (minutes:
//                              run it alone with --benchmark_filter=FullRun)
//   BM_MonteCarlo1000          1,000 drag-tracking samples with dispersions
// Figures are recorded in docs/guidance.md.
#include <benchmark/benchmark.h>

#include <fstream>
#include <numbers>
#include <string>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/planning/planner.hpp"

namespace {

using aga::api::json;

json mars_9kms() {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    return json::parse(in);
}

// method: the example's RKF7(8) (as before issue 17), or "rkf45", the default chosen by evidence.
aga::planning::PlannerSettings planner(std::size_t generations, std::size_t islands,
                                       const std::string& method = "rkf78") {
    json spec = mars_9kms()["spec"];
    spec.erase("control");
    spec["integrator"]["method"] = method;
    aga::planning::PlannerSettings p;
    p.simulation = aga::api::read_simulate_spec(spec, "spec", false).settings;
    p.nodes = 10;
    p.population = 100;
    p.neighbourhood = 20;
    p.generations = generations;
    p.fpa_min_rad = -14.0 * std::numbers::pi / 180;
    p.fpa_max_rad = -10.0 * std::numbers::pi / 180;
    p.objectives = {{aga::planning::Objective::Kind::max_atmospheric_bending},
                    {aga::planning::Objective::Kind::min_inclination_error}};
    p.seeds.clear();
    for (std::size_t i = 0; i < islands; ++i) p.seeds.push_back(static_cast<unsigned>(1 + i));
    return p;
}

void run_planner(benchmark::State& state, std::size_t generations, std::size_t islands,
                 const std::string& method = "rkf78") {
    const auto p = planner(generations, islands, method);
    long evals = 0;
    for (auto _ : state) {
        const auto r = aga::planning::plan(p);
        evals = r.evaluations;
        benchmark::DoNotOptimize(r.chosen.fitness.data());
    }
    state.counters["evaluations"] = static_cast<double>(evals);
    state.counters["evaluations_per_s"] =
        benchmark::Counter(static_cast<double>(evals), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_PlannerGeneration(benchmark::State& state) { run_planner(state, 1, 1); }
BENCHMARK(BM_PlannerGeneration)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
void BM_PlannerGenerationRkf45(benchmark::State& state) { run_planner(state, 1, 1, "rkf45"); }
BENCHMARK(BM_PlannerGenerationRkf45)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_PlannerIslands(benchmark::State& state) {
    run_planner(state, 10, static_cast<std::size_t>(state.range(0)));
}
BENCHMARK(BM_PlannerIslands)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_PlannerFullRun(benchmark::State& state) { run_planner(state, 300, 4); }
BENCHMARK(BM_PlannerFullRun)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
void BM_PlannerFullRunRkf45(benchmark::State& state) { run_planner(state, 300, 4, "rkf45"); }
BENCHMARK(BM_PlannerFullRunRkf45)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_MonteCarlo1000(benchmark::State& state) {
    json job = mars_9kms();
    job["type"] = "montecarlo";
    const json ref = {{"type", "nodes"},
                      {"bank_deg", {110, 110, 110, 110, 110, 110}},
                      {"reversal", {{"threshold_deg", 1.0}}}};
    job["spec"]["control"] = {{"type", "drag_tracking"}, {"reference", ref}};
    job["spec"]["initial_state"]["flight_path_angle_deg"] = -11.5;
    job["spec"]["samples"] = 1000;
    job["spec"]["keep_samples"] = false;
    job["spec"]["dispersions"] = {{"flight_path_angle_deg", 0.1},
                                  {"velocity_mps", 10.0},
                                  {"density_scale", 0.1},
                                  {"cl_scale", 0.05},
                                  {"cd_scale", 0.05}};
    for (auto _ : state) {
        const auto out = aga::api::run_job(job);
        benchmark::DoNotOptimize(out.result);
    }
    state.counters["samples_per_s"] =
        benchmark::Counter(1000.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_MonteCarlo1000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
