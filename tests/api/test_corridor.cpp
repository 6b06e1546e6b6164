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

    const auto field_of = [](const json& sp) {
        return aga::test::rejected_field({{"type", "corridor"}, {"spec", sp}});
    };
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
