// Passes in lanes (aga/batch.hpp, core/src/batch.cpp) against the scalar pass (simulate): the
// lanes' equations in their scalar form are Dynamics::derivative; the kernel's lanes are those
// equations to a few ulp (its exp); every lane's pass equals the scalar pass within bounds derived
// from the tolerance, on the constant-bank examples and on mixed batches whose lanes end at
// different times (refilled) and with lanes on the equations' masked branches; a case's result is the same
// bits whatever its lane, the batch's order, the blocks, the threads and the instruction set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <random>

#include "aga/api/simulate_spec.hpp"
#include "aga/batch.hpp"
#include "aga/control.hpp"
#include "aga/flight_parameters.hpp"
#include "lanes/lane_kernel.hpp"
#include "lanes/lane_setup.hpp"

using namespace aga;
using aga::api::json;

namespace {

constexpr double deg = std::numbers::pi / 180.0;

json example_spec(const std::string& file) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + file);
    return json::parse(in)["spec"];
}

// A constant-bank example flown as a sweep case is: RKF4(5) (the default method) at the spec's
// tolerance, no trajectory kept.
api::PreparedPass prepared(json spec) {
    spec["integrator"]["method"] = "rkf45";
    api::SimulateSpec s = api::read_simulate_spec(spec, {});
    s.settings.record_trajectory = false;
    return api::prepare_pass(s, api::ValidationContext{});
}

ControlCommand command_of(const api::PreparedPass& p) {
    const auto& c = std::get<guidance::ConstantBankSettings>(p.spec.control);
    return {c.bank_rad, c.alpha_rad, 0.0};
}

SimulationResult scalar(const api::PreparedPass& p, const BatchCase& c) {
    SimulationSettings s = p.spec.settings;
    s.initial_state = c.initial_state;
    ConstantController ctl(c.command);
    return simulate(s, p.models, ctl);
}

// Entry states of the example's body: an altitude, speed and flight-path angle, heading 45 deg.
State entry(const api::PreparedPass& p, double altitude_m, double speed_mps, double fpa_deg) {
    const BodyConstants& b = p.spec.settings.body;
    FlightParameters fp;
    fp.radius_m = b.radius_m + altitude_m;
    fp.altitude_m = altitude_m;
    fp.speed_mps = speed_mps;
    fp.flight_path_angle_rad = fpa_deg * deg;
    fp.heading_rad = 45.0 * deg;
    return inertial_state(fp, 0.0, b.rotation_rate_rad_s, b.radius_m);
}

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

// What a lane may differ by from the scalar pass. The lanes' evaluations differ from the scalar
// ones in the last bits (exp, hypot), which the steps' error control answers with step sizes that
// differ as little; where an accept or a defect test falls the other way the two step sequences
// part, and the two results differ by about the sum of their global errors. Those are a few
// tolerances of the state (docs/performance.md: 1e-4 to 2.4e-3 m in the exit position of a
// 3.4e6 m radius at 1e-10, i.e. below 1e-9 relative); the bound is 100 tolerances of the state's
// size, and the same relative bound on V-inf out, the bending, the duration and the summary's
// integrals and peaks (each a smooth function of the pass, located to 1e-12 of its value).
struct Diff {
    double position = 0, velocity = 0, v_inf = 0, bending = 0, duration = 0, g = 0, flux = 0, load = 0;
};
Diff compare(const SimulationResult& lane, const SimulationResult& ref, double tol, const std::string& what) {
    const double k = 100.0 * tol;
    Diff d;
    EXPECT_EQ(lane.summary.exit_reason, ref.summary.exit_reason) << what;
    d.position =
        (lane.final_state.head<3>() - ref.final_state.head<3>()).norm() / ref.final_state.head<3>().norm();
    d.velocity =
        (lane.final_state.tail<3>() - ref.final_state.tail<3>()).norm() / ref.final_state.tail<3>().norm();
    d.duration = rel(lane.summary.duration_s, ref.summary.duration_s);
    d.g = rel(lane.summary.max_g_load, ref.summary.max_g_load);
    d.flux = rel(lane.summary.max_heat_flux_w_m2, ref.summary.max_heat_flux_w_m2);
    d.load = rel(lane.summary.heat_load_j_m2, ref.summary.heat_load_j_m2);
    EXPECT_LT(d.position, k) << what;
    EXPECT_LT(d.velocity, k) << what;
    EXPECT_LT(d.duration, k) << what;
    EXPECT_LT(d.g, k) << what;
    EXPECT_LT(d.flux, k) << what;
    EXPECT_LT(d.load, k) << what;
    EXPECT_LT(rel(lane.summary.max_convective_w_m2, ref.summary.max_convective_w_m2), k) << what;
    EXPECT_LT(rel(lane.summary.min_altitude_m, ref.summary.min_altitude_m) *
                  std::abs(ref.summary.min_altitude_m) / ref.final_state.head<3>().norm(),
              k)
        << what;
    if (ref.summary.exit_reason == ExitReason::exited_atmosphere) {
        d.v_inf = rel(lane.summary.v_inf_out_at_infinity_mps, ref.summary.v_inf_out_at_infinity_mps);
        d.bending = std::abs(lane.summary.velocity_bending_rad - ref.summary.velocity_bending_rad);
        EXPECT_LT(d.v_inf, k) << what;
        EXPECT_LT(d.bending, k) << what;
    }
    // Evaluations and steps: the same scheme, so the same counts but where the sequences part.
    EXPECT_LT(rel(static_cast<double>(lane.summary.function_evaluations),
                  static_cast<double>(ref.summary.function_evaluations)),
              0.05)
        << what;
    return d;
}

void expect_same_bits(const SimulationResult& a, const SimulationResult& b, const std::string& what) {
    for (int i = 0; i < 6; ++i) EXPECT_EQ(a.final_state[i], b.final_state[i]) << what;
    const PassSummary &x = a.summary, &y = b.summary;
    EXPECT_EQ(x.exit_reason, y.exit_reason) << what;
    EXPECT_EQ(x.duration_s, y.duration_s) << what;
    EXPECT_EQ(x.max_g_load, y.max_g_load) << what;
    EXPECT_EQ(x.max_heat_flux_w_m2, y.max_heat_flux_w_m2) << what;
    EXPECT_EQ(x.heat_load_j_m2, y.heat_load_j_m2) << what;
    EXPECT_EQ(x.min_altitude_m, y.min_altitude_m) << what;
    EXPECT_EQ(x.function_evaluations, y.function_evaluations) << what;
    EXPECT_EQ(x.steps, y.steps) << what;
    EXPECT_EQ(x.rejected_steps, y.rejected_steps) << what;
}

}  // namespace

// The lanes' equations with T = double are the scalar equations of motion, to the bit, at states
// across the atmosphere (J2 on and off, several banks, a tabulated atmosphere, a leading edge).
TEST(LaneEquations, ScalarFormIsTheDynamics) {
    for (const bool table : {false, true}) {
        api::PreparedPass p = prepared(example_spec("mars_long_pass.json"));
        SimulationSettings& s = p.spec.settings;
        s.heating.convective_coefficient = 1.9027e-4;
        s.heating.leading_edge_radius_m = 0.1;
        if (table) {
            s.atmosphere.model = AtmosphereSettings::Model::tabulated;
            s.atmosphere.table = {{0.0, 20e3, 50e3, 90e3, 130e3},
                                  {2e-2, 1e-3, 5e-5, 3e-7, 2e-9},
                                  {210.0, 200.0, 180.0, 150.0, 150.0},
                                  {}};
            p.models = build_models(s);
        }
        ASSERT_EQ(lane_support(s, p.models), "");
        for (const bool j2 : {true, false}) {
            s.perturbations.j2 = j2;
            const Dynamics dyn(s, p.models);
            for (const double bank : {0.0, 30.0, 120.0, 180.0}) {
                const HeldCommand held(ControlCommand{bank * deg, 0.0, 0.0});
                for (const double h : {-2e3, 15e3, 40e3, 70e3, 110e3, 160e3}) {
                    for (const double fpa : {-12.0, 3.0, -90.0}) {
                        State y = entry(p, h, 6500.0, fpa);
                        if (fpa == 3.0 && bank == 30.0)  // a radial fall on the axis (zero normal)
                            y << 0.0, 0.0, s.body.radius_m + h, 0.0, 0.0, -6500.0;
                        AeroState ref_aero;
                        const State ref = dyn.derivative(0.0, y, held, &ref_aero);
                        const lanes::LaneSetup u = lanes::lane_setup(s, p.models);
                        const lanes::LaneModel& m = u.model;
                        lanes::P3<double> acc;
                        lanes::LaneAero<double> a;
                        lanes::lane_derivative<double>(m, {y[0], y[1], y[2]}, {y[3], y[4], y[5]},
                                                       held.cos_bank, held.sin_bank, acc, &a);
                        const std::string what = "table " + std::to_string(table) + " j2 " +
                                                 std::to_string(j2) + " bank " + std::to_string(bank) +
                                                 " h " + std::to_string(h) + " fpa " + std::to_string(fpa);
                        EXPECT_EQ(acc.x, ref[3]) << what;
                        EXPECT_EQ(acc.y, ref[4]) << what;
                        EXPECT_EQ(acc.z, ref[5]) << what;
                        EXPECT_EQ(a.density, ref_aero.density_kg_m3) << what;
                        EXPECT_EQ(a.g_load, ref_aero.g_load) << what;
                        EXPECT_EQ(a.convective, ref_aero.convective_w_m2) << what;
                        EXPECT_EQ(a.radiative, ref_aero.radiative_w_m2) << what;
                        EXPECT_EQ(a.leading_edge, ref_aero.leading_edge_w_m2) << what;
                    }
                }
            }
        }
    }
}

// The kernel's lanes (both instruction sets) against the scalar form at the step's end: the same
// derivative and density but for the last bits of the lanes' exp (a relative 4e-16, two ulp), the
// g-load but for sqrt against hypot.
TEST(LaneKernel, LanesAreTheScalarFormToAFewUlp) {
    api::PreparedPass p = prepared(example_spec("mars_10kms.json"));
    const SimulationSettings& s = p.spec.settings;
    ASSERT_EQ(lane_support(s, p.models), "");
    const Dynamics dyn(s, p.models);
    double worst_rho = 0.0, worst_acc = 0.0, worst_rad = 0.0;
    for (const lanes::StepKernel kernel : {&lanes::avx2::step, &lanes::baseline::step}) {
        if (kernel == &lanes::avx2::step && lane_isa() != LaneIsa::avx2) continue;
        for (int trial = 0; trial < 40; ++trial) {
            lanes::LaneBlock b{};
            std::vector<HeldCommand> held;
            for (int l = 0; l < lanes::width; ++l) {
                const State y = entry(p, 20e3 + 4e3 * trial + 500.0 * l, 6200.0 + 700.0 * l, -3.0 - l);
                held.emplace_back(ControlCommand{(30.0 + 40.0 * l) * deg, 0.0, 0.0});
                const State k = dyn.derivative(0.0, y, held.back());
                for (int i = 0; i < 6; ++i) {
                    b.y[i][l] = y[i];
                    b.k1[i][l] = k[i];
                }
                b.h[l] = b.h_dense[l] = 1e-9;  // the end is the start to ~1e-5 m
                b.cos_bank[l] = held.back().cos_bank;
                b.sin_bank[l] = held.back().sin_bank;
            }
            const lanes::LaneSetup u = lanes::lane_setup(s, p.models);
            const lanes::LaneModel& m = u.model;
            kernel(m, b);
            for (int l = 0; l < lanes::width; ++l) {
                State y1;
                for (int i = 0; i < 6; ++i) y1[i] = b.y_new[i][l];
                AeroState a;
                const State k = dyn.derivative(0.0, y1, held[static_cast<std::size_t>(l)], &a);
                worst_rho = std::max(worst_rho, rel(b.end.density[l], a.density_kg_m3));
                // The aerodynamic part of the acceleration (gravity is the same operations).
                const double drag = a.drag_acc_mps2;
                for (int i = 3; i < 6; ++i)
                    worst_acc = std::max(worst_acc, std::abs(b.k_end[i][l] - k[i]) / drag);
                EXPECT_LT(rel(b.end.g_load[l], a.g_load), 1e-15);
                worst_rad = std::max(worst_rad, rel(b.end.radiative[l], a.radiative_w_m2));
            }
        }
    }
    std::printf(
        "lanes against the scalar form: density %.2e relative, acceleration %.2e of the drag, radiative "
        "flux %.2e relative\n",
        worst_rho, worst_acc, worst_rad);
    EXPECT_LT(worst_rad, 2e-14);
    EXPECT_LT(worst_rho, 4.5e-16);
    EXPECT_GT(worst_rho, 0.0);  // the lanes' exp is not the C library's (or this test proves nothing)
    EXPECT_LT(worst_acc, 2e-15);
}

// Every lane's pass equals the scalar pass within the tolerance's bound, on the constant-bank
// examples (one case each, and all in one batch).
TEST(Batch, EqualsTheScalarPassOnTheConstantBankExamples) {
    std::vector<std::string> files = {"mars_8kms.json", "mars_long_pass.json", "mars_10kms.json",
                                      "mars_9kms.json"};
    Diff worst;
    for (const std::string& f : files) {
        const api::PreparedPass p = prepared(example_spec(f));
        const SimulationSettings& s = p.spec.settings;
        ASSERT_EQ(lane_support(s, p.models), "") << f;
        const BatchCase c{s.initial_state, command_of(p)};
        const SimulationResult ref = scalar(p, c);
        ASSERT_EQ(ref.summary.exit_reason, ExitReason::exited_atmosphere) << f;
        // Alone in its lanes, and with three others.
        std::vector<BatchCase> four(4, c);
        for (int i = 1; i < 4; ++i)
            four[static_cast<std::size_t>(i)].command.bank_rad = (180.0 - 30.0 * i) * deg;
        for (const auto& cases : {std::vector<BatchCase>{c}, four}) {
            const auto r = simulate_batch(s, p.models, cases);
            const Diff d = compare(r[0], ref, s.integrator.tolerance.relative, f);
            std::printf(
                "%-20s position %.1e velocity %.1e v_inf %.1e bending %.1e rad, g %.1e flux %.1e load %.1e "
                "(relative); evaluations %ld (scalar %ld), steps %ld (%ld)\n",
                f.c_str(), d.position, d.velocity, d.v_inf, d.bending, d.g, d.flux, d.load,
                r[0].summary.function_evaluations, ref.summary.function_evaluations, r[0].summary.steps,
                ref.summary.steps);
            for (std::size_t i = 1; i < cases.size(); ++i)
                compare(r[i], scalar(p, cases[i]), 1e-10, f + " lane");
        }
    }
}

namespace {

// A mixed batch at Mars: skip-outs, captures and impacts, entries from 7 to 11 km/s and -9 to
// -16 deg and banks 0-180 deg, so that the lanes end at very different times and are refilled.
std::vector<BatchCase> mixed_cases(const api::PreparedPass& p, int n) {
    std::vector<BatchCase> cases;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < n; ++i) {
        const double v = 7000.0 + 4000.0 * u(rng), fpa = -9.0 - 7.0 * u(rng), bank = 180.0 * u(rng);
        cases.push_back({entry(p, 162545.0, v, fpa), {bank * deg, 0.0, 0.0}});
    }
    // Radial falls on the body's axis (the frame's vertical-flight branch and its zero normal,
    // masks in the lanes: drag alone): a lane that took the others' branch, or
    // gave its own to them, would part from the scalar pass (a NaN frame, or a lift turned).
    const double r0 = p.spec.settings.body.radius_m + 162545.0;
    cases[3].initial_state << 0.0, 0.0, r0, 0.0, 0.0, -6000.0;
    cases[10].initial_state << 0.0, 0.0, -r0, 0.0, 0.0, 5000.0;
    return cases;
}

}  // namespace

TEST(Batch, MixedBatchWithRefillEqualsTheScalarPasses) {
    const api::PreparedPass p = prepared(example_spec("mars_9kms.json"));
    const SimulationSettings& s = p.spec.settings;
    const std::vector<BatchCase> cases = mixed_cases(p, 48);
    const auto r = simulate_batch(s, p.models, cases, {.threads = 1, .block_cases = 48});
    std::map<ExitReason, int> reasons;
    double shortest = 1e300, longest = 0.0;
    Diff worst;
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const SimulationResult ref = scalar(p, cases[i]);
        const Diff d = compare(r[i], ref, s.integrator.tolerance.relative, "case " + std::to_string(i));
        worst.position = std::max(worst.position, d.position);
        worst.v_inf = std::max(worst.v_inf, d.v_inf);
        worst.load = std::max(worst.load, d.load);
        ++reasons[ref.summary.exit_reason];
        shortest = std::min(shortest, ref.summary.duration_s);
        longest = std::max(longest, ref.summary.duration_s);
    }
    std::printf(
        "mixed batch: %zu cases, %zu exit reasons, durations %.0f-%.0f s; worst position %.1e, v_inf %.1e, "
        "heat load %.1e (relative)\n",
        cases.size(), reasons.size(), shortest, longest, worst.position, worst.v_inf, worst.load);
    // The batch exercised what it is for: lanes ending at different times, several outcomes.
    EXPECT_GE(reasons.size(), 2u);
    EXPECT_GT(longest, 3.0 * shortest);
    // The falls on the axis slow down in the atmosphere until they are trapped (Pass::trapped).
    EXPECT_EQ(r[3].summary.exit_reason, ExitReason::captured);
    EXPECT_EQ(r[10].summary.exit_reason, ExitReason::captured);
    EXPECT_GT(r[3].summary.max_g_load, 10.0);
}

// A case's result is the same bits whatever the batch's order, its lane, the blocks, the threads
// and the instruction set.
TEST(Batch, ResultsDoNotDependOnOrderBlocksThreadsOrInstructionSet) {
    const api::PreparedPass p = prepared(example_spec("mars_9kms.json"));
    const SimulationSettings& s = p.spec.settings;
    const std::vector<BatchCase> cases = mixed_cases(p, 24);
    const auto base = simulate_batch(s, p.models, cases, {.threads = 1, .block_cases = 24});
    std::vector<std::size_t> order(cases.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), std::mt19937_64(3));
    std::vector<BatchCase> shuffled;
    for (std::size_t i : order) shuffled.push_back(cases[i]);
    const auto sh = simulate_batch(s, p.models, shuffled, {.threads = 2, .block_cases = 5});
    for (std::size_t j = 0; j < order.size(); ++j) expect_same_bits(sh[j], base[order[j]], "shuffled");
    const auto base_isa =
        simulate_batch(s, p.models, cases, {.threads = 2, .block_cases = 7, .isa = LaneIsa::baseline});
    for (std::size_t i = 0; i < cases.size(); ++i) expect_same_bits(base_isa[i], base[i], "baseline");
}

// A model the lanes do not fly is flown by simulate(), the same bits.
TEST(Batch, UnsupportedModelsFallBackToTheScalarPass) {
    api::PreparedPass p = prepared(example_spec("mars_8kms.json"));
    p.spec.settings.integrator.method = IntegratorMethod::rkf78;
    EXPECT_EQ(lane_support(p.spec.settings, p.models), "the integrator is not rkf45");
    const BatchCase c{p.spec.settings.initial_state, command_of(p)};
    const auto r = simulate_batch(p.spec.settings, p.models, std::vector<BatchCase>{c});
    expect_same_bits(r[0], scalar(p, c), "rkf78");
}
