// The `tour` job (docs/api.md, "tour"): bad input named by field, the result's shape and its
// invariants, progress, reproducibility, an AGA flyby.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>

#include "aga/api/job.hpp"
#include "rejected_field.hpp"

using aga::api::json;
using aga::api::ValidationError;
using aga::test::rejected_field;

namespace {

// A small Earth-Venus-Earth-Jupiter tour with a short search.
json small_tour() {
    return json::parse(R"({"type": "tour", "spec": {
      "sequence": [{"body": "Earth"}, {"body": "Venus"}, {"body": "Earth", "model": "ga"}, {"body": "Jupiter"}],
      "launch_window": {"earliest": "2030-01-01T00:00:00 TDB", "latest": "2031-01-01T00:00:00 TDB"},
      "time_of_flight_days": [[80, 400], [200, 700], [400, 1500]],
      "launch": {"v_inf_free_mps": 3000, "v_inf_max_mps": 5000},
      "arrival": {"type": "v_inf"},
      "search": {"population": 16, "generations": 30, "steps": 3, "seeds": [5, 6]}}})");
}

}  // namespace

TEST(TourJob, ValidAndNormalised) {
    const json v = aga::api::validate_job(small_tour());
    EXPECT_EQ(v["spec"]["ephemeris"], "jpl_approximate");
    EXPECT_EQ(v["spec"]["sequence"][1]["model"], "powered_ga");
    EXPECT_EQ(aga::api::validate_job(v), v);  // reading the normalised document again
    json j = small_tour();
    j["spec"]["launch_window"]["earliest"] = 946728000.123456;  // TDB seconds kept as given
    const json w = aga::api::validate_job(j);
    EXPECT_EQ(w["spec"]["launch_window"]["earliest"], 946728000.123456);
    EXPECT_EQ(aga::api::validate_job(w), w);
}

TEST(TourJob, BadInputNamesTheField) {
    std::string msg;
    json j = small_tour();
    j["spec"]["sequence"][1]["body"] = "Vulcan";
    EXPECT_EQ(rejected_field(j, &msg), "spec.sequence[1].body");
    EXPECT_NE(msg.find("Vulcan"), std::string::npos);

    j = small_tour();
    j["spec"]["sequence"][1] = {
        {"body", "Mercury"}, {"model", "aga"}, {"lift_to_drag", 7}, {"pass_altitude_km", 50}};
    EXPECT_EQ(rejected_field(j, &msg), "spec.sequence[1].model");
    EXPECT_NE(msg.find("atmosphere"), std::string::npos);

    j = small_tour();
    j["spec"]["sequence"][1] = {{"body", "Venus"}, {"model", "aga"}, {"pass_altitude_km", 50}};
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].lift_to_drag");

    j = small_tour();
    j["spec"]["time_of_flight_days"][0] = {400, 80};
    EXPECT_EQ(rejected_field(j, &msg), "spec.time_of_flight_days[0]");

    j = small_tour();
    j["spec"]["time_of_flight_days"][2] = {100, 100};
    EXPECT_EQ(rejected_field(j), "spec.time_of_flight_days[2]");

    j = small_tour();
    j["spec"]["time_of_flight_days"].erase(2);
    EXPECT_EQ(rejected_field(j), "spec.time_of_flight_days");

    j = small_tour();
    j["spec"]["launch_window"]["latest"] = "2029-01-01T00:00:00 TDB";
    EXPECT_EQ(rejected_field(j), "spec.launch_window.latest");

    j = small_tour();
    j["spec"]["launch_window"]["earliest"] = "1700-01-01T00:00:00 TDB";
    EXPECT_EQ(rejected_field(j), "spec.launch_window.earliest");

    j = small_tour();
    j["spec"]["sequence"] = json::array();
    for (int k = 0; k < 13; ++k) j["spec"]["sequence"].push_back({{"body", k % 2 ? "Venus" : "Earth"}});
    EXPECT_EQ(rejected_field(j, &msg), "spec.sequence");
    EXPECT_NE(msg.find("12"), std::string::npos);

    j = small_tour();
    j["spec"]["sequence"] = json::array({{{"body", "Earth"}}});
    EXPECT_EQ(rejected_field(j), "spec.sequence");

    j = small_tour();
    j["spec"]["sequence"][0]["model"] = "ga";  // the departure body is not a flyby
    EXPECT_EQ(rejected_field(j), "spec.sequence[0].model");

    j = small_tour();
    j["spec"]["sequence"][1]["min_periapsis_radius_km"] = 10.0;  // inside Venus
    EXPECT_EQ(rejected_field(j), "spec.sequence[1].min_periapsis_radius_km");

    j = small_tour();
    j["spec"]["arrival"] = {{"type", "orbit"}, {"periapsis_radius_km", 80000}, {"eccentricity", 1.2}};
    EXPECT_EQ(rejected_field(j), "spec.arrival.eccentricity");

    j = small_tour();
    j["spec"]["search"]["seeds"] = json::array();
    for (int k = 0; k < 65; ++k) j["spec"]["search"]["seeds"].push_back(k);
    EXPECT_EQ(rejected_field(j), "spec.search.seeds");

    j = small_tour();
    j["spec"]["search"]["population"] = 1000;
    j["spec"]["search"]["generations"] = 100000;
    EXPECT_EQ(rejected_field(j, &msg), "spec.search.generations");
    EXPECT_NE(msg.find("max-evaluations"), std::string::npos);

    j = small_tour();
    j["spec"]["ephemeris"] = "kernels";
    EXPECT_EQ(rejected_field(j), "spec.ephemeris");

    j = small_tour();
    j["spec"]["legs"] = 3;
    EXPECT_EQ(rejected_field(j), "spec.legs");
}

TEST(TourJob, ResultShapeProgressAndReproducibility) {
    std::vector<double> progress;
    std::vector<json> details;
    aga::api::JobContext ctx;
    ctx.progress = [&](double f) { progress.push_back(f); };
    ctx.progress_detail = [&](const json& d) { details.push_back(d); };
    const json r = aga::api::run_job(small_tour(), ctx).result;
    ASSERT_FALSE(progress.empty());
    EXPECT_EQ(progress.back(), 1.0);
    for (std::size_t i = 1; i < progress.size(); ++i) EXPECT_GE(progress[i], progress[i - 1]);
    ASSERT_EQ(details.size(), 3u);
    EXPECT_EQ(details.back()["step"], 3);
    EXPECT_EQ(details.back()["steps"], 3);

    const json& s = r["summary"];
    const json& legs = r["legs"];
    ASSERT_EQ(legs.size(), 3u);
    EXPECT_EQ(legs[0]["from"], "Earth");
    EXPECT_EQ(legs[2]["to"], "Jupiter");
    double tof = 0.0;
    for (std::size_t i = 0; i < legs.size(); ++i) {
        EXPECT_TRUE(legs[i]["departure"].is_string());
        EXPECT_TRUE(legs[i]["arrival"].is_string());
        EXPECT_EQ(legs[i]["v_inf_departure_mps"].size(), 3u);
        tof += (legs[i]["arrival_tdb_s"].get<double>() - legs[i]["departure_tdb_s"].get<double>()) / 86400.0;
        if (i > 0) {
            EXPECT_EQ(legs[i]["departure_tdb_s"], legs[i - 1]["arrival_tdb_s"]);
        }
    }
    EXPECT_NEAR(s["time_of_flight_days"].get<double>(), tof, 1e-6);
    auto norm = [](const json& v) {
        return std::hypot(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
    };
    EXPECT_NEAR(norm(legs[0]["v_inf_departure_mps"]), s["launch_v_inf_mps"].get<double>(), 1e-9);
    EXPECT_NEAR(norm(legs[2]["v_inf_arrival_mps"]), s["arrival_dv_mps"].get<double>(), 1e-9);  // a V∞ arrival
    EXPECT_NEAR(s["launch_dv_mps"].get<double>(), std::max(0.0, s["launch_v_inf_mps"].get<double>() - 3000),
                1e-9);
    double flybys = 0.0;
    for (const auto& f : r["flybys"]) flybys += f["dv_mps"].get<double>();
    EXPECT_NEAR(s["flyby_dv_mps"].get<double>(), flybys, 1e-9);
    EXPECT_NEAR(s["total_dv_mps"].get<double>(),
                s["launch_dv_mps"].get<double>() + flybys + s["arrival_dv_mps"].get<double>(), 1e-9);
    EXPECT_EQ(r["flybys"][1]["model"], "ga");
    EXPECT_EQ(r["headline"][0]["name"], "total_dv_mps");
    EXPECT_EQ(r["headline"][2]["limit"], 5000);

    // Seeded: the same document again (but the wall time).
    json again = aga::api::run_job(small_tour()).result;
    json a = r;
    a["search"].erase("wall_s");
    again["search"].erase("wall_s");
    EXPECT_EQ(a, again);
}

// An AGA at Venus (constant L/D): the result reports the atmospheric turn.
TEST(TourJob, AgaFlyby) {
    json j = small_tour();
    j["spec"]["sequence"][1] = {
        {"body", "Venus"}, {"model", "aga"}, {"lift_to_drag", 7}, {"pass_altitude_km", 80}};
    const json r = aga::api::run_job(j).result;
    const json& f = r["flybys"][0];
    EXPECT_EQ(f["model"], "aga");
    EXPECT_TRUE(f.contains("atmospheric_turn_deg"));
    EXPECT_GE(f["periapsis_radius_km"].get<double>(), 6051.8 + 80 - 1e-6);
}

// The built-in theory (ERFA) serves a tour too: the planets' barycentres, rotated to the ecliptic.
TEST(TourJob, BuiltinEphemeris) {
    json j = small_tour();
    j["spec"]["ephemeris"] = "builtin";
    const json r = aga::api::run_job(j).result;
    EXPECT_EQ(r["spec"]["ephemeris"], "builtin");
    EXPECT_EQ(r["legs"].size(), 3u);
    EXPECT_TRUE(std::isfinite(r["summary"]["total_dv_mps"].get<double>()));
}

// The Δv and time-of-flight front: its first point is the tour the legs describe.
TEST(TourJob, Front) {
    json j = small_tour();
    j["spec"]["search"]["objectives"] = "total_dv_and_time";
    const json r = aga::api::run_job(j).result;
    const json& front = r["front"];
    ASSERT_GE(front.size(), 2u);
    EXPECT_EQ(front[0]["total_dv_mps"], r["summary"]["total_dv_mps"]);
    EXPECT_EQ(front[0]["time_of_flight_days"], r["summary"]["time_of_flight_days"]);
    for (std::size_t k = 1; k < front.size(); ++k)
        EXPECT_LT(front[k]["time_of_flight_days"].get<double>(),
                  front[k - 1]["time_of_flight_days"].get<double>());
    EXPECT_EQ(r["headline"].back()["name"], "front_size");
    EXPECT_EQ(r["headline"].back()["value"], front.size());
    j["spec"]["search"]["objectives"] = "time";
    EXPECT_THROW(aga::api::validate_job(j), ValidationError);
}

// A cancellation seen while a step runs ends the job soon (every island's next evaluation throws),
// not after the step's whole budget: the flag goes up 0.3 s into a step of about 85 s.
TEST(TourJob, CancelledWithinAStep) {
    json j = small_tour();
    // MOEA/D (a front) runs every generation it is given (SADE may stop early once converged).
    j["spec"]["search"] = {{"objectives", "total_dv_and_time"},
                           {"population", 200},
                           {"generations", 20000},
                           {"steps", 1},
                           {"seeds", {1, 2}}};
    aga::api::JobContext ctx;
    const auto start = std::chrono::steady_clock::now();
    ctx.cancelled = [start] {
        return std::chrono::steady_clock::now() - start > std::chrono::milliseconds(300);
    };
    EXPECT_THROW(aga::api::run_job(j, ctx), aga::api::Cancelled);
    // The whole budget, 8e6 evaluations, takes about 85 s on two cores (800,400 took 8.5 s).
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 20.0);
}
