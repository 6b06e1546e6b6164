// Simulated aerogravity assists in a tour (docs/tours.md, "Simulated AGA capability"): the table's
// points against passes simulated directly from entry states this test builds from the conic
// itself, the interpolated table against held-out passes, the choice of the cheapest reachable
// V∞⁺ on a table whose answer is known, the flown AGA against a separately run patch pass, the
// GA comparison, the cache, and bad input named by field.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "aga/api/job.hpp"
#include "aga/body.hpp"
#include "aga/tour/capability.hpp"
#include "rejected_field.hpp"

using aga::api::json;
using aga::test::rejected_field;

namespace {

constexpr double deg = 3.14159265358979323846 / 180.0;

json example() {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/tour_emj_aga.json");
    return json::parse(in);
}

// The example with a coarse table (3 V∞ x 4 exit angles) and a short search.
json coarse() {
    json j = example();
    json& a = j["spec"]["sequence"][1];
    a["capability_grid"] = {{"v_inf_min_mps", 5000},
                            {"v_inf_max_mps", 9000},
                            {"v_inf_points", 3},
                            {"exit_theta_max_deg", 80},
                            {"exit_theta_points", 4}};
    j["spec"]["search"] = {{"population", 16}, {"generations", 60}, {"steps", 2}, {"seeds", {1, 2}}};
    j["spec"].erase("compare_ga");
    return j;
}

// The capability pass' entry built here from the conic: V∞ along +x, the orbit in the x-z plane with
// its angular momentum along -y (B = -z), periapsis radius rp, on the incoming branch at radius ri.
// Perifocal P = x/e - z sqrt(e² - 1)/e (so the incoming asymptote is +x), Q = h x P.
std::pair<std::vector<double>, std::vector<double>> entry_state(double v_inf, double mu, double rp,
                                                                double ri) {
    const double e = 1.0 + rp * v_inf * v_inf / mu, p = rp * (1.0 + e), s = std::sqrt(e * e - 1.0);
    const double P[3] = {1.0 / e, 0.0, -s / e};
    const double h[3] = {0.0, -1.0, 0.0};
    const double Q[3] = {h[1] * P[2] - h[2] * P[1], h[2] * P[0] - h[0] * P[2], h[0] * P[1] - h[1] * P[0]};
    const double nu = -std::acos((p / ri - 1.0) / e);
    const double k = std::sqrt(mu / p);
    std::vector<double> r(3), v(3);
    for (int i = 0; i < 3; ++i) {
        r[i] = ri * (std::cos(nu) * P[i] + std::sin(nu) * Q[i]);
        v[i] = k * (-std::sin(nu) * P[i] + (e + std::cos(nu)) * Q[i]);
    }
    return {r, v};
}

// A `simulate` job of one altitude-hold pass of the example's vehicle from that entry.
json direct_pass(const json& aga_entry, double v_inf, double exit_theta_deg) {
    const auto mars = *aga::builtin_body("Mars");
    const double h = aga_entry["pass_altitude_km"].get<double>() * 1e3;
    const double hi = aga_entry["interface_altitude_km"].get<double>() * 1e3;
    const auto [r, v] = entry_state(v_inf, mars.mu_m3_s2, mars.radius_m + h, mars.radius_m + hi);
    json spec = {{"body", "Mars"},
                 {"epoch", 0.0},
                 {"initial_state", {{"position_m", r}, {"velocity_mps", v}}},
                 {"control",
                  {{"type", "altitude_hold"},
                   {"altitude_m", h},
                   {"exit_theta_deg", exit_theta_deg},
                   {"reversal", {{"mode", "plane"}, {"threshold_deg", 3.0}}}}}};
    for (const char* k : {"vehicle", "atmosphere", "perturbations", "integrator"}) spec[k] = aga_entry[k];
    return aga::api::run_job({{"type", "simulate"}, {"spec", spec}}).result["summary"];
}

aga::tour::Capability capability_of(const json& c) {
    aga::tour::Capability cap;
    cap.interface_radius_m = c["interface_radius_km"].get<double>() * 1e3;
    cap.mu_m3_s2 = aga::builtin_body("Mars")->mu_m3_s2;
    for (const auto& row : c["rows"]) {
        aga::tour::CapabilityRow r;
        r.v_inf_mps = row["v_inf_mps"];
        for (const auto& p : row["points"]) {
            aga::tour::CapabilityPoint q;
            q.exit_theta_rad = p["exit_theta_deg"].get<double>() * deg;
            q.feasible = p["feasible"];
            q.ratio = p["v_inf_ratio"].is_null() ? NAN : p["v_inf_ratio"].get<double>();
            q.turn_rad = p["turn_deg"].is_null() ? NAN : p["turn_deg"].get<double>() * deg;
            q.atmospheric_turn_rad = p["atmospheric_turn_deg"].get<double>() * deg;
            r.points.push_back(q);
        }
        cap.rows.push_back(r);
    }
    for (const auto& p : cap.rows[0].points) cap.exit_theta_rad.push_back(p.exit_theta_rad);
    return cap;
}

}  // namespace

// A table whose answer is known: at every |V∞⁻| the pass of exit 30° keeps 0.8 of V∞ and turns it
// 60°, the pass of exit 60° keeps 0.5 and turns it 90°.
TEST(TourCapability, ChoiceOnAKnownTable) {
    aga::tour::CapabilityGrid g;
    g.v_inf_mps = {4000, 8000};
    g.exit_theta_rad = {30 * deg, 60 * deg};
    g.interface_radius_m = 3.5e6;
    g.mu_m3_s2 = 4.28e13;
    g.fly = [](double, double th) {
        aga::tour::CapabilityPoint p;
        p.feasible = true;
        p.ratio = th < 45 * deg ? 0.8 : 0.5;
        p.turn_rad = th < 45 * deg ? 60 * deg : 90 * deg;
        return p;
    };
    const aga::tour::Capability c = aga::tour::build_capability(g);
    ASSERT_EQ(c.rows.size(), 2u);
    // Front: the flyby above the atmosphere (grazing turn), then both passes.
    ASSERT_EQ(c.rows[0].front.size(), 3u);
    EXPECT_TRUE(c.rows[0].front[0].analytic);
    EXPECT_NEAR(c.rows[0].front[0].turn_rad, 2 * std::asin(1 / (1 + 3.5e6 * 16e6 / 4.28e13)), 1e-15);
    // V∞⁺ exactly the exit-60° pass' at 6000 m/s: no Δv, the pass chosen.
    const aga::Vec3 in(6000, 0, 0);
    const aga::Vec3 out = 3000.0 * aga::Vec3(std::cos(90 * deg), std::sin(90 * deg), 0);
    const auto ch = aga::tour::capability_choice(c, in, out);
    EXPECT_LT(ch.dv_mps, 1e-6);
    EXPECT_NEAR(ch.sample.exit_theta_rad, 60 * deg, 1e-6);
    // Half way between the passes (exit 45°): the interpolated pass, ratio 0.65 and turn 75°.
    const aga::Vec3 mid = 0.65 * 6000.0 * aga::Vec3(std::cos(75 * deg), std::sin(75 * deg), 0);
    const auto cm = aga::tour::capability_choice(c, in, mid);
    EXPECT_LT(cm.dv_mps, 1e-3);
    EXPECT_NEAR(cm.sample.exit_theta_rad, 45 * deg, 1e-6);
    // A small turn at kept speed: the flyby above the atmosphere, no Δv.
    const auto cg =
        aga::tour::capability_choice(c, in, 6000.0 * aga::Vec3(std::cos(5 * deg), std::sin(5 * deg), 0));
    EXPECT_TRUE(cg.sample.analytic);
    EXPECT_LT(cg.dv_mps, 1e-9);
    // Outside the table: only the flyby above the atmosphere, the closed-form distance.
    const aga::Vec3 fast(9000, 0, 0);
    const auto co = aga::tour::capability_choice(c, fast, 9000.0 * aga::Vec3(0, 1, 0));
    EXPECT_FALSE(co.covered);
    const double graze = 2 * std::asin(1 / (1 + 3.5e6 * 81e6 / 4.28e13));
    EXPECT_NEAR(co.dv_mps, 2 * 9000 * std::sin(0.5 * (90 * deg - graze)), 1e-6);
}

TEST(TourCapability, BadInputNamesTheField) {
    json j = coarse();
    j["spec"]["sequence"][1].erase("vehicle");
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].vehicle");
    j = coarse();
    j["spec"]["sequence"][1]["vehicle"]["mass_kg"] = -1;
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].vehicle.mass_kg");
    j = coarse();
    j["spec"]["sequence"][1]["capability_grid"]["v_inf_points"] = 17;
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].capability_grid.v_inf_points");
    j = coarse();
    j["spec"]["sequence"][1]["capability_grid"]["exit_theta_points"] = 33;
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].capability_grid.exit_theta_points");
    j = coarse();
    j["spec"]["sequence"][1]["capability_grid"]["v_inf_max_mps"] = 4000;
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].capability_grid.v_inf_max_mps");
    j = coarse();
    j["spec"]["sequence"][1]["capability"] = "tabulated";
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].capability");
    j = coarse();
    j["spec"]["sequence"][1]["lift_to_drag"] = 7;  // a constant-L/D key
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].lift_to_drag");
    j = coarse();
    j["spec"]["sequence"][1]["interface_altitude_km"] = 40;  // below the hold altitude
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].interface_altitude_km");
    j = coarse();
    j["spec"]["sequence"][1]["angle_of_attack_deg"] = 400;
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].angle_of_attack_deg");
    j = coarse();
    j["spec"]["sequence"][1]["limits"]["max_g_load"] = 0;
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].limits.max_g_load");
    j = coarse();
    j["spec"]["sequence"][1] = {{"body", "Mars"}, {"model", "ga"}};
    j["spec"]["compare_ga"] = true;
    EXPECT_EQ(rejected_field(j), "spec.compare_ga");
    // The normalised document reads back to itself.
    const json v = aga::api::validate_job(coarse());
    EXPECT_EQ(aga::api::validate_job(v), v);
}

// The table's points are the passes a `simulate` job flies from the conic's entry, and the
// interpolated table reproduces held-out passes.
TEST(TourCapability, TableAgainstDirectPasses) {
    const json job = coarse();
    const json r = aga::api::run_job(job).result;
    const json& aga_entry = r["spec"]["sequence"][1];
    const json& table = r["capabilities"][0]["table"];
    ASSERT_EQ(table["rows"].size(), 3u);
    ASSERT_EQ(table["rows"][0]["points"].size(), 4u);
    // A grid point: V∞ 7000 m/s, exit 40°.
    const json& p = table["rows"][1]["points"][1];
    ASSERT_EQ(p["exit_theta_deg"], 40.0);
    const json d = direct_pass(aga_entry, 7000.0, 40.0);
    EXPECT_NEAR(p["v_inf_ratio"].get<double>(),
                d["v_inf_out_at_infinity_mps"].get<double>() / d["v_inf_in_at_infinity_mps"].get<double>(),
                1e-6);
    EXPECT_NEAR(p["turn_deg"].get<double>(), d["velocity_bending_deg"].get<double>(), 1e-4);
    EXPECT_NEAR(p["max_g_load"].get<double>(), d["max_g_load"].get<double>(), 1e-4);
    EXPECT_NEAR(p["max_heat_flux_w_cm2"].get<double>(), d["max_heat_flux_w_cm2"].get<double>(), 1e-3);

    // Held out: between the rows and between the exit angles, the bilinear table against passes
    // flown there. The stated accuracy at this grid (2 km/s, 20°; docs/tours.md): the kept
    // fraction to 0.025 and the turn to 3.5° (measured 0.019 and 3.3°).
    const aga::tour::Capability cap = capability_of(table);
    double worst_ratio = 0.0, worst_turn = 0.0;
    for (double v : {6000.0, 8000.0})
        for (double th : {30.0, 50.0, 70.0}) {
            const auto s = aga::tour::capability_at(cap, v, th * deg);
            if (!s.feasible) continue;
            const json q = direct_pass(aga_entry, v, th);
            const double ratio =
                q["v_inf_out_at_infinity_mps"].get<double>() / q["v_inf_in_at_infinity_mps"].get<double>();
            worst_ratio = std::max(worst_ratio, std::abs(s.ratio - ratio));
            worst_turn =
                std::max(worst_turn, std::abs(s.turn_rad / deg - q["velocity_bending_deg"].get<double>()));
        }
    RecordProperty("worst_ratio_error", std::to_string(worst_ratio));
    RecordProperty("worst_turn_error_deg", std::to_string(worst_turn));
    std::printf("held-out: worst ratio error %.4f, worst turn error %.3f deg\n", worst_ratio, worst_turn);
    EXPECT_LT(worst_ratio, 0.025);
    EXPECT_LT(worst_turn, 3.5);
}

// The flown AGA is the patch pass its spec describes, run on its own, and the B-plane angle puts
// the turn in the plane of V∞⁻ and the required V∞⁺; a second run finds the table in the cache.
TEST(TourCapability, FlownAgaIsAPatchPass) {
    std::vector<json> details;
    aga::api::JobContext ctx;
    ctx.progress_detail = [&](const json& d) { details.push_back(d); };
    const json r = aga::api::run_job(example(), ctx).result;
    // Progress: the table's passes first, the search's steps, the flown AGAs last.
    ASSERT_GE(details.size(), 3u);
    EXPECT_EQ(details.front()["phase"], "capability");
    EXPECT_EQ(details.front()["passes"], 132);
    EXPECT_EQ(details[1]["step"], 1);
    EXPECT_EQ(details.back()["phase"], "flying");
    const json& f = r["flybys"][0];
    ASSERT_EQ(f["capability"], "simulated");
    ASSERT_TRUE(f.contains("flown"));
    const json& fl = f["flown"];
    ASSERT_FALSE(fl.value("above_atmosphere", false));
    const json pr = aga::api::run_job({{"type", "patch"}, {"spec", fl["patch_spec"]}}).result;
    const json& ps = pr["summary"];
    EXPECT_EQ(ps["aga"]["v_inf_out_at_infinity_mps"], fl["flown_v_inf_out_magnitude_mps"]);
    EXPECT_EQ(ps["aga"]["max_g_load"], fl["max_g_load"]);
    EXPECT_EQ(ps["aga"]["max_heat_flux_w_cm2"], fl["max_heat_flux_w_cm2"]);
    // The patch's arrival V∞ is the leg's (ecliptic), to the job's rounding.
    const json& vin = r["legs"][0]["v_inf_arrival_mps"];
    EXPECT_NEAR(ps["v_inf_in_mps"].get<double>(),
                std::hypot(vin[0].get<double>(), vin[1].get<double>(), vin[2].get<double>()), 1e-6);
    // Correction = |flown - targeted|, recomputed here.
    double c2 = 0.0;
    for (int i = 0; i < 3; ++i) {
        const double d =
            fl["flown_v_inf_out_mps"][i].get<double>() - fl["targeted_v_inf_out_mps"][i].get<double>();
        c2 += d * d;
    }
    EXPECT_NEAR(fl["correction_dv_mps"].get<double>(), std::sqrt(c2), 1e-6);
    EXPECT_LT(fl["table_direction_error_deg"].get<double>(), 10.0);
    EXPECT_EQ(r["summary"]["flown_agas_miss"], fl["miss"]);
    // The GA pass of the same arrival (no atmosphere) turns V∞ in the targeted plane: its V∞⁺ is
    // within 1° of the plane of V∞⁻ and the required V∞⁺ (J2000 components, as the patch reports).
    const auto v3 = [](const json& v) {
        return aga::Vec3(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
    };
    const double eps = 84381.448 / 3600.0 * deg;  // the obliquity of J2000 (IAU 1976)
    const auto to_j2000 = [&](const aga::Vec3& e) {
        return aga::Vec3(e.x(), std::cos(eps) * e.y() - std::sin(eps) * e.z(),
                         std::sin(eps) * e.y() + std::cos(eps) * e.z());
    };
    const aga::Vec3 a = to_j2000(v3(vin)), b = to_j2000(v3(fl["targeted_v_inf_out_mps"]));
    const aga::Vec3 n = a.cross(b).normalized();
    const aga::Vec3 ga = v3(ps["v_inf_out_ga_vector_j2000_mps"]).normalized();
    EXPECT_LT(std::abs(std::asin(ga.dot(n))) / deg, 1.0);
    EXPECT_GT(ga.dot(b.normalized()), a.normalized().dot(b.normalized()));  // turned toward V∞⁺

    // Side by side: the GA problem solved too, and the saving is the difference of the totals.
    const json& cmp = r["comparison"];
    EXPECT_EQ(cmp["ga"]["flybys"][0]["model"], "ga");
    EXPECT_EQ(cmp["aga"]["total_dv_mps"], r["summary"]["total_dv_mps"]);
    EXPECT_NEAR(cmp["dv_saved_mps"].get<double>(),
                cmp["ga"]["total_dv_mps"].get<double>() - cmp["aga"]["total_dv_mps"].get<double>(), 1e-9);

    // The same spec again in this process: the table comes from the cache, the result is the same.
    const json again = aga::api::run_job(example()).result;
    EXPECT_TRUE(again["capabilities"][0]["cached"].get<bool>());
    EXPECT_EQ(again["capabilities"][0]["table"], r["capabilities"][0]["table"]);
    EXPECT_EQ(again["flybys"], r["flybys"]);
}

// A flown AGA that costs more than the table said: with a coarser table (2 km/s, 20°) the tour's
// Mars pass flown costs 31.6 m/s more than the table's correction, a miss at no tolerance and not
// at 100 m/s; the second run finds the table in the cache (the tolerance does not decide it).
TEST(TourCapability, AMissIsReported) {
    json j = example();
    j["spec"].erase("compare_ga");
    json& a = j["spec"]["sequence"][1];
    a["capability_grid"]["v_inf_points"] = 6;
    a["capability_grid"]["exit_theta_points"] = 6;
    a["flown_tolerance_mps"] = 0;
    const json r = aga::api::run_job(j).result;
    const json& fl = r["flybys"][0]["flown"];
    const double excess = fl["correction_dv_mps"].get<double>() - fl["model_dv_mps"].get<double>();
    EXPECT_GT(excess, 0.0);
    EXPECT_LT(excess, 100.0);
    EXPECT_TRUE(fl["miss"].get<bool>());
    EXPECT_TRUE(fl["within_limits"].get<bool>());
    EXPECT_TRUE(r["summary"]["flown_agas_miss"].get<bool>());
    bool warned = false;
    for (const auto& w : r["warnings"])
        warned = warned || (w["code"] == "aga_flown_miss" && w["field"] == "spec.sequence[1]");
    EXPECT_TRUE(warned);
    EXPECT_EQ(r["headline"].back()["name"], "flown_agas");
    EXPECT_EQ(r["headline"].back()["value"], "miss");

    a["flown_tolerance_mps"] = 100;
    const json again = aga::api::run_job(j).result;
    EXPECT_TRUE(again["capabilities"][0]["cached"].get<bool>());
    EXPECT_FALSE(again["flybys"][0]["flown"]["miss"].get<bool>());
    EXPECT_EQ(again["headline"].back()["value"], "hit");
}

// At given dates (no search) the GA tour is the same dates with the Mars flyby unpowered, and the
// simulated AGA is flown as after a search: the example's best dates give the example's tour.
TEST(TourCapability, GivenDates) {
    json j = example();
    const json r = aga::api::run_job(j).result;
    json dates = json::array(
        {r["legs"][0]["departure_tdb_s"], r["legs"][0]["arrival_tdb_s"], r["legs"][1]["arrival_tdb_s"]});
    for (const char* k : {"launch_window", "time_of_flight_days", "search"}) j["spec"].erase(k);
    j["spec"]["dates"] = dates;
    const json d = aga::api::run_job(j).result;
    EXPECT_NEAR(d["summary"]["total_dv_mps"].get<double>(), r["summary"]["total_dv_mps"].get<double>(), 1e-3);
    EXPECT_EQ(d["comparison"]["time_saved_days"], 0.0);
    EXPECT_EQ(d["comparison"]["ga"]["legs"][0]["departure"], d["legs"][0]["departure"]);
    EXPECT_TRUE(d["capabilities"][0]["cached"].get<bool>());
    EXPECT_NEAR(d["flybys"][0]["flown"]["correction_dv_mps"].get<double>(),
                r["flybys"][0]["flown"]["correction_dv_mps"].get<double>(), 1.0);
}
