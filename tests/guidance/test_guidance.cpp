// Node control (Section 7.1), bank reversals (7.3, 7.9) and drag tracking (9.1-9.10): the
// seed's check of Section 6.3.1 (the reference's own initial state gives back the reference
// bank profile) and the tracking of dispersed entries (Section 9.3.1).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <vector>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/guidance/guidance.hpp"
#include "rejected_field.hpp"
#include "sampled_peak.hpp"

using aga::api::json;
using aga::test::rejected_field;

namespace {

json mars_job(const json& control, double fpa_deg = -11.5) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    json j = json::parse(in);
    j["type"] = "simulate";
    j["spec"]["control"] = control;
    j["spec"]["initial_state"]["flight_path_angle_deg"] = fpa_deg;
    return j;
}

json summary(const json& control, double fpa_deg = -11.5) {
    return aga::api::run_job(mars_job(control, fpa_deg)).result["summary"];
}

const json reference_nodes = {
    {"type", "nodes"}, {"bank_deg", {110, 110, 110, 110, 110, 110}}, {"reversal", {{"threshold_deg", 1.0}}}};

}  // namespace

TEST(NodeControl, ConstantNodesEqualTheConstantController) {
    // The node law's output on its instants (0.25 s apart), so that its samples are its step ends.
    json nodes_job =
        mars_job({{"type", "nodes"}, {"bank_deg", {180, 180, 180}}, {"reversal", {{"mode", "none"}}}});
    nodes_job["spec"]["integrator"]["output_interval_s"] =
        nodes_job["spec"]["integrator"]["guidance_interval_s"];
    const auto nodes = aga::api::run_job(nodes_job);
    ASSERT_TRUE(nodes.trajectory);
    const json& a = nodes.result["summary"];
    const json b = summary({{"type", "constant"}, {"bank_deg", 180}});
    EXPECT_EQ(a["exit_reason"], b["exit_reason"]);
    // The constant controller takes free steps (docs/api.md, `integrator` `steps`), the node law a
    // step per instant: the two step sequences differ, so they agree to the integrator's accuracy
    // (1e-9 relative), not bit for bit.
    const double bend = b["atmospheric_bending_deg"].get<double>(), g = b["max_g_load"].get<double>();
    EXPECT_NEAR(a["atmospheric_bending_deg"].get<double>(), bend, 1e-9 * bend);
    // The maxima differ by definition too: the node law's is the largest of its step ends, the
    // constant law's free steps locate it on each step's interpolant, so the node law's is at or
    // below it by no more than a sampled maximum can miss the true one (sampled_peak.hpp).
    const auto& cols = nodes.trajectory->columns;
    const std::size_t ig = std::find(cols.begin(), cols.end(), "g_load") - cols.begin();
    ASSERT_LT(ig, cols.size());
    std::vector<double> g_samples;
    for (const auto& row : nodes.trajectory->rows) g_samples.push_back(row[ig]);
    const aga::test::SampledPeak peak = aga::test::sampled_peak(g_samples);
    const double g_nodes = a["max_g_load"].get<double>();
    EXPECT_EQ(peak.value, g_nodes);  // the samples are the step ends the maximum is taken over
    // A bound in (0, 5e-5 of the peak): the steps' 0.25 s (a sampled maximum's O(dt^2), docs/performance.md).
    EXPECT_GT(peak.miss_bound, 0.0);
    EXPECT_LT(peak.miss_bound, 5e-5 * g);
    std::printf("g %.17g nodes %.17g: short by %.3e, bound %.3e\n", g, g_nodes, (g - g_nodes) / g,
                peak.miss_bound / g);
    EXPECT_LE(g_nodes, g * (1.0 + 1e-9));
    // Beyond the bound, the 1e-9 the two passes agree to.
    EXPECT_GE(g_nodes, g - peak.miss_bound - 1e-9 * g);
}

TEST(NodeControl, ReversalsKeepTheInclinationNearItsTarget) {
    const json open =
        summary({{"type", "nodes"}, {"bank_deg", {100, 100, 100, 100}}, {"reversal", {{"mode", "none"}}}});
    const json rev = summary(
        {{"type", "nodes"}, {"bank_deg", {100, 100, 100, 100}}, {"reversal", {{"threshold_deg", 1.0}}}});
    const double i0 = rev["inclination_in_deg"].get<double>();
    const double err_open = std::abs(open["inclination_out_deg"].get<double>() - i0);
    const double err_rev = std::abs(rev["inclination_out_deg"].get<double>() - i0);
    EXPECT_GT(err_open, 3.0);
    EXPECT_LT(err_rev, 1.5);
    // The plane mode steers on the angle between the orbital planes (RAAN included).
    const json plane = summary({{"type", "nodes"},
                                {"bank_deg", {100, 100, 100, 100}},
                                {"reversal", {{"mode", "plane"}, {"threshold_deg", 1.0}}}});
    EXPECT_LT(std::abs(plane["inclination_out_deg"].get<double>() - i0), 1.5);
    EXPECT_LT(std::abs(plane["raan_out_deg"].get<double>() - plane["raan_in_deg"].get<double>()), 3.0);
}

TEST(NodeControl, SplineOverTheBendingAngle) {
    aga::guidance::NodeProfile p;
    p.theta_rad = aga::guidance::NodeProfile::default_theta_rad(4);  // 0, 60, 120, 180 deg
    EXPECT_NEAR(p.theta_rad[1], std::numbers::pi / 3, 1e-15);
    p.bank_rad = {std::numbers::pi, std::numbers::pi, 0.5, 0.5};
    aga::guidance::NodeController c(p, {});
    EXPECT_DOUBLE_EQ(c.bank_magnitude_rad(0.5), std::numbers::pi);  // flat between equal nodes
    EXPECT_DOUBLE_EQ(c.bank_magnitude_rad(2.5), 0.5);
    EXPECT_DOUBLE_EQ(c.bank_magnitude_rad(4.0), 0.5);  // held past the last node
    p.bank_rad = {1.0};
    p.theta_rad = {0.0};
    EXPECT_THROW(aga::guidance::NodeController(p, {}), std::invalid_argument);
}

TEST(DragTracking, ReproducesTheReferenceBankProfileFromItsOwnInitialState) {
    // Section 6.3.1: same initial state as the reference -> the bank angles of the reference.
    const json ref_job = mars_job(reference_nodes);
    json dt_job = mars_job({{"type", "drag_tracking"},
                            {"reference", reference_nodes},
                            {"bank_rate_deg_s", 0},
                            {"exit_guidance", "reference"}});
    const auto ref = aga::api::run_job(ref_job);
    const auto dt = aga::api::run_job(dt_job);
    ASSERT_TRUE(ref.trajectory && dt.trajectory);
    const auto& cols = ref.trajectory->columns;
    const std::size_t ib = std::find(cols.begin(), cols.end(), "bank_deg") - cols.begin();
    const std::size_t n = std::min(ref.trajectory->rows.size(), dt.trajectory->rows.size());
    ASSERT_GT(n, 150u);
    double worst = 0.0;
    int reversals = 0;
    for (std::size_t k = 0; k < n; ++k) {
        worst = std::max(worst, std::abs(ref.trajectory->rows[k][ib] - dt.trajectory->rows[k][ib]));
        if (k && ref.trajectory->rows[k][ib] * ref.trajectory->rows[k - 1][ib] < 0) ++reversals;
    }
    EXPECT_LT(worst, 1e-5);  // deg
    EXPECT_GE(reversals, 1);
    const json& a = ref.result["summary"];
    const json& b = dt.result["summary"];
    EXPECT_NEAR(a["velocity_bending_deg"].get<double>(), b["velocity_bending_deg"].get<double>(), 1e-6);
    EXPECT_NEAR(a["v_inf_out_mps"].get<double>(), b["v_inf_out_mps"].get<double>(), 1e-4);
}

TEST(DragTracking, FollowsTheReferenceThroughSteepAndShallowEntries) {
    const double v_ref = summary(reference_nodes)["v_inf_out_mps"].get<double>();
    json ref = reference_nodes;
    ref["initial_state"] = {{"flight_path_angle_deg", -11.5}};
    for (double d : {-0.3, 0.1, 0.3}) {
        const double v_open = summary(reference_nodes, -11.5 + d)["v_inf_out_mps"].get<double>();
        const json s = summary({{"type", "drag_tracking"}, {"reference", ref}}, -11.5 + d);
        ASSERT_EQ(s["exit_reason"], "exited_atmosphere") << d;
        const double v_dt = s["v_inf_out_mps"].get<double>();
        EXPECT_GT(std::abs(v_open - v_ref), 300.0) << d;       // untracked: hundreds of m/s off
        EXPECT_LT(std::abs(v_dt - v_ref), 0.01 * v_ref) << d;  // tracked: within 1 %
    }
}

TEST(GuidanceSpecs, InvalidSettingsNameTheField) {
    EXPECT_EQ(rejected_field(mars_job({{"type", "nodes"}, {"bank_deg", {90}}})), "spec.control.bank_deg");
    EXPECT_EQ(rejected_field(mars_job({{"type", "nodes"}, {"bank_deg", {90, 200}}})),
              "spec.control.bank_deg[1]");
    EXPECT_EQ(rejected_field(mars_job({{"type", "nodes"}, {"bank_deg", {90, 90}}, {"theta_deg", {10, 5}}})),
              "spec.control.theta_deg");
    EXPECT_EQ(rejected_field(
                  mars_job({{"type", "nodes"}, {"bank_deg", {90, 90}}, {"reversal", {{"mode", "raan"}}}})),
              "spec.control.reversal.mode");
    EXPECT_EQ(rejected_field(mars_job({{"type", "drag_tracking"}})), "spec.control.reference");
    EXPECT_EQ(rejected_field(mars_job({{"type", "drag_tracking"}, {"reference", {{"bank_deg", {1, 2}}}}})),
              "spec.control.reference.drag_mps2");
    EXPECT_EQ(
        rejected_field(mars_job({{"type", "drag_tracking"}, {"reference", reference_nodes}, {"zeta", -1}})),
        "spec.control.zeta");
    // The normalised spec validates again as it is.
    const json v =
        aga::api::validate_job(mars_job({{"type", "drag_tracking"}, {"reference", reference_nodes}}));
    EXPECT_NO_THROW(aga::api::validate_job(v));
    EXPECT_EQ(v["spec"]["control"]["reference"]["theta_deg"].size(), 6u);
}

TEST(GuidanceSpecs, InlineDragProfileIsTracked) {
    // A drag profile given as numbers (e.g. from another tool) instead of a reference control.
    const auto ref = aga::api::run_job(mars_job(reference_nodes));
    aga::SimulationSettings s = aga::api::read_simulate_spec(mars_job(reference_nodes)["spec"], {}).settings;
    aga::guidance::NodeProfile p;
    p.theta_rad = aga::guidance::NodeProfile::default_theta_rad(6);
    p.bank_rad.assign(6, 110 * std::numbers::pi / 180);
    aga::guidance::ReversalSettings rv;
    rv.threshold_rad = std::numbers::pi / 180;
    aga::guidance::NodeController nc(p, rv);
    aga::guidance::DragTrackingSettings ts;
    ts.model = {s.body.mu_m3_s2, s.body.rotation_rate_rad_s, 11.1e3};
    const auto dr = aga::guidance::record_drag_reference(s, aga::build_models(s), nc, ts);
    json e = json::array(), d = json::array();
    for (std::size_t i = 0; i < dr.energy_j_kg.size(); i += 8) {
        e.push_back(dr.energy_j_kg[i]);
        d.push_back(dr.drag_mps2[i]);
    }
    const json sm =
        summary({{"type", "drag_tracking"},
                 {"reference",
                  {{"energy_j_kg", e}, {"drag_mps2", d}, {"theta_deg", {0, 180}}, {"bank_deg", {110, 110}}}},
                 {"reversal", {{"threshold_deg", 1.0}}}},
                -11.4);
    EXPECT_NEAR(sm["v_inf_out_mps"].get<double>(), ref.result["summary"]["v_inf_out_mps"].get<double>(),
                150.0);
}

namespace {
json montecarlo_job(int samples, unsigned seed) {
    json j = mars_job({{"type", "drag_tracking"}, {"reference", reference_nodes}});
    j["type"] = "montecarlo";
    j["spec"]["samples"] = samples;
    j["spec"]["seed"] = seed;
    j["spec"]["dispersions"] = {{"flight_path_angle_deg", 0.1},
                                {"velocity_mps", 10.0},
                                {"density_scale", 0.1},
                                {"cl_scale", 0.05},
                                {"cd_scale", 0.05}};
    return j;
}
}  // namespace

TEST(MonteCarlo, StatisticsAgainstTheReferenceAndReproducibleBySeed) {
    const auto a = aga::api::run_job(montecarlo_job(16, 3));
    const json& s = a.result["summary"];
    EXPECT_EQ(s["samples"], 16);
    for (const char* k : {"velocity_bending_deg", "v_inf_out_mps", "inclination_out_deg", "max_g_load",
                          "max_heat_flux_w_cm2"})
        for (const char* f : {"mean", "std", "min", "max", "reference"})
            EXPECT_TRUE(s[k].contains(f)) << k << "." << f;
    EXPECT_EQ(s["exit_reasons"]["exited_atmosphere"], 16);
    // Drag tracking holds V_inf+ close to the reference through the dispersions (Table 9.1: a few per cent).
    EXPECT_LT(std::abs(s["v_inf_out_mps"]["difference_pct"].get<double>()), 3.0);
    EXPECT_GT(s["v_inf_out_mps"]["std"].get<double>(), 0.0);
    ASSERT_EQ(a.result["samples"].size(), 16u);
    // The same seed gives the same samples, whatever the thread count.
    json one = montecarlo_job(16, 3);
    one["spec"]["threads"] = 1;
    const auto b = aga::api::run_job(one);
    EXPECT_EQ(a.result["samples"], b.result["samples"]);
    const auto c = aga::api::run_job(montecarlo_job(16, 4));
    EXPECT_NE(a.result["samples"], c.result["samples"]);
}

TEST(MonteCarlo, OffsetsGiveTheCasesOfTable91AndBadSpecsNameTheField) {
    json steep = montecarlo_job(1, 1);
    steep["spec"]["dispersions"] = {{"flight_path_angle_deg", {{"offset", -0.3}}}};
    const auto r = aga::api::run_job(steep);
    EXPECT_NEAR(r.result["samples"][0]["dispersed"]["flight_path_angle_deg"].get<double>(), -11.8, 1e-12);
    json bad = montecarlo_job(1, 1);
    bad["spec"]["dispersions"]["wind"] = 1;
    EXPECT_EQ(rejected_field(bad), "spec.dispersions.wind");
    bad = montecarlo_job(1, 1);
    bad["spec"]["dispersions"]["density_scale"] = -1;
    EXPECT_EQ(rejected_field(bad), "spec.dispersions.density_scale");
    bad = montecarlo_job(1, 1);
    bad["spec"]["dispersions"]["atmosphere"] = {{"model", "tabulated"}, {"altitude_m", {0}}};
    EXPECT_EQ(rejected_field(bad).rfind("spec.dispersions.atmosphere", 0), 0u) << rejected_field(bad);
}

// Altitude hold (guidance::AltitudeHoldController): the constant-altitude cruise of the seed's
// optimised AGAs (Figs. 8.2a, 8.5a) as a feedback law. Mars 9 km/s, Table 7.1 state, a vehicle
// with L/D = 5 so that the lift can hold the altitude for a while.
namespace {
json hold_job(double altitude_m, double exit_theta_deg) {
    json j =
        mars_job({{"type", "altitude_hold"}, {"altitude_m", altitude_m}, {"exit_theta_deg", exit_theta_deg}});
    j["spec"]["vehicle"]["aerodynamics"] = {{"model", "constant"}, {"cl", 0.25}, {"cd", 0.05}};
    return j;
}
}  // namespace

TEST(AltitudeHold, HoldsTheAltitudeThenExits) {
    const double h_ref = 55e3, exit_deg = 40.0;
    const auto out = aga::api::run_job(hold_job(h_ref, exit_deg));
    const json& s = out.result["summary"];
    EXPECT_EQ(s["exit_reason"], "exited_atmosphere");
    EXPECT_GT(s["atmospheric_bending_deg"].get<double>(), exit_deg);
    ASSERT_TRUE(out.trajectory);
    const auto& cols = out.trajectory->columns;
    auto col = [&](const char* n) {
        return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
    };
    const std::size_t ih = col("altitude_m"), it = col("atmospheric_bending_deg"), ib = col("bank_deg");
    const std::size_t itime = col("time_s");
    // From the first time the vehicle is within 200 m of the altitude: after 60 s (four time
    // constants 1/(ζω) = 14 s of the law's second-order response at ω = 0.1 rad/s, ζ = 0.7) it
    // stays within 100 m until the exit angle; the bank magnitude falls as the vehicle slows (less
    // vertical lift needed, the seed's Section 8.2) and stays beyond 90° (lift down: faster than
    // circular).
    double t_capture = NAN, worst = 0.0, first_bank = NAN, last_bank = NAN;
    int held = 0;
    for (const auto& row : out.trajectory->rows) {
        if (row[it] >= exit_deg) break;
        if (std::isnan(t_capture) && std::abs(row[ih] - h_ref) < 200.0) t_capture = row[itime];
        if (std::isnan(t_capture) || row[itime] < t_capture + 60.0) continue;
        worst = std::max(worst, std::abs(row[ih] - h_ref));
        if (std::isnan(first_bank)) first_bank = std::abs(row[ib]);
        last_bank = std::abs(row[ib]);
        EXPECT_GT(std::abs(row[ib]), 90.0);
        ++held;
    }
    ASSERT_FALSE(std::isnan(t_capture));
    EXPECT_GT(held, 60);  // seconds at the altitude (1 s output)
    EXPECT_LT(worst, 100.0);
    EXPECT_LT(last_bank, first_bank);
    // A higher hold altitude costs less energy: V_inf+ is larger.
    const json high = aga::api::run_job(hold_job(60e3, exit_deg)).result["summary"];
    EXPECT_GT(high["v_inf_out_mps"].get<double>(), s["v_inf_out_mps"].get<double>());
}

TEST(AltitudeHold, BadSettingsNameTheField) {
    json j = hold_job(55e3, 40.0);
    j["spec"]["control"].erase("altitude_m");
    EXPECT_EQ(rejected_field(j), "spec.control.altitude_m");
    j = hold_job(55e3, 40.0);
    j["spec"]["control"]["natural_frequency_rad_s"] = 0.0;
    EXPECT_EQ(rejected_field(j), "spec.control.natural_frequency_rad_s");
    j = hold_job(55e3, 40.0);
    j["spec"]["control"]["exit_bank_deg"] = 200.0;
    EXPECT_EQ(rejected_field(j), "spec.control.exit_bank_deg");
}

// Tuning ζ, ω of the drag tracker with SADE before the Monte Carlo run (Section 9.1: the gains
// that match the reference's atmospheric bending angle): the reported error is the mean
// |θ - θ_ref| of the tuning cases flown with the tuned gains, the run is reproducible, and the
// gains lie inside their bounds.
TEST(MonteCarlo, TunesTheTrackerGains) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_drag_tracking.json");
    json job = json::parse(in);
    job["spec"]["samples"] = 4;
    job["spec"]["tune"] = {{"zeta_bounds", {0.3, 1.5}},
                           {"omega_bounds_rad_s", {0.05, 0.3}},
                           {"population", 7},
                           {"generations", 2},
                           {"cases", 2}};
    const json r = aga::api::run_job(job).result;
    ASSERT_TRUE(r.contains("tuning"));
    const json& t = r["tuning"];
    const double zeta = t["zeta"].get<double>(), omega = t["omega_rad_s"].get<double>();
    EXPECT_GE(zeta, 0.3);
    EXPECT_LE(zeta, 1.5);
    EXPECT_GE(omega, 0.05);
    EXPECT_LE(omega, 0.3);
    EXPECT_EQ(t["evaluations"].get<long>(), 7 * 3);
    const double theta_ref = r["reference"]["atmospheric_bending_deg"].get<double>();
    double err = 0.0;
    for (int i = 0; i < 2; ++i)
        err += std::abs(r["samples"][i]["atmospheric_bending_deg"].get<double>() - theta_ref);
    EXPECT_NEAR(err / 2.0, t["mean_abs_theta_error_deg"].get<double>(), 1e-9);
    const json again = aga::api::run_job(job).result;
    EXPECT_EQ(again["tuning"], t);
    json bad = job;
    bad["spec"]["tune"]["cases"] = 5;
    EXPECT_EQ(rejected_field(bad), "spec.tune.cases");
    bad = job;
    bad["spec"]["tune"]["zeta_bounds"] = {1.5, 0.3};
    EXPECT_EQ(rejected_field(bad), "spec.tune.zeta_bounds");
    bad = job;
    bad["spec"]["control"] = {{"type", "constant"}, {"bank_deg", 0}};
    EXPECT_EQ(rejected_field(bad), "spec.tune");
}

// Angle-of-attack modulation of the altitude hold (the seed's recommendation, Section 10.2):
// with the waverider database (C_L rising with α), the cruise holds the altitude with the bank at
// 180° (lift straight down, nothing sideways: no reversals needed) and α inside its range.
TEST(AltitudeHold, AngleOfAttackModulationKeepsTheLiftVertical) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_waverider.json");
    json j = json::parse(in);
    j["type"] = "simulate";
    j["spec"]["initial_state"]["flight_path_angle_deg"] = -13.5;
    const double h_ref = 40e3, exit_deg = 60.0;
    j["spec"]["control"] = {{"type", "altitude_hold"},
                            {"altitude_m", h_ref},
                            {"exit_theta_deg", exit_deg},
                            {"alpha_bounds_deg", {-1.0, 10.0}},
                            {"reversal", {{"mode", "none"}}}};
    const auto out = aga::api::run_job(j);
    EXPECT_EQ(out.result["summary"]["exit_reason"], "exited_atmosphere");
    const auto& cols = out.trajectory->columns;
    auto col = [&](const char* n) {
        return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
    };
    const std::size_t ih = col("altitude_m"), it = col("atmospheric_bending_deg"), ib = col("bank_deg"),
                      ia = col("angle_of_attack_deg"), itime = col("time_s");
    double t_capture = NAN;
    int cruise = 0;
    for (const auto& row : out.trajectory->rows) {
        if (row[it] >= exit_deg) break;
        if (std::isnan(t_capture) && std::abs(row[ih] - h_ref) < 200.0) t_capture = row[itime];
        if (std::isnan(t_capture) || row[itime] < t_capture + 60.0) continue;
        ++cruise;
        EXPECT_NEAR(std::abs(row[ib]), 180.0, 1e-6) << row[itime];
        EXPECT_GT(row[ia], -1.0);
        EXPECT_LT(row[ia], 10.0);
        EXPECT_LT(std::abs(row[ih] - h_ref), 100.0);
    }
    EXPECT_GT(cruise, 100);
    json bad = j;
    bad["spec"]["control"]["alpha_bounds_deg"] = {5.0, 1.0};
    EXPECT_EQ(rejected_field(bad), "spec.control.alpha_bounds_deg");
}

// The constant-altitude AGA law. At constant r with all the lift vertical (down, faster than
// circular), L = V²/r - g and dV/dt = -D = -L / (L/D); with dθ = V dt / r this gives
//   d(V² - g r)/dθ = -2 (V² - g r) / (L/D),  so  V² - g r ∝ exp(-2θ / (L/D)).
// Flown here on a non-rotating Mars without J2 (so the law's assumptions hold) by the altitude
// hold with α modulation (bank 0/180°, no lateral lift) and a C_L(α), C_D(α) table of constant
// L/D = 4: ln(V² - g r) against θ over the cruise must have the slope -2/(L/D) within 1 %.
TEST(AltitudeHold, ConstantAltitudeCruiseFollowsTheAnalyticLaw) {
    const double ld = 4.0, h_ref = 80e3, exit_deg = 120.0;
    json j = mars_job({{"type", "altitude_hold"},
                       {"altitude_m", h_ref},
                       {"exit_theta_deg", exit_deg},
                       {"alpha_bounds_deg", {1.0, 30.0}},
                       {"reversal", {{"mode", "none"}}}},
                      -12.0);
    j["spec"]["body"] = {{"name", "Mars"}, {"rotation_rate_rad_s", 0.0}};
    j["spec"]["perturbations"] = {{"j2", false}, {"sun", false}};
    j["spec"]["vehicle"]["aerodynamics"] = {{"model", "table"},
                                            {"alpha_deg", {0.0, 10.0, 20.0, 30.0}},
                                            {"cl", {0.0, 0.4, 0.8, 1.2}},
                                            {"cd", {0.0, 0.1, 0.2, 0.3}}};
    const auto out = aga::api::run_job(j);
    ASSERT_TRUE(out.trajectory);
    const auto& cols = out.trajectory->columns;
    auto col = [&](const char* n) {
        return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
    };
    const std::size_t ih = col("altitude_m"), it = col("atmospheric_bending_deg"), itime = col("time_s"),
                      ix = col("x_m"), iv = col("airspeed_mps"), ib = col("bank_deg");
    const double mu = 4.282837362069909e13;
    double t_capture = NAN;
    std::vector<double> th, lnw;
    for (const auto& row : out.trajectory->rows) {
        if (row[it] >= exit_deg - 5.0) break;
        if (std::isnan(t_capture) && std::abs(row[ih] - h_ref) < 200.0) t_capture = row[itime];
        if (std::isnan(t_capture) || row[itime] < t_capture + 60.0) continue;
        ASSERT_NEAR(std::abs(row[ib]), 180.0, 1e-6) << "lift not all vertical at t = " << row[itime];
        const double r = std::sqrt(row[ix] * row[ix] + row[ix + 1] * row[ix + 1] + row[ix + 2] * row[ix + 2]);
        const double w = row[iv] * row[iv] - mu / r;
        ASSERT_GT(w, 0.0);
        th.push_back(row[it] * std::numbers::pi / 180.0);
        lnw.push_back(std::log(w));
    }
    ASSERT_GT(th.size(), 50u);
    ASSERT_GT(th.back() - th.front(), 0.5);  // at least ~30° of cruise
    // Least-squares slope of ln(V² - g r) over θ.
    double st = 0, sl = 0, stt = 0, stl = 0;
    const double n = static_cast<double>(th.size());
    for (std::size_t k = 0; k < th.size(); ++k)
        st += th[k], sl += lnw[k], stt += th[k] * th[k], stl += th[k] * lnw[k];
    const double slope = (n * stl - st * sl) / (n * stt - st * st);
    EXPECT_NEAR(slope, -2.0 / ld, 0.01 * 2.0 / ld) << "over theta " << th.front() * 180 / std::numbers::pi
                                                   << "-" << th.back() * 180 / std::numbers::pi << " deg";
    // And end to end: the ratio of V² - g r at the two ends of the cruise.
    const double predicted = std::exp(-2.0 * (th.back() - th.front()) / ld);
    EXPECT_NEAR(std::exp(lnw.back() - lnw.front()) / predicted, 1.0, 0.01);
}
