// Google Benchmark: a sweep-like set of 1,000 constant-bank passes (examples/mars_9kms.json with
// the entry flight-path angle varied, RKF4(5) at the spec's tolerance 1e-10, no trajectory kept:
// a sweep case) flown by the scalar pass (simulate, one by one), by the lanes (simulate_batch, one
// thread; AVX2 where the CPU has it, and the baseline instruction set), and by the Boost.odeint
// Dormand-Prince 5(4) peer of bench_peer.cpp (odeint_peer.hpp) at the same tolerance. The
// counter `passes_per_s` is passes per CPU second. Figures and the command: docs/performance.md,
// "Passes in lanes".
#include <benchmark/benchmark.h>

#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "aga/api/simulate_spec.hpp"
#include "aga/batch.hpp"
#include "aga/control.hpp"
#include "aga/flight_parameters.hpp"
#include "odeint_peer.hpp"

namespace {

using aga::api::json;
constexpr double deg = std::numbers::pi / 180.0;

struct Sweep {
    aga::api::PreparedPass pass;
    std::vector<aga::BatchCase> cases;
    aga_peer::Model peer;
};

const Sweep& sweep() {
    static const Sweep s = [] {
        std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
        json spec = json::parse(in)["spec"];
        spec["integrator"]["method"] = "rkf45";
        aga::api::SimulateSpec read = aga::api::read_simulate_spec(spec, {});
        read.settings.record_trajectory = false;
        Sweep w{aga::api::prepare_pass(read, aga::api::ValidationContext{}), {}, {}};
        const aga::SimulationSettings& st = w.pass.spec.settings;
        const auto& c = std::get<aga::guidance::ConstantBankSettings>(w.pass.spec.control);
        const aga::BodyConstants& b = st.body;
        // Entry angles -10.4 to -11.2 deg: every pass leaves the atmosphere.
        for (int i = 0; i < 1000; ++i) {
            aga::FlightParameters fp =
                aga::flight_parameters(st.initial_state, 0.0, b.rotation_rate_rad_s, b.radius_m);
            fp.flight_path_angle_rad = (-10.4 - 0.8 * i / 999.0) * deg;
            w.cases.push_back({aga::inertial_state(fp, 0.0, b.rotation_rate_rad_s, b.radius_m),
                               {c.bank_rad, c.alpha_rad, 0.0}});
        }
        aga_peer::Model& m = w.peer;
        m.mu = b.mu_m3_s2;
        m.j2 = st.perturbations.j2 ? b.j2 : 0.0;
        m.j2_radius = b.equatorial_radius_m;
        m.radius = b.radius_m;
        m.omega = b.rotation_rate_rad_s;
        m.rho0 = st.atmosphere.exponential.rho0_kg_m3 * st.atmosphere.density_scale;
        m.h0 = st.atmosphere.exponential.h0_m;
        m.scale_height = st.atmosphere.exponential.scale_height_m;
        m.area_over_mass = st.vehicle.reference_area_m2 / st.vehicle.mass_kg;
        const auto& k = std::get<aga::ConstantAerodynamicsSettings>(st.vehicle.aerodynamics);
        m.cl = k.cl * st.vehicle.cl_scale;
        m.cd = k.cd * st.vehicle.cd_scale;
        m.bank = c.bank_rad;
        return w;
    }();
    return s;
}

void report(benchmark::State& state, long exited, long evaluations) {
    const auto n = static_cast<double>(sweep().cases.size());
    state.counters["passes_per_s"] =
        benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["evaluations_per_pass"] = static_cast<double>(evaluations) / n;
    if (exited != static_cast<long>(n))
        state.SkipWithError(("only " + std::to_string(exited) + " passes left the atmosphere").c_str());
}

void BM_SweepScalar(benchmark::State& state) {
    const Sweep& w = sweep();
    long exited = 0, evals = 0;
    for (auto _ : state) {
        exited = evals = 0;
        for (const aga::BatchCase& c : w.cases) {
            aga::SimulationSettings s = w.pass.spec.settings;
            s.initial_state = c.initial_state;
            aga::ConstantController ctl(c.command);
            const aga::SimulationResult r = aga::simulate(s, w.pass.models, ctl);
            exited += r.summary.exit_reason == aga::ExitReason::exited_atmosphere;
            evals += r.summary.function_evaluations;
        }
    }
    report(state, exited, evals);
}

void lanes(benchmark::State& state, aga::LaneIsa isa) {
    const Sweep& w = sweep();
    if (!aga::lane_support(w.pass.spec.settings, w.pass.models).empty()) {
        state.SkipWithError("the model is not flown in lanes");
        return;
    }
    if (isa == aga::LaneIsa::avx2 && aga::lane_isa() != aga::LaneIsa::avx2) {
        state.SkipWithError("no AVX2 on this CPU");
        return;
    }
    long exited = 0, evals = 0;
    for (auto _ : state) {
        const auto r = aga::simulate_batch(w.pass.spec.settings, w.pass.models, w.cases,
                                           {.threads = 1, .block_cases = 1000, .isa = isa});
        exited = evals = 0;
        for (const auto& x : r) {
            exited += x.summary.exit_reason == aga::ExitReason::exited_atmosphere;
            evals += x.summary.function_evaluations;
        }
    }
    report(state, exited, evals);
}
void BM_SweepLanesAvx2(benchmark::State& state) { lanes(state, aga::LaneIsa::avx2); }
void BM_SweepLanesBaseline(benchmark::State& state) { lanes(state, aga::LaneIsa::baseline); }

void BM_SweepPeerDopri5(benchmark::State& state) {
    const Sweep& w = sweep();
    long exited = 0, evals = 0;
    for (auto _ : state) {
        exited = evals = 0;
        for (const aga::BatchCase& c : w.cases) {
            const aga::State& y = c.initial_state;
            const auto r = aga_peer::fly_dopri5(w.peer, {y[0], y[1], y[2], y[3], y[4], y[5]}, 1e-10, 5000.0);
            exited += r.exited;
            evals += static_cast<long>(r.evaluations);
            benchmark::DoNotOptimize(r.y.data());
        }
    }
    report(state, exited, evals);
}

}  // namespace

BENCHMARK(BM_SweepScalar)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepLanesAvx2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepLanesBaseline)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepPeerDopri5)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
