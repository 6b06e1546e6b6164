// The `montecarlo` job's success statistics (docs/guidance.md, "Success, error percentiles and
// the correction impulse"): each sample's verdict against spec.success's criteria, the fraction
// with its Clopper-Pearson interval, the error percentiles, and the correction impulse checked
// against the V-inf vectors computed here from the passes' final states.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "aga/api/errors.hpp"
#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/guidance/control_settings.hpp"
#include "aga/statistics.hpp"
#include "rejected_field.hpp"

using aga::api::json;
using aga::test::rejected_field;

namespace {

json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    return json::parse(in);
}

// The V-inf out vector of a hyperbolic state about a point mass, from the eccentricity vector e
// and the angular momentum h: the outgoing asymptote is (-e_hat + sqrt(e^2 - 1) h_hat x e_hat) / e
// (Vallado, Fundamentals of Astrodynamics, the hyperbola's true anomaly at infinity, cos = -1/e).
aga::Vec3 v_inf_vector(const aga::State& y, double mu) {
    const aga::Vec3 r = y.head<3>(), v = y.tail<3>();
    const aga::Vec3 h = r.cross(v);
    const aga::Vec3 e = v.cross(h) / mu - r.normalized();
    const double en = e.norm();
    const double vinf = std::sqrt(v.squaredNorm() - 2.0 * mu / r.norm());
    const aga::Vec3 eh = e / en;
    return vinf * (-eh + std::sqrt(en * en - 1.0) * h.normalized().cross(eh)) / en;
}

aga::State final_state(json spec) {
    const aga::api::PreparedPass p =
        aga::api::prepare_pass(aga::api::read_simulate_spec(spec, {}), aga::api::ValidationContext{});
    aga::SimulationSettings st = p.spec.settings;
    st.record_trajectory = false;
    auto c = aga::guidance::make_controller(p.spec.control, st, p.models);
    return aga::simulate(st, p.models, *c).final_state;
}

}  // namespace

// Every sample's verdict is the criteria applied to its own end conditions; the summary counts
// them, bounds the fraction by Clopper-Pearson and lists the errors' percentiles.
TEST(MonteCarloSuccess, VerdictsFractionAndPercentilesAgreeWithTheSamples) {
    json job = example("montecarlo_mars_predictor_corrector.json");
    job["spec"]["samples"] = 8;
    job["spec"]["threads"] = 2;
    // A tolerance in inclination about the law's median miss: some samples succeed, some not.
    job["spec"]["success"] = {{"inclination_tolerance_deg", 0.012}, {"max_g_load", 2.9}};
    const json r = aga::api::run_job(job).result;
    const json& sm = r["summary"];
    const json& crit = sm["success"]["criteria"];
    EXPECT_EQ(crit["target_from"], "control");
    EXPECT_EQ(crit["velocity_bending_deg"], 28.25);
    EXPECT_EQ(crit["inclination_out_deg"], 44.0);
    std::size_t k = 0;
    std::vector<double> di;
    for (const auto& e : r["samples"]) {
        const bool left = e["exit_reason"] == "exited_atmosphere";
        const double d_delta = std::abs(e["velocity_bending_deg"].get<double>() - 28.25);
        const double d_i = std::abs(e["inclination_out_deg"].get<double>() - 44.0);
        const bool ok = left && d_delta <= 0.1 && d_i <= 0.012 && e["max_g_load"].get<double>() <= 2.9;
        EXPECT_EQ(e["success"].get<bool>(), ok) << e["index"];
        k += ok ? 1 : 0;
        di.push_back(d_i);
    }
    EXPECT_GT(k, 0u);
    EXPECT_LT(k, 8u);
    EXPECT_EQ(sm["successes"], k);
    EXPECT_DOUBLE_EQ(sm["success_fraction"].get<double>(), static_cast<double>(k) / 8.0);
    const auto ci = aga::clopper_pearson(k, 8);
    EXPECT_EQ(sm["success_ci95"], json({ci[0], ci[1]}));
    std::sort(di.begin(), di.end());
    const json& ei = sm["success"]["errors"]["inclination_out_deg"];
    EXPECT_EQ(ei["count"], 8);
    EXPECT_DOUBLE_EQ(ei["max"].get<double>(), di.back());
    EXPECT_DOUBLE_EQ(ei["p50"].get<double>(), 0.5 * (di[3] + di[4]));  // median of 8
    // p99 of 8 values: position 6.93 between the 7th and the 8th.
    EXPECT_NEAR(ei["p99"].get<double>(), di[6] + 0.93 * (di[7] - di[6]), 1e-15);
    EXPECT_EQ(sm["success"]["correction_dv_mps"]["count"], 8);
}

// The correction impulse is |V-inf out - the target's V-inf out| as vectors: checked against
// vectors from the final states of the two passes flown here. The target is the pass of
// spec.success.reference (here the nominal law), and a sample over a limit fails.
TEST(MonteCarloSuccess, CorrectionImpulseIsTheVInfVectorMiss) {
    json job = example("montecarlo_mars_predictor_corrector.json");
    job["spec"]["samples"] = 1;
    job["spec"]["dispersions"] = {{"velocity_mps", {{"offset", 8.0}}},
                                  {"flight_path_angle_deg", {{"offset", 0.05}}}};
    job["spec"]["success"] = {{"reference", job["spec"]["control"]}, {"max_heat_flux_w_cm2", 1.0}};
    const json r = aga::api::run_job(job).result;
    const json& e = r["samples"][0];
    EXPECT_EQ(r["summary"]["success"]["criteria"]["target_from"], "success.reference");
    EXPECT_FALSE(e["success"].get<bool>());  // its heat flux exceeds 1 W/cm^2
    json sample = job["spec"];
    for (const char* k : {"samples", "seed", "dispersions", "success"}) sample.erase(k);
    json nominal = sample;
    sample["initial_state"]["velocity_mps"] = 9008.0;
    sample["initial_state"]["flight_path_angle_deg"] = -11.45;
    const double mu = aga::api::read_simulate_spec(sample, {}).settings.body.mu_m3_s2;
    const aga::Vec3 miss = v_inf_vector(final_state(sample), mu) - v_inf_vector(final_state(nominal), mu);
    EXPECT_GT(miss.norm(), 1.0);
    EXPECT_NEAR(e["correction_dv_mps"].get<double>(), miss.norm(), 1e-6 * miss.norm());
    EXPECT_DOUBLE_EQ(r["summary"]["success"]["correction_dv_mps"]["max"].get<double>(),
                     e["correction_dv_mps"].get<double>());
}

// The drag tracker is judged against its reference pass by default: the steep case of the
// example (0.3 deg steeper) misses the bending angle by 0.78 deg and the inclination by 0.88 deg,
// a failure at 0.1 deg and a success at 2 deg and 1 deg.
TEST(MonteCarloSuccess, DragTrackingAgainstItsReferencePass) {
    json job = example("montecarlo_mars_steep_entry.json");
    const json a = aga::api::run_job(job).result;
    EXPECT_EQ(a["summary"]["success"]["criteria"]["target_from"], "reference");
    EXPECT_EQ(a["summary"]["success"]["criteria"]["velocity_bending_deg"],
              a["reference"]["velocity_bending_deg"]);
    EXPECT_EQ(a["summary"]["successes"], 0);
    EXPECT_EQ(a["summary"]["success_ci95"], json({0.0, 0.975}));
    const double miss = a["summary"]["success"]["errors"]["velocity_bending_deg"]["max"].get<double>();
    EXPECT_GT(miss, 0.5);
    EXPECT_LT(miss, 1.0);
    job["spec"]["success"] = {{"bending_tolerance_deg", 2.0}, {"inclination_tolerance_deg", 1.0}};
    const json b = aga::api::run_job(job).result;
    EXPECT_EQ(b["summary"]["successes"], 1);
    // 1 of 1: [0.025^(1/1), 1].
    EXPECT_NEAR(b["summary"]["success_ci95"][0].get<double>(), 0.025, 1e-15);
    EXPECT_EQ(b["summary"]["success_ci95"][1], 1.0);
    job["spec"]["success"]["v_inf_tolerance_mps"] = 0.5;  // it misses V-inf by 3.6 m/s
    EXPECT_EQ(aga::api::run_job(job).result["summary"]["successes"], 0);
}

TEST(MonteCarloSuccess, BadCriteriaNameTheField) {
    json job = example("montecarlo_mars_predictor_corrector.json");
    const auto with = [&](const json& success) {
        json j = job;
        j["spec"]["success"] = success;
        return rejected_field(j);
    };
    EXPECT_EQ(with({{"bending_tolerance_deg", -1}}), "spec.success.bending_tolerance_deg");
    EXPECT_EQ(with({{"inclination_tolerance_deg", 0}}), "spec.success.inclination_tolerance_deg");
    EXPECT_EQ(with({{"max_g_load", "x"}}), "spec.success.max_g_load");
    EXPECT_EQ(with({{"target_bending_deg", 190}}), "spec.success.target_bending_deg");
    EXPECT_EQ(with({{"tolerance", 1}}), "spec.success.tolerance");
    EXPECT_EQ(with({{"reference", {{"type", "nodes"}, {"bank_deg", {1}}}}}),
              "spec.success.reference.bank_deg");
    EXPECT_EQ(with(json::array()), "spec.success");
}
