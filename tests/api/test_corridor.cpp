// The `corridor` job (docs/studies.md, "Corridor"): every boundary within 0.01 deg of a brute-force
// scan of the same passes, with the right cause, and the feasible band between them.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <thread>

#include "aga/api/job.hpp"
#include "example_job.hpp"
#include "rejected_field.hpp"

using aga::api::json;

namespace {

json mars_spec() {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    json spec = json::parse(in)["spec"];
    spec["integrator"]["tolerance"] = 1e-8;
    spec["integrator"]["output_interval_s"] = 10.0;
    return spec;
}

// The field a corridor spec is refused at (aga::test::k_accepted when it is not).
std::string field_of(const json& spec) {
    return aga::test::rejected_field({{"type", "corridor"}, {"spec", spec}});
}

// The brute-force side: simulate jobs on a 0.01-deg grid, read as docs/studies.md ("Corridor")
// defines the outcomes and limits, and every change between neighbours (at their midpoint).
struct Brute {
    std::vector<std::pair<double, std::string>> changes;  // (fpa, what changed)
};

Brute brute_force(const json& spec, double lo, double hi, double step, double max_g, double max_q,
                  double max_heat) {
    const int n = static_cast<int>(std::lround((hi - lo) / step)) + 1;
    std::vector<std::array<std::string, 4>> state(n);
    std::vector<std::thread> pool;
    for (int w = 0; w < 2; ++w)
        pool.emplace_back([&, w] {
            for (int i = w; i < n; i += 2) {
                json job = {{"type", "simulate"}, {"spec", spec}};
                job["spec"].erase("corridor");
                job["spec"]["initial_state"]["flight_path_angle_deg"] = hi - step * i;
                const json s = aga::api::run_job(job).result["summary"];
                const std::string reason = s["exit_reason"];
                std::string outcome =
                    reason == "impact"                                                            ? "impact"
                    : reason == "exited_atmosphere" && s["eccentricity_out"].get<double>() >= 1.0 ? "skip-out"
                                                                                                  : "capture";
                state[i] = {outcome, s["max_g_load"].get<double>() > max_g ? "g" : "",
                            s["max_heat_flux_w_cm2"].get<double>() > max_q ? "q" : "",
                            s["heat_load_j_cm2"].get<double>() > max_heat ? "heat_load" : ""};
            }
        });
    for (auto& t : pool) t.join();
    Brute b;
    for (int i = 0; i + 1 < n; ++i)
        for (int a = 0; a < 4; ++a)
            if (state[i][a] != state[i + 1][a])
                b.changes.emplace_back(
                    hi - step * (i + 0.5),
                    a == 0 ? state[i + 1][0] : (state[i][a].empty() ? state[i + 1][a] : state[i][a]));
    return b;
}

}  // namespace

TEST(Corridor, BoundariesMatchABruteForceScanWithTheirCauses) {
    json spec = mars_spec();
    const double lo = -12.0, hi = -9.0, max_g = 10.0, max_q = 15.0, max_heat = 1500.0;
    spec["corridor"] = {{"flight_path_angle_bounds_deg", {lo, hi}},
                        {"max_g_load", max_g},
                        {"max_heat_flux_w_cm2", max_q},
                        {"max_heat_load_j_cm2", max_heat}};
    aga::api::JobContext ctx;
    ctx.threads = 2;
    const json s = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}, ctx).result["summary"];
    const Brute brute = brute_force(spec, lo, hi, 0.01, max_g, max_q, max_heat);
    const json& bs = s["boundaries"];
    ASSERT_EQ(bs.size(), brute.changes.size()) << s.dump(1);
    ASSERT_GE(bs.size(), 4u) << "the test should cross q, heat load, capture and g";
    std::set<std::string> causes;
    for (std::size_t i = 0; i < bs.size(); ++i) {
        // Both lists run shallow to steep.
        EXPECT_NEAR(bs[i]["flight_path_angle_deg"].get<double>(), brute.changes[i].first, 0.01)
            << bs[i].dump();
        EXPECT_EQ(bs[i]["cause"], brute.changes[i].second) << bs[i].dump();
        causes.insert(bs[i]["cause"].get<std::string>());
        if (i) {
            EXPECT_LT(bs[i]["flight_path_angle_deg"].get<double>(),
                      bs[i - 1]["flight_path_angle_deg"].get<double>());
        }
    }
    EXPECT_EQ(causes, (std::set<std::string>{"q", "heat_load", "capture", "g"}));
    // The band inside every limit: from the shallow bound to the first limit crossed (q here).
    ASSERT_TRUE(s["feasible_deg"].is_array()) << s.dump(1);
    EXPECT_DOUBLE_EQ(s["feasible_deg"][1].get<double>(), hi);
    EXPECT_DOUBLE_EQ(s["feasible_deg"][0].get<double>(), bs[0]["flight_path_angle_deg"].get<double>());
    EXPECT_NEAR(s["width_deg"].get<double>(), hi - bs[0]["flight_path_angle_deg"].get<double>(), 1e-12);
    // Bisection, not a fine grid: far fewer passes than the 0.001-deg grid (3000).
    EXPECT_LT(s["passes"].get<int>(), 150);
}

TEST(Corridor, NoFeasibleBandIsNullAndBadSpecsNameTheField) {
    json spec = mars_spec();
    spec["corridor"] = {{"flight_path_angle_bounds_deg", {-14.0, -12.0}}};  // captured throughout
    const json s = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}).result["summary"];
    EXPECT_TRUE(s["feasible_deg"].is_null()) << s.dump();
    EXPECT_EQ(s["width_deg"], 0.0);

    json bad = spec;
    bad["corridor"]["flight_path_angle_bounds_deg"] = {-8.0, -12.0};
    EXPECT_EQ(field_of(bad), "spec.corridor.flight_path_angle_bounds_deg");
    bad = spec;
    bad["corridor"]["max_g_load"] = -1;
    EXPECT_EQ(field_of(bad), "spec.corridor.max_g_load");
    bad = spec;
    bad["corridor"]["v_inf_mps"] = {5000.0};
    EXPECT_EQ(field_of(bad), "spec.corridor.v_inf_mps");
    bad = spec;
    bad["initial_state"]["velocity_mps"] = -3;
    EXPECT_EQ(field_of(bad), "spec.initial_state.velocity_mps");
}

// The scan's passes (coarse_count per V-infinity) are counted against --max-sweep-cases: 5,000
// V-infinities of 2,000 passes each is 10^7 passes, a 400 before anything runs.
TEST(Corridor, TheScanIsBoundedAsAProduct) {
    json spec = mars_spec();
    spec["corridor"] = {{"flight_path_angle_bounds_deg", {-14.0, -12.0}}, {"coarse_count", 2000}};
    aga::api::ValidationContext small;
    small.limits.max_sweep_cases = 1000;
    try {
        aga::api::validate_job({{"type", "corridor"}, {"spec", spec}}, small);
        ADD_FAILURE() << "2,000 passes accepted under a limit of 1,000";
    } catch (const aga::api::ValidationError& e) {
        EXPECT_EQ(e.field(), "spec.corridor.coarse_count");
        EXPECT_NE(std::string(e.what()).find("--max-sweep-cases"), std::string::npos) << e.what();
    }
    json chart = aga::api::testing::example_job("corridor_chart_mars.json");
    json v = json::array();
    for (int i = 0; i < 5000; ++i) v.push_back(5000.0 + i);
    chart["spec"]["corridor"]["v_inf_mps"] = v;
    chart["spec"]["corridor"]["coarse_count"] = 2000;
    try {
        aga::api::validate_job(chart);
        ADD_FAILURE() << "10^7 passes accepted";
    } catch (const aga::api::ValidationError& e) {
        EXPECT_EQ(e.field(), "spec.corridor.v_inf_mps");
    }
}

TEST(Corridor, APatchArrivalIsRetargetedByItsFlightPathAngle) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/patch_rosetta_mars_vinf.json");
    json spec = json::parse(in)["spec"];
    spec["corridor"] = {{"flight_path_angle_bounds_deg", {-16.0, -8.0}}, {"coarse_count", 9}};
    aga::api::JobContext ctx;
    ctx.threads = 2;
    const json s = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}, ctx).result["summary"];
    ASSERT_FALSE(s["boundaries"].empty()) << s.dump(1);
    // Each outcome boundary separates what a patch job flown 0.002 deg either side reports.
    for (const auto& b : s["boundaries"]) {
        if (!b.contains("outcomes")) continue;
        for (int side = 0; side < 2; ++side) {
            json job = {{"type", "patch"}, {"spec", spec}};
            job["spec"].erase("corridor");
            job["spec"]["targeting"]["flight_path_angle_deg"] =
                b["flight_path_angle_deg"].get<double>() + (side ? -0.002 : 0.002);
            const json aga = aga::api::run_job(job).result["aga"];
            const std::string reason = aga["exit_reason"];
            const std::string outcome =
                reason == "impact" ? "impact"
                : reason == "exited_atmosphere" && aga["eccentricity_out"].get<double>() >= 1.0
                    ? (aga["max_g_load"].get<double>() < 1e-3 ? "miss" : "skip-out")
                    : "capture";
            EXPECT_EQ(outcome, b["outcomes"][side]) << b.dump();
        }
    }
}

namespace {

// A row of a corridor's table by its column names.
json row_of(const json& table, const json& row) {
    json r = json::object();
    for (std::size_t i = 0; i < table["columns"].size(); ++i)
        r[table["columns"][i].get<std::string>()] = row[i];
    return r;
}

json simulate_at(json spec, double fpa) {
    spec.erase("corridor");
    spec["initial_state"]["flight_path_angle_deg"] = fpa;
    return aga::api::run_job({{"type", "simulate"}, {"spec", spec}}).result["summary"];
}

}  // namespace

// goal "success": a pass counts only when it also lands within the tolerances of the target (the
// Monte Carlo's success criteria), so a constant bank's band shrinks to the angles around the one
// whose pass is the target, each edge where a pass flown either side crosses the tolerance.
TEST(Corridor, TheSuccessGoalCountsOnlyPassesOnTheTarget) {
    json spec = mars_spec();
    const json at = simulate_at(spec, -11.0);
    const double d0 = at["velocity_bending_deg"], i0 = at["inclination_out_deg"];
    const double tol_d = 0.5, tol_i = 0.1;
    aga::api::JobContext ctx;
    ctx.threads = 2;
    // The band on the target is narrower than a default scan's spacing (0.15 deg here), which
    // would step over it: a scan of 0.01 deg.
    spec["corridor"] = {
        {"flight_path_angle_bounds_deg", {-12.0, -9.0}}, {"coarse_count", 301}, {"tolerance_deg", 1e-3}};
    const json flyby = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}, ctx).result["summary"];
    spec["corridor"]["goal"] = "success";
    spec["corridor"]["success"] = {{"target_bending_deg", d0},
                                   {"target_inclination_deg", i0},
                                   {"bending_tolerance_deg", tol_d},
                                   {"inclination_tolerance_deg", tol_i}};
    const json r = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}, ctx).result;
    const json& s = r["summary"];
    ASSERT_TRUE(s["feasible_deg"].is_array()) << s.dump(1);
    const double steep = s["feasible_deg"][0], shallow = s["feasible_deg"][1];
    EXPECT_LT(steep, -11.0);
    EXPECT_GT(shallow, -11.0);
    EXPECT_GT(s["width_deg"].get<double>(), 0.0);
    EXPECT_LT(s["width_deg"].get<double>(), 0.25 * flyby["width_deg"].get<double>()) << flyby.dump(1);
    EXPECT_EQ(s["success"]["target_from"], "success");
    EXPECT_EQ(s["success"]["velocity_bending_deg"], d0);
    // Every pass flown: feasible exactly when it leaves on a hyperbola on the target.
    for (const auto& row : r["table"]["rows"]) {
        const json p = row_of(r["table"], row);
        const bool on = p["outcome"] == "skip-out" &&
                        std::abs(p["velocity_bending_deg"].get<double>() - d0) <= tol_d &&
                        std::abs(p["inclination_out_deg"].get<double>() - i0) <= tol_i;
        EXPECT_EQ(p["feasible"].get<bool>(), on) << p.dump();
    }
    // Both edges are target boundaries: a pass 0.002 deg inside is on the target, one outside not.
    int edges = 0;
    for (const auto& b : s["boundaries"]) {
        if (b["cause"] != "target") continue;
        const double f = b["flight_path_angle_deg"];
        const bool steeper = b["missed"] == "steeper";
        const json in = simulate_at(spec, f + (steeper ? 0.002 : -0.002));
        const json out = simulate_at(spec, f + (steeper ? -0.002 : 0.002));
        // The missed side leaves off the target; the other is on it, or not leaving at all.
        ASSERT_TRUE(out["velocity_bending_deg"].is_number()) << b.dump();
        EXPECT_GT(std::abs(out["velocity_bending_deg"].get<double>() - d0), tol_d) << b.dump();
        if (in["velocity_bending_deg"].is_number()) {
            EXPECT_LE(std::abs(in["velocity_bending_deg"].get<double>() - d0), tol_d) << b.dump();
        }
        if (std::abs(f - steep) < 2e-3 || std::abs(f - shallow) < 2e-3) ++edges;
    }
    EXPECT_EQ(edges, 2) << s.dump(1);

    json bad = spec;
    bad["corridor"]["success"].erase("target_bending_deg");
    EXPECT_EQ(field_of(bad), "spec.corridor.success.target_bending_deg");
    bad = spec;
    bad["corridor"]["success"]["bending_tolerance_deg"] = 0.0;
    EXPECT_EQ(field_of(bad), "spec.corridor.success.bending_tolerance_deg");
    bad = spec;
    bad["corridor"]["goal"] = "flyby";
    EXPECT_EQ(field_of(bad), "spec.corridor.success");
    bad = spec;
    bad["corridor"]["success"] = {{"reference", {{"type", "constant"}, {"bank_deg", 400.0}}}};
    EXPECT_EQ(field_of(bad), "spec.corridor.success.reference.bank_deg");
    // A predictor-corrector's own targets are the default; without them a target is required.
    bad = spec;
    bad["control"] = {{"type", "predictor_corrector"}, {"target_bending_deg", 28.0}};
    bad["corridor"]["success"] = json::object();
    EXPECT_EQ(field_of(bad), aga::test::k_accepted);
    bad["control"].erase("target_bending_deg");
    EXPECT_EQ(field_of(bad), "spec.corridor.success.target_bending_deg");
}

// The guided corridor: the predictor-corrector flown over the entry angles recovers the target
// (Table 9.1's Mars 9 km/s pass, the reference |sigma| = 110 deg node profile) over a band many
// times wider than the reference profile flown open loop, which hits it only near its own entry
// angle (Hess, Section 9.3.3: the allowable entry flight-path-angle offset). Out-of-reach entries
// are `unreachable`, not failures of the job.
TEST(Corridor, AGuidedCorridorIsTheBandThePredictorCorrectorRecovers) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    json spec = json::parse(in)["spec"];
    spec["initial_state"]["flight_path_angle_deg"] = -11.5;
    const json reference = {{"type", "nodes"},
                            {"bank_deg", {110, 110, 110, 110, 110, 110}},
                            {"reversal", {{"mode", "inclination"}, {"threshold_deg", 1.0}}}};
    spec["control"] = reference;
    const json ref = simulate_at(spec, -11.5);
    aga::api::JobContext ctx;
    ctx.threads = 2;
    spec["corridor"] = {{"flight_path_angle_bounds_deg", {-13.0, -10.0}},
                        {"coarse_count", 11},
                        {"tolerance_deg", 0.01},
                        {"goal", "success"},
                        {"success", {{"reference", reference}}}};
    const json open = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}, ctx).result["summary"];
    spec["control"] = {{"type", "predictor_corrector"},
                       {"target_bending_deg", ref["velocity_bending_deg"]},
                       {"target_inclination_deg", ref["inclination_out_deg"]}};
    const json r = aga::api::run_job({{"type", "corridor"}, {"spec", spec}}, ctx).result;
    const json& s = r["summary"];
    EXPECT_EQ(s["success"]["target_from"], "success.reference");
    EXPECT_NEAR(s["success"]["velocity_bending_deg"].get<double>(), ref["velocity_bending_deg"].get<double>(),
                1e-12);
    ASSERT_TRUE(s["feasible_deg"].is_array()) << s.dump(1);
    // Table 9.1's steep (-12.0) and shallow (-11.4) entries are inside the band.
    EXPECT_LT(s["feasible_deg"][0].get<double>(), -12.0) << s.dump(1);
    EXPECT_GT(s["feasible_deg"][1].get<double>(), -11.4) << s.dump(1);
    EXPECT_GE(s["width_deg"].get<double>(), 5.0 * open["width_deg"].get<double>()) << open.dump(1);
    bool unreachable = false;
    for (const auto& row : r["table"]["rows"]) {
        const json p = row_of(r["table"], row);
        unreachable = unreachable || p["outcome"] == "unreachable";
        if (!p["feasible"].get<bool>()) continue;
        EXPECT_LE(
            std::abs(p["velocity_bending_deg"].get<double>() - ref["velocity_bending_deg"].get<double>()),
            0.1)
            << p.dump();
        EXPECT_LE(std::abs(p["inclination_out_deg"].get<double>() - ref["inclination_out_deg"].get<double>()),
                  0.1)
            << p.dump();
    }
    EXPECT_TRUE(unreachable) << "the scan should reach entries the guidance cannot recover";
}
