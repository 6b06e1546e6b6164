// Reproductions of the seed's tables and figures that the simulator alone can check.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/constants.hpp"
using aga::api::SimulateSpec;

using aga::api::json;
using namespace aga;

namespace {
json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    return json::parse(in);
}
}  // namespace

// Section 8.1 / Table 8.1: Rosetta's adjusted arrival. The flight-path angle is not in the table;
// -15.8 deg gives the seed's V_inf- = 8.829 km/s, and then the gravity assist bends the velocity
// by "almost 16 deg" (Section 8.1) without further tuning.
TEST(Seed, RosettaGravityAssistOfSection8_1) {
    const auto out = aga::api::run_job(example("rosetta_mars_compare.json"));
    const json& ga = out.result["ga"];
    EXPECT_NEAR(ga["v_inf_in_mps"].get<double>(), 8829.0, 1.0);
    EXPECT_NEAR(ga["velocity_bending_deg"].get<double>(), 16.0, 0.25);
    EXPECT_EQ(ga["exit_reason"], "exited_atmosphere");
}

// Table 5.1's trade-off on one Mars pass: evaluations and the maximum altitude error of each
// method against an RKF7(8) tolerance-1e-15 baseline, first at the seed's 0.25 s guidance and
// output interval (where, as in the seed, the interval and not the tolerance sets the steps), then
// with 10 s intervals, where the tolerance takes over. The printed table is in docs/validation.md.
TEST(Seed, Table5_1IntegratorTradeOff) {
    for (double interval : {0.25, 10.0}) {
        json job = example("mars_9kms.json");
        job["type"] = "simulate";
        job["spec"]["integrator"]["output_interval_s"] = interval;
        job["spec"]["integrator"]["guidance_interval_s"] = interval;
        job["spec"]["integrator"]["initial_step_s"] = 0.25;
        // The seed's scheme (every step on an instant), which Table 5.1 is about; free steps (the
        // default) are measured in bench/bench_methods.cpp and docs/performance.md.
        job["spec"]["integrator"]["steps"] = "guidance_instants";
        auto run = [&](const std::string& method, double tol) {
            json j = job;
            j["spec"]["integrator"]["method"] = method;
            j["spec"]["integrator"]["tolerance"] = tol;
            return aga::api::run_job(j);
        };
        // The baseline takes four steps per interval (the control is constant, so the guidance
        // interval changes the steps, not the physics), so it is not the same step sequence.
        json bj = job;
        bj["spec"]["integrator"]["guidance_interval_s"] = interval / 4.0;
        bj["spec"]["integrator"]["tolerance"] = 1e-15;
        const auto base = aga::api::run_job(bj);
        const auto& bt = *base.trajectory;
        auto max_alt_error = [&](const aga::api::JobOutput& o) {
            const auto& t = *o.trajectory;
            double e = 0.0;
            // Rows at the common output times (the last row is the located exit, compared too).
            const std::size_t n = std::min(t.rows.size(), bt.rows.size());
            for (std::size_t i = 0; i + 1 < n; ++i) {
                EXPECT_EQ(t.rows[i][0], bt.rows[i][0]);
                e = std::max(e, std::abs(t.rows[i][7] - bt.rows[i][7]));
            }
            return e;
        };
        std::printf("interval %.2f s\nmethod  tolerance  evaluations  max altitude error [m]\n", interval);
        double err[4][4] = {};
        long evals[4][4] = {};
        const char* methods[] = {"rkf45", "rkf56", "rkf78", "rk87dp"};
        const double tols[] = {1e-8, 1e-10, 1e-12, 1e-14};
        for (int m = 0; m < 4; ++m) {
            for (int k = 0; k < 4; ++k) {
                const auto o = run(methods[m], tols[k]);
                err[m][k] = max_alt_error(o);
                evals[m][k] = o.result["summary"]["function_evaluations"].get<long>();
                std::printf("%-7s %-10.0e %-12ld %.4g\n", methods[m], tols[k], evals[m][k], err[m][k]);
            }
        }
        // The seed's choice, RKF7(8) at 1e-10, stays well within a metre of the baseline.
        EXPECT_LT(err[2][1], 1.0) << interval;
        if (interval < 1.0) {
            // As in Table 5.1 for RKF5(6) and RKF7(8) at 1e-10 and 1e-11: the interval, not the
            // tolerance, sets the steps, so the evaluations do not depend on the tolerance.
            for (int m = 0; m < 4; ++m) EXPECT_EQ(evals[m][0], evals[m][3]) << methods[m];
            for (int m = 0; m < 4; ++m) EXPECT_LT(err[m][1], 1e-6) << methods[m];
        } else {
            EXPECT_LT(err[2][1], err[0][1]);  // the higher order wins at the same tolerance
            // With the tolerance in control, tightening it costs evaluations and buys accuracy.
            EXPECT_GT(evals[2][3], evals[2][0]);
            EXPECT_LT(err[2][3], err[2][0]);
        }
    }
}

// The Jacobi-integral stop: a pass that the simulator stops as trapped does end on the ground
// when it is flown on.
TEST(Seed, TrappedPassesReallyCannotLeave) {
    json job = example("mars_8kms.json");
    job["type"] = "simulate";
    job["spec"]["initial_state"]["flight_path_angle_deg"] = -12.0;
    SimulateSpec s = aga::api::read_simulate_spec(job["spec"], {});
    ConstantController c({constants::pi, 0.0, 0.0});
    const SimulationResult trapped = simulate(s.settings, c);
    EXPECT_EQ(trapped.summary.exit_reason, ExitReason::captured);
    EXPECT_TRUE(trapped.summary.trapped_in_atmosphere);
    s.settings.stop_when_trapped = false;
    s.settings.record_trajectory = false;
    const SimulationResult flown_on = simulate(s.settings, c);
    EXPECT_EQ(flown_on.summary.exit_reason, ExitReason::impact);
    EXPECT_GT(flown_on.summary.duration_s, trapped.summary.duration_s);
}

// Table 7.3, GA columns (typed from the seed): the Table 7.1 Jupiter state 3200 km above the mean
// radius (69,911 km, `"altitude_reference": "mean"`) with each row's own flight-path angle (the
// seed gives none; chosen by a 0.01° scan that minimises the largest of the three errors over
// its tolerance, docs/validation.md). With the 1-bar equatorial radius no angle does: V_inf+
// stays >= 0.7 km/s high where delta matches (checked on the 68 km/s row).
TEST(Seed, Table7_3GravityAssistColumnsWithTheMeanRadius) {
    struct Row {
        int v_kms;
        double delta_deg, v_inf_out_kms, incl_deg;
    };
    const Row rows[] = {{68, 51.43, 48.52, 44.50},
                        {72, 44.37, 54.53, 44.88},
                        {76, 38.82, 60.21, 45.23},
                        {80, 34.33, 65.64, 45.55}};
    for (const Row& r : rows) {
        const json job = example("jupiter_" + std::to_string(r.v_kms) + "kms.json");
        ASSERT_EQ(job["spec"]["body"]["altitude_reference"], "mean");
        ASSERT_EQ(job["spec"]["initial_state"]["velocity_mps"].get<double>(), r.v_kms * 1000.0);
        const json ga = aga::api::run_job(job).result["ga"];
        ASSERT_EQ(ga["exit_reason"], "exited_atmosphere");
        EXPECT_NEAR(ga["velocity_bending_deg"].get<double>(), r.delta_deg, 0.1) << r.v_kms << " km/s";
        EXPECT_NEAR(ga["v_inf_out_mps"].get<double>() / 1e3, r.v_inf_out_kms, 0.05) << r.v_kms << " km/s";
        EXPECT_NEAR(ga["inclination_out_deg"].get<double>(), r.incl_deg, 0.05) << r.v_kms << " km/s";
    }
    // The same 68 km/s arrival above the 1-bar equatorial radius: no flight-path angle from -16 deg
    // to -13 deg (0.05 deg steps; steeper ones hit the 1-bar level) matches delta and V_inf+ together.
    json eq = example("jupiter_68kms.json");
    eq["type"] = "simulate";
    eq["spec"]["body"] = "Jupiter";
    eq["spec"]["atmosphere"] = {{"model", "none"}};
    int exited = 0;
    for (int k = 0; k <= 60; ++k) {
        const double g = -16.0 + 0.05 * k;
        eq["spec"]["initial_state"]["flight_path_angle_deg"] = g;
        const json s = aga::api::run_job(eq).result["summary"];
        if (s["exit_reason"] != "exited_atmosphere" || s["velocity_bending_deg"].is_null()) continue;
        ++exited;
        const double score = std::max(std::abs(s["velocity_bending_deg"].get<double>() - 51.43) / 0.1,
                                      std::abs(s["v_inf_out_mps"].get<double>() / 1e3 - 48.52) / 0.05);
        EXPECT_GT(score, 1.0) << g;
    }
    EXPECT_GT(exited, 40);
}

// The Table 7.3 GA angles (examples/jupiter_*kms.json) pass more than 30 of Jupiter's 27 km scale
// heights (Table 3.3) above the 1-bar level of the mean-radius sphere, where the exponential
// density is below 0.16 e^-30 ~ 1e-14 kg/m^3: the lift-up "AGA" of those examples is a GA, so the
// seed's AGAs cannot have started from these angles (docs/validation.md).
TEST(Seed, Table7_3GravityAssistAnglesPassAboveTheAtmosphere) {
    for (int v : {68, 72, 76, 80}) {
        const json out = aga::api::run_job(example("jupiter_" + std::to_string(v) + "kms.json")).result;
        const json &ga = out["ga"], &aga_pass = out["aga"];
        EXPECT_GT(aga_pass["min_altitude_m"].get<double>(), 30.0 * 27e3) << v << " km/s";
        EXPECT_LT(aga_pass["max_g_load"].get<double>(), 1e-6) << v << " km/s";
        EXPECT_NEAR(aga_pass["velocity_bending_deg"].get<double>(), ga["velocity_bending_deg"].get<double>(),
                    1e-6)
            << v << " km/s";
    }
}

// V_inf at infinity (summary v_inf_{in,out}_at_infinity_mps): with J2 on and no atmosphere the
// pass conserves the energy with the J2 potential, so incoming and outgoing V_inf at infinity agree
// (to 1 m/s, the bound required; in practice to the integrator's tolerance) where the osculating
// point-mass values differ by ~0.1 km/s at Jupiter. And it is what the osculating conic gives where
// J2 is negligible: the exit state flown on outward to 60 radii.
TEST(Seed, VInfinityAtInfinityIsConservedByAGravityAssistWithJ2) {
    json job = example("jupiter_68kms.json");
    job["type"] = "simulate";
    job["spec"]["atmosphere"] = {{"model", "none"}};
    const auto out = aga::api::run_job(job);
    const json& s = out.result["summary"];
    const double in = s["v_inf_in_at_infinity_mps"].get<double>(),
                 outv = s["v_inf_out_at_infinity_mps"].get<double>();
    EXPECT_NEAR(in, outv, 1.0);
    EXPECT_GT(std::abs(s["v_inf_in_mps"].get<double>() - s["v_inf_out_mps"].get<double>()), 50.0);
    // Fly the exit state on without stop (it never descends, so only the time limit ends it).
    const auto& row = out.trajectory->rows.back();
    json on = job;
    on["spec"]["initial_state"] = {{"position_m", {row[1], row[2], row[3]}},
                                   {"velocity_mps", {row[4], row[5], row[6]}}};
    on["spec"]["integrator"]["max_time_s"] = 60.0 * 69911e3 / 48000.0;
    on["spec"]["integrator"]["output_interval_s"] = 100.0;
    on["spec"]["integrator"]["guidance_interval_s"] = 100.0;
    const auto far = aga::api::run_job(on);
    const auto& last = far.trajectory->rows.back();
    const double r = std::sqrt(last[1] * last[1] + last[2] * last[2] + last[3] * last[3]);
    ASSERT_GT(r, 50.0 * 71492e3);
    EXPECT_NEAR(far.result["summary"]["v_inf_out_mps"].get<double>(), outv, 0.05);
    // Without J2 the two conventions are the same number.
    job["spec"]["perturbations"]["j2"] = false;
    const json s0 = aga::api::run_job(job).result["summary"];
    EXPECT_DOUBLE_EQ(s0["v_inf_out_at_infinity_mps"].get<double>(), s0["v_inf_out_mps"].get<double>());
}
