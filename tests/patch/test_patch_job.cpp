// The `patch` job (docs/patch.md): Rosetta at Mars from the seed's Table 8.1 (J.R. Hess,
// Aerogravity assists, TU Delft, Section 8.1), with the built-in ephemeris and the DE405 fixture;
// the other arrival kinds; errors that name the field; exports.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "aga/api/job.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/spk_writer.hpp"
#include "aga/patch/patch.hpp"

using aga::api::JobContext;
using aga::api::json;
using aga::api::run_job;
using aga::api::ValidationError;

namespace {
const std::string de405 = std::string(AGA_TEST_DATA_DIR) + "/kernels/de405s_littleendian.bsp";

// The seed's Rosetta arrival: Table 8.1 adjusted state with the flight-path angle -15.8 deg
// that gives its V_inf- = 8.829 km/s (docs/validation.md).
json rosetta_job() {
    return json::parse(R"({"type": "patch", "spec": {
      "body": "Mars",
      "arrival": {"type": "entry_state", "epoch": "2007-02-25T01:54:00 UTC",
                  "initial_state": {"altitude_m": 162600.0, "latitude_deg": 45.07, "longitude_deg": -37.9,
                                    "velocity_mps": 10270.0, "flight_path_angle_deg": -15.8, "heading_deg": -78.05}},
      "vehicle": {"mass_kg": 800.0, "reference_area_m2": 6.67, "reference_area_scale": 10.0, "nose_radius_m": 1.0,
                  "aerodynamics": {"model": "constant", "cl": 0.2215, "cd": 0.63}},
      "atmosphere": {"model": "exponential"},
      "control": {"type": "constant", "bank_deg": 0.0},
      "integrator": {"max_time_s": 20000.0}
    }})");
}

std::string field_of(const json& job, const JobContext& ctx = {}) {
    try {
        run_job(job, ctx);
    } catch (const ValidationError& e) {
        return e.field() + ": " + e.what();
    }
    return "no error";
}
}  // namespace

TEST(PatchJob, RosettaGravityAssistMatchesSeed) {
    json job = rosetta_job();
    job["spec"]["arrival"]["initial_state"]["flight_path_angle_deg"] =
        -13.0;  // an AGA that exits with this vehicle
    const json res = run_job(job).result;
    const json& s = res["summary"];
    const json& h = s["heliocentric"];
    // Section 8.1: V_inf- 8.829 km/s, GA bending almost 16 deg, GA heliocentric speed -2.308 km/s.
    EXPECT_NEAR(s["v_inf_in_mps"].get<double>(), 8829.0, 60.0);
    EXPECT_NEAR(s["velocity_bending_ga_deg"].get<double>(), 15.9, 0.3);
    EXPECT_NEAR(h["delta_speed_ga_mps"].get<double>(), -2308.0, 80.0);
    EXPECT_EQ(s["ephemeris"], "builtin");
    EXPECT_EQ(h["frame"], "ECLIPJ2000");
    // Patched at the planet: before and after differ from the planet's velocity by V_inf.
    for (const char* k : {"before", "after_ga", "after_aga"}) {
        ASSERT_TRUE(h[k].is_object()) << k;
        for (const char* f : {"position_m", "velocity_mps", "speed_mps", "inclination_deg",
                              "inclination_j2000_deg", "raan_deg", "sma_m", "eccentricity"})
            EXPECT_TRUE(h[k].contains(f)) << k << "." << f;
    }
    const auto vb = h["before"]["velocity_mps"].get<std::vector<double>>();
    const auto va = h["after_ga"]["velocity_mps"].get<std::vector<double>>();
    const double dv = std::hypot(vb[0] - va[0], vb[1] - va[1], vb[2] - va[2]);
    // |V_inf+ - V_inf-| = 2 V_inf sin(delta / 2) for the GA.
    const double vinf = s["v_inf_in_mps"].get<double>(),
                 d = s["velocity_bending_ga_deg"].get<double>() * std::numbers::pi / 180;
    EXPECT_NEAR(dv, 2 * vinf * std::sin(d / 2), 5.0);
    // The AGA exits slower and bent further.
    EXPECT_EQ(s["exit_reason"], "exited_atmosphere");
    EXPECT_LT(s["v_inf_out_aga_mps"].get<double>(), s["v_inf_out_ga_mps"].get<double>());
    EXPECT_GT(s["velocity_bending_aga_deg"].get<double>(), s["velocity_bending_ga_deg"].get<double>());
    EXPECT_GT(s["max_g_load"].get<double>(), 1.0);
    // The entry state: rotating-frame values are the spec's.
    EXPECT_NEAR(s["entry"]["rotating"]["flight_path_angle_deg"].get<double>(), -13.0, 1e-9);
    EXPECT_NEAR(s["entry"]["rotating"]["velocity_mps"].get<double>(), 10270.0, 1e-6);
    EXPECT_TRUE(s["b_plane"].contains("b_dot_t_m"));
    for (const char* pass : {"ga", "aga"})
        for (const char* k : {"velocity_bending_deg", "v_inf_in_mps"})
            EXPECT_TRUE(s[pass][k].is_number()) << pass << "." << k;
}

TEST(PatchJob, Rosetta_DE405AgainstBuiltin) {
    aga::ephemeris::Ephemeris e;
    e.load(de405);
    JobContext ctx;
    ctx.ephemeris = &e;
    const json k = run_job(rosetta_job(), ctx).result["summary"];
    const json b = run_job(rosetta_job()).result["summary"];
    EXPECT_NE(k["ephemeris"].get<std::string>().find("de405s"), std::string::npos);
    // The pass is the same; only the planet's heliocentric state differs (builtin Mars within
    // 19,300 km and 4.2 m/s of DE405, docs/ephemeris.md), so the deltas agree within a few m/s.
    EXPECT_NEAR(k["velocity_bending_ga_deg"].get<double>(), b["velocity_bending_ga_deg"].get<double>(), 1e-6);
    EXPECT_NEAR(k["heliocentric"]["delta_speed_ga_mps"].get<double>(),
                b["heliocentric"]["delta_speed_ga_mps"].get<double>(), 10.0);
    EXPECT_NEAR(k["heliocentric"]["before"]["speed_mps"].get<double>(),
                b["heliocentric"]["before"]["speed_mps"].get<double>(), 10.0);
}

TEST(PatchJob, VInfinityArrivalReproducesTheEntryState) {
    const json first = run_job(rosetta_job()).result["summary"];
    json job = rosetta_job();
    job["spec"]["arrival"] = {{"type", "v_infinity"},
                              {"epoch", first["closest_approach_epoch_tdb_s"]},
                              {"frame", "J2000"},
                              {"v_inf_mps", first["v_inf_in_vector_j2000_mps"]},
                              {"b_plane_angle_deg", first["b_plane"]["angle_deg"]}};
    job["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}, {"flight_path_angle_deg", -15.8}};
    const json s = run_job(job).result["summary"];
    for (const char* k :
         {"latitude_deg", "longitude_deg", "velocity_mps", "flight_path_angle_deg", "heading_deg"})
        EXPECT_NEAR(s["entry"]["rotating"][k].get<double>(), first["entry"]["rotating"][k].get<double>(),
                    1e-5)
            << k;
    EXPECT_NEAR(s["entry"]["epoch_tdb_s"].get<double>(), first["entry"]["epoch_tdb_s"].get<double>(), 1e-3);
    // Retarget by periapsis altitude: the GA conic has that periapsis.
    job["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}, {"periapsis_altitude_m", 60000.0}};
    const json p = run_job(job).result["summary"];
    EXPECT_NEAR(p["b_plane"]["periapsis_altitude_m"].get<double>(), 60000.0, 1e-3);
    EXPECT_NEAR(p["b_plane"]["angle_deg"].get<double>(), first["b_plane"]["angle_deg"].get<double>(), 1e-9);
}

TEST(PatchJob, HeliocentricAndLambertArrivals) {
    aga::ephemeris::Ephemeris e;
    e.load(de405);
    JobContext ctx;
    ctx.ephemeris = &e;
    const double t = 225640800.0;
    const auto mars = e.state("499", "10", t, "ECLIPJ2000");
    // A heliocentric state 8 km/s faster than Mars, far outside its sphere of influence.
    json job = rosetta_job();
    Eigen::Vector3d v = mars.velocity_mps() + Eigen::Vector3d(-5000, -6000, 1000);
    job["spec"]["arrival"] = {
        {"type", "heliocentric"},
        {"epoch", t},
        {"frame", "ECLIPJ2000"},
        {"position_m", {mars.position_m().x() + 2e9, mars.position_m().y(), mars.position_m().z()}},
        {"velocity_mps", {v.x(), v.y(), v.z()}}};
    job["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}, {"periapsis_altitude_m", 300000.0}};
    // Periapsis above the interface: the error names the field.
    EXPECT_NE(field_of(job, ctx).find("spec.targeting.periapsis_altitude_m"), std::string::npos);
    job["spec"]["targeting"]["periapsis_altitude_m"] = 100000.0;
    const json s = run_job(job, ctx).result["summary"];
    EXPECT_NEAR(s["v_inf_in_mps"].get<double>(), std::sqrt(25e6 + 36e6 + 1e6), 1.0);
    const auto before = s["heliocentric"]["before"]["velocity_mps"].get<std::vector<double>>();
    EXPECT_NEAR(before[0], v.x(), 1e-3);  // patched at the planet: the given velocity is the one before
    // Lambert from Earth (Rosetta's third Earth swing-by was 2007-11-13; take a 300-day leg).
    json lj = rosetta_job();
    lj["spec"]["arrival"] = {{"type", "lambert"},
                             {"departure_body", "Earth"},
                             {"departure_epoch", t - 300 * 86400.0},
                             {"epoch", t}};
    lj["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}, {"periapsis_altitude_m", 100000.0}};
    const json l = run_job(lj, ctx).result;
    // The Lambert arc, propagated as a conic from the Earth's position, arrives at Mars.
    const auto earth = e.state("399", "10", t - 300 * 86400.0, "ECLIPJ2000");
    aga::State s0;
    const auto v1 = l["arrival"]["lambert"]["departure_velocity_ecliptic_mps"].get<std::vector<double>>();
    s0 << earth.position_m(), Eigen::Vector3d(v1[0], v1[1], v1[2]);
    const aga::State s1 = aga::patch::propagate_kepler(s0, 1.32712440042e20, 300 * 86400.0);
    EXPECT_LT((s1.head<3>() - mars.position_m()).norm(), 1e3);
    EXPECT_TRUE(std::isfinite(l["arrival"]["lambert"]["departure_v_inf_mps"].get<double>()));
    EXPECT_NEAR(l["summary"]["b_plane"]["periapsis_altitude_m"].get<double>(), 100000.0, 1e-3);
}

TEST(PatchJob, ErrorsNameTheField) {
    aga::ephemeris::Ephemeris e;
    e.load(de405);
    JobContext ctx;
    ctx.ephemeris = &e;
    // Ulysses at Jupiter 1992-02-08 is outside DE405's 1997-2010 coverage: no silent fallback.
    json job = rosetta_job();
    job["spec"]["body"] = "Jupiter";
    job["spec"]["arrival"] = {
        {"type", "v_infinity"}, {"epoch", "1992-02-08T12:00:00 TDB"}, {"v_inf_mps", {-13000, 0, 0}}};
    job["spec"]["targeting"] = {{"interface_altitude_m", 3200e3}, {"periapsis_altitude_m", 200e3}};
    std::string f = field_of(job, ctx);
    EXPECT_EQ(f.rfind("spec.arrival.epoch", 0), 0u) << f;
    EXPECT_NE(f.find("builtin"), std::string::npos) << f;
    // Interface above the sphere of influence.
    json j2 = rosetta_job();
    j2["spec"]["targeting"] = {{"interface_altitude_m", 2e9}};
    f = field_of(j2);
    EXPECT_EQ(f.rfind("spec.targeting.interface_altitude_m", 0), 0u) << f;
    // V_inf too small.
    json j3 = rosetta_job();
    j3["spec"]["arrival"] = {{"type", "v_infinity"}, {"epoch", 225640800.0}, {"v_inf_mps", {0.1, 0, 0}}};
    j3["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}, {"periapsis_altitude_m", 60000.0}};
    f = field_of(j3);
    EXPECT_EQ(f.rfind("spec.arrival", 0), 0u) << f;
    // An elliptic entry state is no hyperbola.
    json j4 = rosetta_job();
    j4["spec"]["arrival"]["initial_state"]["velocity_mps"] = 3000.0;
    f = field_of(j4);
    EXPECT_EQ(f.rfind("spec.arrival.initial_state", 0), 0u) << f;
    // An SPK arrival without kernels.
    json j5 = rosetta_job();
    j5["spec"]["arrival"] = {{"type", "spk"}, {"target", -226}, {"epoch", 225640000.0}};
    j5["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}};
    f = field_of(j5);
    EXPECT_EQ(f.rfind("spec.arrival", 0), 0u) << f;
    // A spacecraft the kernels do not hold.
    f = field_of(j5, ctx);
    EXPECT_EQ(f.rfind("spec.arrival.epoch", 0), 0u) << f;
    // Unknown key.
    json j6 = rosetta_job();
    j6["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}, {"foo", 1}};
    f = field_of(j6);
    EXPECT_EQ(f.rfind("spec.targeting.foo", 0), 0u) << f;
}

TEST(PatchJob, ExportsOemAndSpk) {
    json job = rosetta_job();
    job["spec"]["arrival"]["initial_state"]["flight_path_angle_deg"] = -13.0;
    job["spec"]["outputs"] = {{"oem", true}, {"spk", true}, {"spk_id", -901}};
    const auto out = run_job(job);
    const json& o = out.result["outputs"];
    const std::string oem = o["oem"].get<std::string>();
    EXPECT_EQ(oem.rfind("CCSDS_OEM_VERS = 3.0", 0), 0u);
    EXPECT_NE(oem.find("CENTER_NAME = MARS"), std::string::npos);
    EXPECT_NE(oem.find("REF_FRAME = EME2000"), std::string::npos);
    // Decode the SPK and read it back: the state at the entry epoch is the entry state (J2000).
    const std::string b = o["spk_base64"].get<std::string>();
    auto val = [](char c) -> int {
        if (c >= 'A' && c <= 'Z') return c - 'A';
        if (c >= 'a' && c <= 'z') return c - 'a' + 26;
        if (c >= '0' && c <= '9') return c - '0' + 52;
        return c == '+' ? 62 : 63;
    };
    std::string bytes;
    for (std::size_t i = 0; i + 3 < b.size(); i += 4) {
        const unsigned v = (val(b[i]) << 18) | (val(b[i + 1]) << 12) |
                           ((b[i + 2] == '=' ? 0 : val(b[i + 2])) << 6) |
                           (b[i + 3] == '=' ? 0 : val(b[i + 3]));
        bytes += static_cast<char>(v >> 16);
        if (b[i + 2] != '=') bytes += static_cast<char>((v >> 8) & 255);
        if (b[i + 3] != '=') bytes += static_cast<char>(v & 255);
    }
    const auto path = std::filesystem::temp_directory_path() / "aga_patch_test_export.bsp";
    std::ofstream(path, std::ios::binary) << bytes;
    aga::ephemeris::Ephemeris e;
    e.load(path.string());
    const json& entry = out.result["summary"]["entry"];
    const auto st = e.state("-901", "499", entry["epoch_tdb_s"].get<double>() + 10.0, "J2000",
                            aga::ephemeris::EphemerisMode::kernels);
    const auto row =
        out.trajectory->rows.at(10);  // 1 s output interval: row 10 is t = 10 s (planetocentric inertial)
    EXPECT_NEAR(st.position_m().norm(), std::hypot(row[1], row[2], row[3]), 1.0);
    EXPECT_NEAR(st.velocity_mps().norm(), std::hypot(row[4], row[5], row[6]), 1e-3);
    std::filesystem::remove(path);
}

TEST(PatchJob, CancellationAndProgress) {
    JobContext ctx;
    std::vector<double> progress;
    ctx.progress = [&](double f) { progress.push_back(f); };
    run_job(rosetta_job(), ctx);
    ASSERT_GE(progress.size(), 3u);
    EXPECT_EQ(progress.front(), 0.0);
    EXPECT_EQ(progress.back(), 1.0);
    ctx.cancelled = [] { return true; };
    EXPECT_THROW(run_job(rosetta_job(), ctx), aga::api::Cancelled);
}

namespace {
json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    return json::parse(in);
}
}  // namespace

// The shipped scenarios run and keep the figures docs/patch.md quotes (seed: Section 8.1, 8.2).
TEST(PatchExamples, RosettaAndUlysses) {
    aga::ephemeris::Ephemeris e;
    e.load(de405);
    JobContext ctx;
    ctx.ephemeris = &e;
    const json r = run_job(example("patch_rosetta_mars.json"), ctx).result["summary"];
    EXPECT_NE(r["ephemeris"].get<std::string>().find("de405s"), std::string::npos);
    EXPECT_NEAR(r["velocity_bending_ga_deg"].get<double>(), 16.0, 0.1);
    EXPECT_NEAR(r["heliocentric"]["delta_speed_ga_mps"].get<double>(), -2270.0, 5.0);
    EXPECT_NEAR(r["velocity_bending_aga_deg"].get<double>(), 49.6, 0.5);
    EXPECT_NEAR(r["heliocentric"]["delta_speed_aga_mps"].get<double>(), -1636.0, 20.0);
    const json v = run_job(example("patch_rosetta_mars_vinf.json"), ctx).result["summary"];
    EXPECT_NEAR(v["heliocentric"]["delta_speed_aga_mps"].get<double>(), -3596.0, 30.0);
    EXPECT_LT(v["heliocentric"]["delta_speed_aga_mps"].get<double>(),
              v["heliocentric"]["delta_speed_ga_mps"].get<double>());
    // Ulysses: built-in ephemeris asked for explicitly, so the loaded DE405 (no 1992 coverage) is not used.
    const json u = run_job(example("patch_ulysses_jupiter.json"), ctx).result["summary"];
    EXPECT_EQ(u["ephemeris"], "builtin");
    EXPECT_EQ(u["exit_reason"], "exited_atmosphere");
    EXPECT_NEAR(u["heliocentric"]["before"]["inclination_deg"].get<double>(), 2.74, 0.05);
}

// Patching at the sphere of influence instead of the planet: the same passes, heliocentric states
// taken at r_SOI (Laplace) on both sides; for Rosetta the GA Delta-v moves by ~0.1 km/s (the
// planet's velocity turns during the ~1.4 days inside), toward the actual swing-by's -2.32 km/s.
TEST(PatchJob, SphereOfInfluencePatching) {
    json job = rosetta_job();
    const json p = run_job(job).result["summary"];
    job["spec"]["patching"] = "soi";
    const json s = run_job(job).result["summary"];
    EXPECT_NE(s["heliocentric"]["patched"].get<std::string>().find("sphere of influence"), std::string::npos);
    EXPECT_NEAR(s["velocity_bending_ga_deg"].get<double>(), p["velocity_bending_ga_deg"].get<double>(), 1e-9);
    const double dp = p["heliocentric"]["delta_speed_ga_mps"].get<double>(),
                 ds = s["heliocentric"]["delta_speed_ga_mps"].get<double>();
    EXPECT_NEAR(ds, dp, 200.0);
    EXPECT_GT(std::abs(ds - dp), 1.0);  // the two patchings are really different computations
    // The SOI states are r_SOI from the planet.
    const auto pos = s["heliocentric"]["before"]["position_m"].get<std::vector<double>>();
    const auto ppos = p["heliocentric"]["before"]["position_m"].get<std::vector<double>>();
    EXPECT_GT(std::hypot(pos[0] - ppos[0], pos[1] - ppos[1], pos[2] - ppos[2]),
              0.5 * s["sphere_of_influence_m"].get<double>());
}

// Embedded optimisation (SADE over node bank magnitudes, planning::minimise_sade): the chosen
// control is a `nodes` control that, flown again as the spec's control, gives the same pass; the
// objective is the heliocentric speed after the AGA (patched at the planet).
TEST(PatchJob, EmbeddedOptimisationReturnsAFlyableControl) {
    json job = rosetta_job();
    job["spec"]["arrival"]["initial_state"]["flight_path_angle_deg"] = -13.0;
    job["spec"].erase("control");
    job["spec"]["optimize"] = {
        {"objective", "min_heliocentric_speed"}, {"nodes", 3}, {"population", 8}, {"generations", 3}};
    const json r = run_job(job).result;
    ASSERT_TRUE(r.contains("optimisation"));
    const json& o = r["optimisation"];
    EXPECT_EQ(o["control"]["type"], "nodes");
    EXPECT_EQ(o["control"]["bank_deg"].size(), 3u);
    EXPECT_GE(o["evaluations"].get<long>(), 8 * 4);
    const double speed = r["summary"]["heliocentric"]["after_aga"]["speed_mps"].get<double>();
    // Feasible or not, a leaving pass scores its heliocentric speed plus a penalty >= 0.
    EXPECT_LE(speed, o["objective_value"].get<double>() + 1e-6);
    json again = rosetta_job();
    again["spec"]["arrival"]["initial_state"]["flight_path_angle_deg"] = -13.0;
    again["spec"]["control"] = o["control"];
    const json a = run_job(again).result["summary"];
    EXPECT_NEAR(a["heliocentric"]["after_aga"]["speed_mps"].get<double>(), speed, 1e-6);
    // Unknown objectives name the field.
    job["spec"]["optimize"]["objective"] = "min_fuel";
    EXPECT_EQ(field_of(job).rfind("spec.optimize.objective", 0), 0u);
}

// The embedded optimisation with the entry flight-path angle and a constant angle of attack as
// decision variables (the seed optimises the entry angle too, Section 7.4) and two islands: the
// chosen entry is the reported angle, the returned targeting + control fly the same pass as a
// new patch job, and the islands are their seeds run alone.
TEST(PatchJob, EmbeddedOptimisationVariesTheEntryAngle) {
    json job = rosetta_job();
    job["spec"].erase("control");
    job["spec"]["optimize"] = {{"objective", "min_heliocentric_speed"},
                               {"nodes", 3},
                               {"population", 8},
                               {"generations", 2},
                               {"islands", 2},
                               {"seed", 7},
                               {"theta_span_deg", 90.0},
                               {"flight_path_angle_bounds_deg", {-14.0, -12.0}},
                               {"angle_of_attack_bounds_deg", {2.0, 6.0}}};
    const json r = run_job(job).result;
    const json& o = r["optimisation"];
    const double fpa = o["flight_path_angle_deg"].get<double>();
    EXPECT_GE(fpa, -14.0);
    EXPECT_LE(fpa, -12.0);
    EXPECT_NEAR(r["summary"]["entry"]["rotating"]["flight_path_angle_deg"].get<double>(), fpa, 1e-6);
    const double alpha = o["control"]["angle_of_attack_deg"].get<double>();
    EXPECT_GE(alpha, 2.0);
    EXPECT_LE(alpha, 6.0);
    EXPECT_EQ(o["control"]["theta_deg"].back().get<double>(), 90.0);
    ASSERT_EQ(o["islands"].size(), 2u);
    EXPECT_EQ(o["evaluations"].get<long>(), 2 * 8 * 3);
    // The arrival (V-infinity and B-plane angle) is kept; only |B| moves with the entry angle.
    const json plain = run_job(rosetta_job()).result["summary"];
    EXPECT_NEAR(r["summary"]["v_inf_in_mps"].get<double>(), plain["v_inf_in_mps"].get<double>(), 1e-3);
    EXPECT_NEAR(r["summary"]["b_plane"]["angle_deg"].get<double>(),
                plain["b_plane"]["angle_deg"].get<double>(), 1e-6);

    json again = rosetta_job();
    again["spec"]["control"] = o["control"];
    again["spec"]["targeting"] = o["targeting"];
    const json a = run_job(again).result["summary"];
    EXPECT_NEAR(a["heliocentric"]["after_aga"]["speed_mps"].get<double>(),
                r["summary"]["heliocentric"]["after_aga"]["speed_mps"].get<double>(), 1e-6);
    EXPECT_NEAR(a["velocity_bending_ga_deg"].get<double>(),
                r["summary"]["velocity_bending_ga_deg"].get<double>(), 1e-9);

    // Island k is seed + k run alone.
    for (std::size_t k = 0; k < 2; ++k) {
        json one = job;
        one["spec"]["optimize"]["islands"] = 1;
        one["spec"]["optimize"]["seed"] = 7 + static_cast<int>(k);
        const json o1 = run_job(one).result["optimisation"];
        EXPECT_EQ(o1["objective_value"].get<double>(), o["islands"][k]["objective_value"].get<double>());
    }

    // Bad bounds name the field.
    json bad = job;
    bad["spec"]["optimize"]["flight_path_angle_bounds_deg"] = {-12.0, -14.0};
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.flight_path_angle_bounds_deg", 0), 0u) << field_of(bad);
    bad["spec"]["optimize"]["flight_path_angle_bounds_deg"] = {-14.0, 5.0};
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.flight_path_angle_bounds_deg", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["optimize"]["angle_of_attack_deg"] = 3.0;
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.angle_of_attack_bounds_deg", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["optimize"]["islands"] = 0;
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.islands", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["optimize"]["population"] = 16.5;  // counts are whole numbers, not truncated
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.population", 0), 0u) << field_of(bad);
}

// The embedded optimisation of an altitude-hold cruise (law "altitude_hold": the hold altitude and
// the exit bending angle are the decision variables after the entry angle): the returned control
// flies the same pass again, and its variables lie in their bounds.
TEST(PatchJob, EmbeddedOptimisationOfAnAltitudeHold) {
    json job = rosetta_job();
    job["spec"].erase("control");
    job["spec"]["optimize"] = {{"objective", "min_heliocentric_speed"},
                               {"law", "altitude_hold"},
                               {"population", 8},
                               {"generations", 2},
                               {"flight_path_angle_bounds_deg", {-14.0, -11.0}},
                               {"altitude_bounds_m", {40e3, 80e3}},
                               {"exit_theta_bounds_deg", {20.0, 60.0}}};
    const json r = run_job(job).result;
    const json& c = r["optimisation"]["control"];
    EXPECT_EQ(c["type"], "altitude_hold");
    EXPECT_GE(c["altitude_m"].get<double>(), 40e3);
    EXPECT_LE(c["altitude_m"].get<double>(), 80e3);
    EXPECT_GE(c["exit_theta_deg"].get<double>(), 20.0);
    EXPECT_LE(c["exit_theta_deg"].get<double>(), 60.0);
    json again = rosetta_job();
    again["spec"]["control"] = c;
    again["spec"]["targeting"] = r["optimisation"]["targeting"];
    const json a = run_job(again).result["summary"];
    EXPECT_NEAR(a["heliocentric"]["after_aga"]["speed_mps"].get<double>(),
                r["summary"]["heliocentric"]["after_aga"]["speed_mps"].get<double>(), 1e-6);

    json bad = job;
    bad["spec"]["optimize"].erase("altitude_bounds_m");
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.altitude_bounds_m", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["optimize"]["law"] = "nodes";
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.altitude_bounds_m", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["optimize"]["modulate_alpha"] = true;  // without angle_of_attack_bounds_deg
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.modulate_alpha", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["optimize"]["law"] = "bang_bang";
    EXPECT_EQ(field_of(bad).rfind("spec.optimize.law", 0), 0u) << field_of(bad);
}

// The embedded optimisation scores a candidate with the heliocentric speed the result reports:
// V_inf+ at infinity (docs/patch.md, `patching`), not the osculating V_inf+ at the exit. With the g
// and heat-flux limits out of reach the chosen pass has no penalty, so its objective value is its
// reported speed. Ulysses at Jupiter checks a targeted entry (the entry angle optimised), Rosetta
// flown from its given entry state the other branch of patch::patched_v_inf_out_mps; an osculating
// objective would be 0.32 and 3.5 m/s off these two passes' reported speeds (docs/patch.md).
TEST(PatchJob, EmbeddedObjectiveIsTheReportedHeliocentricSpeed) {
    json u = example("patch_ulysses_jupiter_optimize.json");
    u["spec"]["optimize"].update({{"objective", "min_heliocentric_speed"},
                                  {"population", 8},
                                  {"generations", 2},
                                  {"islands", 1},
                                  {"max_g_load", 1e6},
                                  {"max_heat_flux_w_cm2", 1e9}});
    json r = run_job(u).result;
    ASSERT_EQ(r["summary"]["exit_reason"], "exited_atmosphere");
    EXPECT_NEAR(r["optimisation"]["objective_value"].get<double>(),
                r["summary"]["heliocentric"]["after_aga"]["speed_mps"].get<double>(), 1e-3);

    json m = rosetta_job();
    m["spec"]["arrival"]["initial_state"]["flight_path_angle_deg"] = -13.0;  // a pass that leaves
    m["spec"].erase("control");
    m["spec"]["optimize"] = {{"objective", "max_heliocentric_speed"},
                             {"nodes", 3},
                             {"population", 8},
                             {"generations", 2},
                             {"max_g_load", 1e6},
                             {"max_heat_flux_w_cm2", 1e9}};
    r = run_job(m).result;
    ASSERT_EQ(r["summary"]["exit_reason"], "exited_atmosphere");
    EXPECT_NEAR(-r["optimisation"]["objective_value"].get<double>(),
                r["summary"]["heliocentric"]["after_aga"]["speed_mps"].get<double>(), 1e-3);
}

// An SPK arrival: a two-body Mars approach (the Table 8.1 conic) written as an SPK type 13
// segment of target -999 wrt Mars (499), read back through the ephemeris with DE405 for Mars; the
// job takes the state a day before closest approach and must find the same conic and entry (a day before, it
// is outside the sphere of influence).
TEST(PatchJob, SpkArrivalFromAWrittenKernel) {
    const json first = run_job(rosetta_job()).result["summary"];
    const auto p = first["entry"]["state_j2000"]["position_m"].get<std::vector<double>>();
    const auto v = first["entry"]["state_j2000"]["velocity_mps"].get<std::vector<double>>();
    aga::State s0;
    s0 << p[0], p[1], p[2], v[0], v[1], v[2];
    const double t0 = first["entry"]["epoch_tdb_s"].get<double>();
    const double mu = 4.282837362e13;
    aga::ephemeris::SpkSegmentSpec seg;
    seg.target = -999;
    seg.center = 499;
    seg.name = "test approach";
    for (double dt = -3 * 86400.0; dt <= -600.0; dt += 600.0) {
        const aga::State s = aga::patch::propagate_kepler(s0, mu, dt);
        seg.samples.push_back({t0 + dt, s.head<3>(), s.tail<3>()});
    }
    const auto path = std::filesystem::temp_directory_path() / "aga_patch_test_approach.bsp";
    aga::ephemeris::write_spk(path.string(), {seg});
    aga::ephemeris::Ephemeris e;
    e.load(de405);
    e.load(path.string());
    JobContext ctx;
    ctx.ephemeris = &e;
    json job = rosetta_job();
    job["spec"]["arrival"] = {
        {"type", "spk"},
        {"target", -999},
        {"epoch", t0 - 43200.0}};  // 12 h before: inside the 5.5e8 m sphere of influence
    job["spec"]["targeting"] = {{"interface_altitude_m", 162600.0}};
    const json s = run_job(job, ctx).result["summary"];
    EXPECT_NEAR(s["closest_approach_epoch_tdb_s"].get<double>(),
                first["closest_approach_epoch_tdb_s"].get<double>(), 0.05);
    EXPECT_NEAR(s["entry"]["epoch_tdb_s"].get<double>(), t0, 0.05);
    EXPECT_NEAR(s["entry"]["rotating"]["flight_path_angle_deg"].get<double>(), -15.8, 1e-4);
    EXPECT_NEAR(s["entry"]["rotating"]["latitude_deg"].get<double>(), 45.07, 1e-4);
    EXPECT_NEAR(s["b_plane"]["b_dot_t_m"].get<double>(), first["b_plane"]["b_dot_t_m"].get<double>(), 50.0);
    EXPECT_NE(s["ephemeris"].get<std::string>().find("aga_patch_test_approach.bsp"), std::string::npos);
    // Past closest approach the SPK arrival is refused.
    job["spec"]["arrival"]["epoch"] = t0 + 3600.0;
    EXPECT_EQ(field_of(job, ctx).rfind("spec.arrival.epoch", 0), 0u);
    std::filesystem::remove(path);
}

TEST(PatchJob, ValidationChecksTheArrivalState) {
    json job = rosetta_job();
    job["spec"]["arrival"]["initial_state"]["heading_deg"] = "east";
    std::string f;
    try {
        aga::api::validate_job(job);
    } catch (const ValidationError& e) {
        f = e.field();
    }
    EXPECT_EQ(f, "spec.arrival.initial_state.heading_deg");
    // The normalised spec validates again as it is.
    const json n = aga::api::validate_job(rosetta_job());
    EXPECT_EQ(aga::api::validate_job(n), n);
}

// The optimised AGAs shipped in examples/ (the results of the patch_*_optimize.json examples,
// flown with their targeting and altitude-hold control) against the seed's chapter 8 figures.
TEST(PatchExamples, OptimisedAerogravityAssistsAgainstTheSeed) {
    // Rosetta, Section 8.1: AGA heliocentric speed change -6.160 km/s, V_inf+ 7.558 km/s, δ 65°
    // (GA almost 16°), in the same orbital plane, within 15 g and 500 W/cm².
    const json r = run_job(example("patch_rosetta_mars_aga.json")).result["summary"];
    EXPECT_EQ(r["exit_reason"], "exited_atmosphere");
    EXPECT_LT(r["delta_speed_aga_mps"].get<double>(), 0.95 * -6160.0);  // at least 95 % of the seed's
    EXPECT_NEAR(r["v_inf_out_aga_mps"].get<double>(), 7558.0, 0.05 * 7558.0);
    EXPECT_GT(r["velocity_bending_aga_deg"].get<double>(), 3.0 * r["velocity_bending_ga_deg"].get<double>());
    EXPECT_LT(std::abs(r["delta_inclination_aga_deg"].get<double>()), 1.0);
    EXPECT_LE(r["max_g_load"].get<double>(), 15.0);
    EXPECT_LE(r["max_heat_flux_w_cm2"].get<double>(), 500.0);
    // Ulysses, Section 8.2: a planetocentric inclination change of 54.2° within 15 g (no heat limit).
    const json u = run_job(example("patch_ulysses_jupiter_aga.json")).result;
    EXPECT_EQ(u["summary"]["exit_reason"], "exited_atmosphere");
    const double di = std::abs(u["aga"]["inclination_out_deg"].get<double>() -
                               u["aga"]["inclination_in_deg"].get<double>());
    EXPECT_GE(di, 54.2);
    EXPECT_LE(u["summary"]["max_g_load"].get<double>(), 15.0);
}

// Onward leg (two-body about the Sun from the patched state): after the Mars swing-by Rosetta's
// next encounter was the Earth, on 2007-11-13; the GA of the seed's adjusted Table 8.1 arrival
// must head there too (closest approach to the Earth within a month of that date, well inside
// 0.3 AU), while the AGA's 3.7 km/s lower heliocentric speed changes the encounter.
TEST(PatchJob, OnwardToTheNextBody) {
    json job = example("patch_rosetta_mars.json");
    job["spec"]["onward"] = {{"body", "Earth"}, {"max_days", 400}};
    const json s = run_job(job).result["summary"];
    ASSERT_TRUE(s.contains("onward"));
    const json& g = s["onward"]["ga"];
    const double nov13 = 248259485.0;  // 2007-11-13T20:57 UTC (Rosetta at the Earth), TDB s past J2000
    EXPECT_NEAR(g["closest_approach_epoch_tdb_s"].get<double>(), nov13, 30.0 * 86400.0);
    EXPECT_LT(g["closest_distance_m"].get<double>(), 0.3 * 1.495978707e11);
    EXPECT_NEAR(
        g["time_of_flight_days"].get<double>() * 86400.0,
        g["closest_approach_epoch_tdb_s"].get<double>() - s["closest_approach_epoch_tdb_s"].get<double>(),
        1e-3);
    EXPECT_TRUE(s["onward"]["aga"].is_object());
    json bad = job;
    bad["spec"]["onward"]["body"] = "Vulcan";
    EXPECT_EQ(field_of(bad).rfind("spec.onward.body", 0), 0u) << field_of(bad);
    bad = job;
    bad["spec"]["onward"]["max_days"] = 0;
    EXPECT_EQ(field_of(bad).rfind("spec.onward.max_days", 0), 0u) << field_of(bad);
    // With DE405 loaded (1997-2010 here) an onward leg past its end is refused, not extrapolated.
    aga::ephemeris::Ephemeris e;
    e.load(de405);
    JobContext ctx;
    ctx.ephemeris = &e;
    bad = job;
    bad["spec"]["onward"]["max_days"] = 20000;
    EXPECT_EQ(field_of(bad, ctx).rfind("spec.onward.max_days", 0), 0u) << field_of(bad, ctx);
}
