// Google Benchmark: the integration method chosen by evidence (docs/performance.md, "The method
// chosen by evidence"). For each guidance law (constant bank, interpolated bank nodes, altitude
// hold, drag tracking) and each method in the code, one Mars pass at the default tolerance 1e-10
// with free steps: its time, its evaluations and its error against a tight reference (RKF7(8),
// tolerance 1e-13, the same steps scheme) in V-inf+ (m/s), velocity bending delta (deg) and the
// heat load (relative). docs/performance.md states the accuracy asked for and the choice these
// figures made.
#include <benchmark/benchmark.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <string>

#include "aga/api/simulate_spec.hpp"

namespace {

using aga::api::json;

// The Mars pass of examples/montecarlo_mars_drag_tracking.json (9 km/s, -11.5 deg) with one law.
json pass_spec(const std::string& law) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_drag_tracking.json");
    json spec = json::parse(in)["spec"];
    for (const char* k : {"samples", "seed", "dispersions"}) spec.erase(k);
    if (law == "constant") spec["control"] = {{"type", "constant"}, {"bank_deg", 110.0}};
    if (law == "nodes")
        spec["control"] = {{"type", "nodes"}, {"bank_deg", {60.0, 90.0, 130.0, 160.0, 120.0, 80.0}}};
    if (law == "altitude_hold")
        spec["control"] = {{"type", "altitude_hold"},        {"altitude_m", 40000.0},
                           {"natural_frequency_rad_s", 0.1}, {"damping", 0.7},
                           {"exit_bank_deg", 0.0},           {"exit_theta_deg", 60.0}};
    return spec;
}

aga::SimulationResult fly(const std::string& law, const std::string& method, double tol) {
    json spec = pass_spec(law);
    spec["integrator"].erase("method");
    spec["integrator"]["tolerance"] = tol;
    aga::api::SimulateSpec s = aga::api::read_simulate_spec(spec, {});
    // Set in the core's settings (whatever the spec reader offers).
    s.settings.integrator.method = aga::integrator_method_from_name(method).value();
    s.settings.record_trajectory = false;
    const aga::PassModels models = aga::api::build_pass_models(s);
    auto c = aga::api::make_controller(s.control, s.settings, models);
    return aga::simulate(s.settings, models, *c);
}

const aga::PassSummary& reference(const std::string& law) {
    static std::map<std::string, aga::PassSummary> refs;
    auto it = refs.find(law);
    if (it == refs.end()) it = refs.emplace(law, fly(law, "rkf78", 1e-13).summary).first;
    return it->second;
}

const char* laws[] = {"constant", "nodes", "altitude_hold", "drag_tracking"};
const char* methods[] = {"rkf45", "rkf56", "rkf78", "rk87dp", "rk4"};

void BM_Method(benchmark::State& state) {
    const std::string law = laws[state.range(0)], method = methods[state.range(1)];
    const aga::PassSummary& ref = reference(law);
    aga::PassSummary sum;
    for (auto _ : state) {
        sum = fly(law, method, 1e-10).summary;
        benchmark::DoNotOptimize(sum.duration_s);
    }
    state.SetLabel(law + " " + method);
    state.counters["evaluations"] = static_cast<double>(sum.function_evaluations);
    state.counters["dvinf_mps"] = std::abs(sum.conic_out.v_inf_mps - ref.conic_out.v_inf_mps);
    state.counters["ddelta_deg"] =
        std::abs(sum.velocity_bending_rad - ref.velocity_bending_rad) * 180.0 / std::numbers::pi;
    state.counters["dheat_rel"] = std::abs(sum.heat_load_j_m2 / ref.heat_load_j_m2 - 1.0);
    state.counters["ref_evaluations"] = static_cast<double>(ref.function_evaluations);
}
BENCHMARK(BM_Method)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2, 3, 4}})
    ->ArgNames({"law", "method"})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
