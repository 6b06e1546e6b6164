// Google Benchmark: constant-bank skip-out passes at Mars, Earth and Venus flown by the project
// (through the job layer's fly_pass, as a sweep case or a Monte Carlo sample is) and by a plain
// Boost.odeint peer of the same equations (bench/odeint_peer.hpp), in one binary. For each pass
// and code: CPU per pass, evaluations of the equations of motion, and the error of the exit state,
// V-inf out and bending against a reference flown at tolerance 1e-12 by RKF7(8) of the same code
// (and against the other code's reference). Figures and the command: docs/performance.md.
#include <benchmark/benchmark.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"
#include "odeint_peer.hpp"

namespace {

using aga::api::json;

struct Case {
    std::string name;
    json spec;
};

json example_spec(const char* file) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + file);
    return json::parse(in)["spec"];
}

// The pass of examples/mars_9kms.json moved to another body, entry and bank.
json moved(const char* body, double altitude_m, double speed_mps, double fpa_deg, double bank_deg) {
    json s = example_spec("mars_9kms.json");
    s["body"] = body;
    s["initial_state"]["altitude_m"] = altitude_m;
    s["initial_state"]["velocity_mps"] = speed_mps;
    s["initial_state"]["flight_path_angle_deg"] = fpa_deg;
    s["control"]["bank_deg"] = bank_deg;
    return s;
}

// Skip-out passes (each leaves the atmosphere on a hyperbola): three example entries at Mars, and
// entries at Earth and Venus chosen for this comparison only (a scan of entry angles for passes
// that leave the atmosphere after a real deceleration, 0.7-4.7 g; not tuned on either code).
const std::vector<Case>& cases() {
    static const std::vector<Case> c = {
        {"mars_8kms", example_spec("mars_8kms.json")},
        {"mars_long_pass", example_spec("mars_long_pass.json")},
        {"mars_10kms", example_spec("mars_10kms.json")},
        {"earth_12kms_down", moved("Earth", 150e3, 12000.0, -5.0, 180.0)},
        {"earth_13kms_up", moved("Earth", 120e3, 13000.0, -4.5, 0.0)},
        {"venus_11kms_up", moved("Venus", 350e3, 11000.0, -7.0, 0.0)},
        {"venus_13kms_down", moved("Venus", 350e3, 13000.0, -7.0, 180.0)},
    };
    return c;
}

aga::api::SimulateSpec read(const json& spec, const char* method, double tol) {
    json s = spec;
    s["integrator"]["method"] = method;
    s["integrator"]["tolerance"] = tol;
    aga::api::SimulateSpec r = aga::api::read_simulate_spec(s, {});
    r.settings.record_trajectory = false;  // as a sweep case or a Monte Carlo sample
    return r;
}

// The peer's model from the same spec: the body's constants and the spec's vehicle and bank.
aga_peer::Model peer_model(const json& spec) {
    const aga::api::SimulateSpec s = read(spec, "rkf78", 1e-10);
    const aga::BodyConstants& b = s.settings.body;
    aga_peer::Model m;
    m.mu = b.mu_m3_s2;
    m.j2 = s.settings.perturbations.j2 ? b.j2 : 0.0;
    m.j2_radius = b.equatorial_radius_m;
    m.radius = b.radius_m;
    m.omega = b.rotation_rate_rad_s;
    m.rho0 = b.atmosphere.rho0_kg_m3;
    m.h0 = b.atmosphere.h0_m;
    m.scale_height = b.atmosphere.scale_height_m;
    m.area_over_mass = s.settings.vehicle.reference_area_m2 / s.settings.vehicle.mass_kg;
    m.cl = spec["vehicle"]["aerodynamics"]["cl"].get<double>() * s.settings.vehicle.cl_scale;
    m.cd = spec["vehicle"]["aerodynamics"]["cd"].get<double>() * s.settings.vehicle.cd_scale;
    m.bank = spec["control"]["bank_deg"].get<double>() * std::numbers::pi / 180.0;
    return m;
}

aga_peer::State to_peer(const aga::State& s) { return {s[0], s[1], s[2], s[3], s[4], s[5]}; }

struct Outcome {
    aga_peer::State y{};
    long evaluations = 0;
    bool exited = false;
};

Outcome fly_aga(aga::api::PreparedPass& pass) {
    const aga::SimulationResult r = aga::api::fly_pass(pass, {});
    return {to_peer(r.final_state), r.summary.function_evaluations,
            r.summary.exit_reason == aga::ExitReason::exited_atmosphere};
}

enum class Code { aga_rkf45, aga_rkf78, peer_dopri5, peer_rkf78 };

Outcome fly(Code code, const Case& c, double tol) {
    const double max_time = 5000.0;
    switch (code) {
        case Code::aga_rkf45: {
            auto s = aga::api::prepare_pass(read(c.spec, "rkf45", tol), aga::api::ValidationContext{});
            return fly_aga(s);
        }
        case Code::aga_rkf78: {
            auto s = aga::api::prepare_pass(read(c.spec, "rkf78", tol), aga::api::ValidationContext{});
            return fly_aga(s);
        }
        case Code::peer_dopri5:
        case Code::peer_rkf78: {
            const auto s = read(c.spec, "rkf78", tol);
            const auto m = peer_model(c.spec);
            const auto y0 = to_peer(s.settings.initial_state);
            const auto r = code == Code::peer_dopri5 ? aga_peer::fly_dopri5(m, y0, tol, max_time)
                                                     : aga_peer::fly_rkf78(m, y0, tol, max_time);
            return {r.y, static_cast<long>(r.evaluations), r.exited};
        }
    }
    return {};
}

// The references at 1e-12, once per case: the project's RKF7(8) and the peer's.
struct References {
    Outcome aga, peer;
};
const References& references(int i) {
    static std::map<int, References> refs;
    auto it = refs.find(i);
    if (it == refs.end())
        it = refs.emplace(i, References{fly(Code::aga_rkf78, cases()[i], 1e-12),
                                        fly(Code::peer_rkf78, cases()[i], 1e-12)})
                 .first;
    return it->second;
}

struct Errors {
    double position_m = 0.0, velocity_mps = 0.0, v_inf_mps = 0.0, bending_rad = 0.0;
};
Errors errors(double mu, const aga_peer::State& y0, const aga_peer::State& y, const aga_peer::State& ref) {
    Errors e;
    e.position_m = std::hypot(y[0] - ref[0], y[1] - ref[1], y[2] - ref[2]);
    e.velocity_mps = std::hypot(y[3] - ref[3], y[4] - ref[4], y[5] - ref[5]);
    e.v_inf_mps = std::abs(aga_peer::asymptotes(mu, y).v_inf - aga_peer::asymptotes(mu, ref).v_inf);
    e.bending_rad = std::abs(aga_peer::bending(mu, y0, y) - aga_peer::bending(mu, y0, ref));
    return e;
}

void run(benchmark::State& state, Code code, double tol = 1e-10) {
    const int i = static_cast<int>(state.range(0));
    const Case& c = cases()[i];
    state.SetLabel(c.name);
    // What each iteration reads (outside the timed loop for the peer, whose model is built once;
    // for the project the spec is read and its models built once, each pass flown through fly_pass).
    auto spec = read(c.spec, code == Code::aga_rkf45 ? "rkf45" : "rkf78", tol);
    aga::api::PreparedPass pass = aga::api::prepare_pass(spec, aga::api::ValidationContext{});
    const auto m = peer_model(c.spec);
    const auto y0 = to_peer(spec.settings.initial_state);
    Outcome o;
    for (auto _ : state) {
        switch (code) {
            case Code::aga_rkf45:
            case Code::aga_rkf78: {
                o = fly_aga(pass);  // fly_pass sets only the (empty) cancel poll in it
                break;
            }
            case Code::peer_dopri5: {
                const auto r = aga_peer::fly_dopri5(m, y0, tol, 5000.0);
                o = {r.y, static_cast<long>(r.evaluations), r.exited};
                break;
            }
            case Code::peer_rkf78: {
                const auto r = aga_peer::fly_rkf78(m, y0, tol, 5000.0);
                o = {r.y, static_cast<long>(r.evaluations), r.exited};
                break;
            }
        }
        benchmark::DoNotOptimize(o.y.data());
    }
    if (!o.exited) {
        state.SkipWithError("the pass did not leave the atmosphere");
        return;
    }
    const References& ref = references(i);
    // The two references (each code's RKF7(8) at 1e-12) must agree, or the codes do not fly the
    // same pass (a smoke test fails on this error): 1 cm, 1e-5 m/s and 1e-6 deg, some thousand
    // times the differences measured, far below what a change of the model would make.
    const Errors refs = errors(m.mu, y0, ref.peer.y, ref.aga.y);
    if (!ref.aga.exited || !ref.peer.exited || !(refs.position_m < 1e-2) || !(refs.v_inf_mps < 1e-5) ||
        !(refs.bending_rad * 180.0 / std::numbers::pi < 1e-6)) {
        state.SkipWithError("the two codes' references disagree");
        return;
    }
    state.counters["ref_dvinf_mps"] = refs.v_inf_mps;
    state.counters["ref_dr_m"] = refs.position_m;
    const bool own_is_aga = code == Code::aga_rkf45 || code == Code::aga_rkf78;
    const Errors own = errors(m.mu, y0, o.y, own_is_aga ? ref.aga.y : ref.peer.y);
    const Errors other = errors(m.mu, y0, o.y, own_is_aga ? ref.peer.y : ref.aga.y);
    state.counters["evals"] = static_cast<double>(o.evaluations);
    state.counters["dr_m"] = own.position_m;
    state.counters["dv_mps"] = own.velocity_mps;
    state.counters["dvinf_mps"] = own.v_inf_mps;
    state.counters["ddelta_deg"] = own.bending_rad * 180.0 / std::numbers::pi;
    // Against the other code's reference: the same equations, so the same error but for the
    // references' own error (docs/performance.md: the project's RKF7(8) at 1e-12 is the more
    // accurate of the two).
    state.counters["dvinf_x_mps"] = other.v_inf_mps;
    state.counters["ddelta_x_deg"] = other.bending_rad * 180.0 / std::numbers::pi;
}

void BM_AgaRkf45(benchmark::State& state) { run(state, Code::aga_rkf45); }
void BM_PeerDopri5(benchmark::State& state) { run(state, Code::peer_dopri5); }
void BM_AgaRkf78(benchmark::State& state) { run(state, Code::aga_rkf78); }
void BM_PeerRkf78(benchmark::State& state) { run(state, Code::peer_rkf78); }

// The peer's Dormand-Prince 5(4) at tighter tolerances (10^-tol), for the work it takes to reach
// the project's accuracy (compare dvinf_x_mps with BM_AgaRkf45's dvinf_mps).
void BM_PeerDopri5Tighter(benchmark::State& state) {
    run(state, Code::peer_dopri5, std::pow(10.0, -static_cast<double>(state.range(1))));
}

void all_cases(benchmark::internal::Benchmark* b) {
    for (int i = 0; i < static_cast<int>(cases().size()); ++i) b->Arg(i);
    b->ArgName("case")->Unit(benchmark::kMicrosecond);
}
void tighter(benchmark::internal::Benchmark* b) {
    for (int i = 0; i < static_cast<int>(cases().size()); ++i)
        for (int tol : {11, 12}) b->Args({i, tol});
    b->ArgNames({"case", "tol"})->Unit(benchmark::kMicrosecond);
}
BENCHMARK(BM_AgaRkf45)->Apply(all_cases);
BENCHMARK(BM_PeerDopri5)->Apply(all_cases);
BENCHMARK(BM_AgaRkf78)->Apply(all_cases);
BENCHMARK(BM_PeerRkf78)->Apply(all_cases);
BENCHMARK(BM_PeerDopri5Tighter)->Apply(tighter);

}  // namespace

BENCHMARK_MAIN();
