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
    SimulateSpec s = aga::api::read_simulate_spec(job["spec"]);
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
