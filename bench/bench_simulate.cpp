// Google Benchmark: one Mars pass (RKF7(8), tolerance 1e-10, guidance interval 0.25 s) and the
// equations of motion alone. Figures and the machine are recorded in docs/performance.md.
#include <benchmark/benchmark.h>

#include <fstream>
#include <numbers>

#include "aga/api/simulate_spec.hpp"

namespace {

aga::api::SimulateSpec load(const char* name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    const auto job = aga::api::json::parse(in);
    return aga::api::read_simulate_spec(job["spec"], {});
}

void BM_MarsPass(benchmark::State& state) {
    aga::api::SimulateSpec spec = load("mars_long_pass.json");
    spec.settings.record_trajectory = state.range(0) != 0;
    long evals = 0;
    double duration = 0.0;
    const aga::PassModels models = aga::api::build_pass_models(spec);
    for (auto _ : state) {
        auto controller = aga::api::make_controller(spec.control, spec.settings, models);
        const auto r = aga::simulate(spec.settings, models, *controller);
        evals = r.summary.function_evaluations;
        duration = r.summary.duration_s;
        benchmark::DoNotOptimize(r.final_state.data());
    }
    state.counters["evaluations"] = static_cast<double>(evals);
    state.counters["pass_s"] = duration;
    state.counters["evals_per_600s"] = static_cast<double>(evals) * 600.0 / duration;
    // Seconds per evaluation (printed with an SI prefix, e.g. 120n).
    state.counters["time_per_eval"] =
        benchmark::Counter(static_cast<double>(evals),
                           benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MarsPass)->Arg(1)->Arg(0)->ArgName("record")->Unit(benchmark::kMillisecond);

void BM_EquationsOfMotion(benchmark::State& state) {
    aga::api::SimulateSpec spec = load("mars_long_pass.json");
    const aga::Dynamics dyn(spec.settings, aga::api::build_pass_models(spec));
    aga::State y = spec.settings.initial_state;
    y.head<3>() *= (spec.settings.body.radius_m + 60e3) / y.head<3>().norm();  // inside the atmosphere
    const aga::ControlCommand cmd{std::numbers::pi, 0.0, 0.0};
    for (auto _ : state) {
        benchmark::DoNotOptimize(dyn.derivative(0.0, y, cmd));
    }
}
BENCHMARK(BM_EquationsOfMotion);

}  // namespace

BENCHMARK_MAIN();
