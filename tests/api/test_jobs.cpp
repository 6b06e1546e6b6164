// Jobs end to end in-process, and the `aga` command line's exit codes (docs/api.md, "Programs").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>

#include "aga/api/job.hpp"

using aga::api::json;

namespace {

json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    EXPECT_TRUE(in.good()) << name;
    return json::parse(in);
}

int run_cli(const std::string& args, std::string* out = nullptr) {
    const std::string cmd = std::string(AGA_BINARY_DIR) + "/tools/aga " + args + " 2>/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    std::string text;
    char buf[4096];
    while (std::size_t n = fread(buf, 1, sizeof buf, p)) text.append(buf, n);
    const int status = pclose(p);
    if (out) *out = text;
    return WEXITSTATUS(status);
}

}  // namespace

TEST(Jobs, SimulateReturnsTheContractSummaryAndATrajectory) {
    json job = example("mars_9kms.json");
    job["type"] = "simulate";
    const auto out = aga::api::run_job(job);
    const json& s = out.result["summary"];
    for (const char* key :
         {"exit_reason", "duration_s", "velocity_bending_deg", "atmospheric_bending_deg", "v_inf_in_mps",
          "v_inf_out_mps", "eccentricity_out", "inclination_in_deg", "inclination_out_deg", "raan_in_deg",
          "raan_out_deg", "max_g_load", "max_heat_flux_w_cm2", "max_convective_heat_flux_w_cm2",
          "max_radiative_heat_flux_w_cm2", "heat_load_j_cm2", "function_evaluations"})
        EXPECT_TRUE(s.contains(key)) << key;
    EXPECT_EQ(s["exit_reason"], "exited_atmosphere");
    ASSERT_TRUE(out.trajectory.has_value());
    EXPECT_GT(out.trajectory->rows.size(), 100u);
    EXPECT_EQ(out.trajectory->columns.front(), "time_s");
    EXPECT_TRUE(out.result["spec"].contains("integrator"));
}

TEST(Jobs, CompareGivesGaAndAgaForTheSameArrival) {
    const auto out = aga::api::run_job(example("mars_9kms.json"));
    const json& ga = out.result["ga"];
    const json& aga = out.result["aga"];
    EXPECT_EQ(ga["v_inf_in_mps"], aga["v_inf_in_mps"]);
    EXPECT_EQ(ga["max_g_load"], 0.0);  // atmosphere off
    EXPECT_GT(aga["max_g_load"].get<double>(), 0.0);
    // Drag lowers V_inf, lift-down bends further than gravity alone.
    EXPECT_LT(aga["v_inf_out_mps"].get<double>(), ga["v_inf_out_mps"].get<double>());
    EXPECT_GT(aga["velocity_bending_deg"].get<double>(), ga["velocity_bending_deg"].get<double>());
}

TEST(Jobs, ResultsAreReproducible) {
    const auto a = aga::api::run_job(example("mars_9kms.json"));
    const auto b = aga::api::run_job(example("mars_9kms.json"));
    EXPECT_EQ(a.result.dump(), b.result.dump());
}

TEST(Jobs, CancellationStopsARun) {
    aga::api::JobContext ctx;
    ctx.cancelled = [] { return true; };
    EXPECT_THROW(aga::api::run_job(example("mars_9kms.json"), ctx), aga::api::Cancelled);
}

TEST(Cli, ExitCodes) {
    std::string out;
    EXPECT_EQ(run_cli("run " + std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json", &out), 0);
    EXPECT_EQ(json::parse(out)["spec"]["body"], "Mars");
    EXPECT_EQ(run_cli("--version", &out), 0);
    EXPECT_EQ(run_cli("--help"), 0);
    EXPECT_EQ(run_cli("run /nonexistent.json"), 2);
    const std::string bad = std::string(AGA_BINARY_DIR) + "/bad_job.json";
    std::ofstream(bad) << R"({"type": "simulate", "spec": {"body": "Mars"}})";
    EXPECT_EQ(run_cli("run " + bad), 2);
    std::ofstream(bad) << "{not json";
    EXPECT_EQ(run_cli("run " + bad), 2);
    EXPECT_EQ(run_cli("frobnicate"), 2);
}

// `aga run --progress` draws the job's progress on stderr and ends at 100 %; stdout stays the
// result document. (Without a terminal and without --progress nothing is drawn.)
TEST(Cli, ProgressBarOnStderr) {
    const std::string err = std::string(AGA_BINARY_DIR) + "/progress_test.txt";
    const std::string job = std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_drag_tracking.json";
    const std::string cmd = std::string(AGA_BINARY_DIR) + "/tools/aga run " + job + " --progress 2>" + err;
    FILE* p = popen(cmd.c_str(), "r");
    std::string text;
    char buf[4096];
    while (std::size_t n = fread(buf, 1, sizeof buf, p)) text.append(buf, n);
    ASSERT_EQ(WEXITSTATUS(pclose(p)), 0);
    EXPECT_EQ(json::parse(text)["summary"]["samples"], 200);
    std::ifstream in(err);
    const std::string bar((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(bar.find("100%"), std::string::npos) << bar;
    EXPECT_NE(bar.find("[###"), std::string::npos) << bar;
    const std::string quiet =
        std::string(AGA_BINARY_DIR) + "/tools/aga run " + job + " 2>" + err + " >/dev/null";
    ASSERT_EQ(WEXITSTATUS(std::system(quiet.c_str())), 0);
    std::ifstream in2(err);
    const std::string none((std::istreambuf_iterator<char>(in2)), std::istreambuf_iterator<char>());
    EXPECT_EQ(none.find("%"), std::string::npos) << none;
}

TEST(Cli, WritesTheTrajectoryCsv) {
    const std::string csv = std::string(AGA_BINARY_DIR) + "/traj_test.csv";
    std::remove(csv.c_str());
    ASSERT_EQ(run_cli("run " + std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json --trajectory " + csv),
              0);
    std::ifstream in(csv);
    std::string header;
    std::getline(in, header);
    for (const char* col :
         {"time_s", "altitude_m", "latitude_deg", "longitude_deg", "airspeed_mps", "flight_path_angle_deg",
          "heading_deg", "bank_deg", "angle_of_attack_deg", "density_kg_m3", "mach", "cl", "cd", "g_load",
          "convective_heat_flux_w_cm2", "radiative_heat_flux_w_cm2", "atmospheric_bending_deg"})
        EXPECT_NE(header.find(col), std::string::npos) << col;
}

TEST(Jobs, WaveriderVehicleFliesAndItsSpecValidatesAgain) {
    const json v = aga::api::validate_job(example("mars_waverider.json"));
    EXPECT_EQ(aga::api::validate_job(v), v);
    // Eq. (4.5): S_ref = w l / (n + 1) is the default reference area.
    EXPECT_NEAR(v["spec"]["vehicle"]["reference_area_m2"].get<double>(), 2.0 * 5.0 / 1.5, 1e-12);
    const auto out = aga::api::run_job(v);
    EXPECT_EQ(out.result["aga"]["exit_reason"], "exited_atmosphere");
    EXPECT_GT(out.result["aga"]["max_g_load"].get<double>(), 0.0);
    json bad = example("mars_waverider.json");
    bad["spec"]["vehicle"]["aerodynamics"]["geometry"]["n"] = 1.5;
    try {
        aga::api::validate_job(bad);
        ADD_FAILURE() << "n = 1.5 accepted";
    } catch (const aga::api::ValidationError& e) {
        EXPECT_EQ(e.field(), "spec.vehicle.aerodynamics.geometry.n");
    }
}

TEST(Jobs, NameLimitCountsCharactersNotBytes) {
    json job = example("mars_9kms.json");
    std::string name;
    for (int i = 0; i < 200; ++i) name += "\xc3\xa9";  // 200 x U+00E9, 400 bytes
    job["name"] = name;
    EXPECT_EQ(aga::api::validate_job(job)["name"], name);
    job["name"] = name + "e";
    try {
        aga::api::validate_job(job);
        ADD_FAILURE() << "201 characters accepted";
    } catch (const aga::api::ValidationError& e) {
        EXPECT_EQ(e.field(), "name");
        EXPECT_NE(std::string(e.what()).find("(201)"), std::string::npos) << e.what();
    }
    job["name"] = std::string(200, 'a') + "\xf0\x9f\x9a\x80";  // a 4-byte code point as the 201st
    EXPECT_THROW(aga::api::validate_job(job), aga::api::ValidationError);
}

TEST(Jobs, MaxLdControlSpecValidatesAgain) {
    json job = example("mars_waverider.json");
    job["spec"]["control"]["angle_of_attack_deg"] = "max_ld";
    const json v = aga::api::validate_job(job);
    EXPECT_EQ(aga::api::validate_job(v), v);
    // The angle is the built model's: validation builds none, the run resolves it.
    EXPECT_FALSE(v["spec"]["control"].contains("angle_of_attack_resolved_deg"));
    const auto r = aga::api::run_job(v);
    EXPECT_TRUE(r.result["spec"]["control"]["angle_of_attack_resolved_deg"].is_number());
}

#include "aga/api/simulate_spec.hpp"
#include "aga/ephemeris/ephemeris.hpp"

TEST(Ephemeris, UtcEpochsResolveWithLeapSeconds) {
    json job = example("mars_9kms.json");
    job["spec"]["epoch"] = "2000-01-01T11:58:55.816 UTC";  // J2000 = TDB 0
    const auto s = aga::api::read_simulate_spec(job["spec"], {});
    EXPECT_NEAR(s.epoch_tdb_s, 0.0, 1e-3);
}

TEST(Ephemeris, SunFromTheEphemerisPerturbsSlightlyAndNamesItsSource) {
    json job = example("rosetta_mars_compare.json");
    job["type"] = "simulate";
    job["spec"]["perturbations"]["sun"] = false;
    const auto off = aga::api::run_job(job);
    job["spec"]["perturbations"]["sun"] = true;
    const auto builtin = aga::api::run_job(job);
    EXPECT_EQ(builtin.result["summary"]["ephemeris"], "builtin");
    aga::ephemeris::Ephemeris de405;
    de405.load(std::string(AGA_TEST_DATA_DIR) + "/kernels/de405s_littleendian.bsp");
    aga::api::JobContext ctx;
    ctx.ephemeris = &de405;
    const auto kernel = aga::api::run_job(job, ctx);
    EXPECT_EQ(kernel.result["summary"]["ephemeris"], "de405s_littleendian.bsp");
    // The solar tide at Mars is ~1e-7 of Mars' gravity near the surface: a change far below a
    // metre per second, yet not zero; the two ephemerides agree on it to a small fraction.
    const auto& t0 = *off.trajectory;
    const auto& tb = *builtin.trajectory;
    const auto& tk = *kernel.trajectory;
    const std::size_t last = std::min({t0.rows.size(), tb.rows.size(), tk.rows.size()}) - 2;
    const double d_sun = std::abs(tb.rows[last][7] - t0.rows[last][7]);
    const double d_eph = std::abs(tb.rows[last][7] - tk.rows[last][7]);
    EXPECT_GT(d_sun, 0.0);
    EXPECT_LT(d_sun, 100.0);
    EXPECT_LT(d_eph, 0.05 * d_sun + 1e-6);
}

TEST(Ephemeris, ASunOutsideTheLoadedCoverageIsAnErrorNamingTheField) {
    json job = example("rosetta_mars_compare.json");
    job["spec"]["perturbations"]["sun"] = true;
    aga::ephemeris::Ephemeris mars1971;
    mars1971.load(std::string(AGA_TEST_DATA_DIR) + "/kernels/mar022-1.bsp");
    aga::api::JobContext ctx;
    ctx.ephemeris = &mars1971;
    aga::api::ValidationContext with_kernels;
    with_kernels.ephemeris = &mars1971;
    try {
        aga::api::read_simulate_spec(job["spec"], with_kernels, "spec", true);
        ADD_FAILURE() << "accepted";
    } catch (const aga::api::ValidationError& e) {
        EXPECT_EQ(e.field(), "spec.perturbations.sun");
        EXPECT_NE(std::string(e.what()).find("coverage"), std::string::npos) << e.what();
    }
    job["spec"]["ephemeris"] = "kernels";
    EXPECT_THROW(aga::api::read_simulate_spec(job["spec"], {}), aga::api::ValidationError);
}

TEST(Cli, StateAndKernels) {
    std::string out;
    ASSERT_EQ(
        run_cli("state --target Mars --observer Sun --epoch '2007-02-25T01:54:00 UTC' --frame ECLIPJ2000",
                &out),
        0);
    const json s = json::parse(out);
    for (const char* k :
         {"target", "observer", "frame", "epoch_tdb_s", "position_m", "velocity_mps", "source"})
        EXPECT_TRUE(s.contains(k)) << k;
    EXPECT_EQ(s["source"], "builtin");
    const std::string de405 = std::string(AGA_TEST_DATA_DIR) + "/kernels/de405s_littleendian.bsp";
    ASSERT_EQ(
        run_cli("--kernels " + de405 + " state --target 499 --observer 10 --epoch 225640800 --frame J2000",
                &out),
        0);
    EXPECT_EQ(json::parse(out)["source"], "de405s_littleendian.bsp");
    EXPECT_EQ(run_cli("state --target Vulcan --observer Sun --epoch 0 --frame J2000"), 2);
    ASSERT_EQ(run_cli("kernels " + de405, &out), 0);
    EXPECT_FALSE(json::parse(out)["segments"].empty());
    // A job run with kernels names them as its ephemeris source.
    ASSERT_EQ(
        run_cli("--kernels " + de405 + " run " + std::string(AGA_SOURCE_DIR) + "/examples/rosetta_sun.json",
                &out),
        0);
    EXPECT_EQ(json::parse(out)["summary"]["ephemeris"], "de405s_littleendian.bsp");
}

TEST(Jobs, TabulatedAtmosphereOfAnExponentialProfileFliesTheSamePass) {
    // Log-linear interpolation reproduces an exponential exactly, so a table sampled from Eq. (3.13)
    // must give the exponential pass, from a CSV file as from inline arrays.
    json job = example("mars_9kms.json");
    job["type"] = "simulate";
    const auto reference = aga::api::run_job(job);
    json alt = json::array(), rho = json::array(), temp = json::array();
    std::ostringstream csv;
    csv << "altitude_m,density_kg_m3,temperature_k\n";
    csv.precision(17);
    for (int h = 0; h <= 400000; h += 20000) {
        const double r = 0.020 * std::exp(-h / 11100.0);
        alt.push_back(h);
        rho.push_back(r);
        temp.push_back(210.0);
        csv << h << "," << r << ",210\n";
    }
    const std::string path = std::string(AGA_BINARY_DIR) + "/mars_exp_table.csv";
    std::ofstream(path) << csv.str();
    for (const json& atm :
         {json{{"model", "tabulated"}, {"altitude_m", alt}, {"density_kg_m3", rho}, {"temperature_k", temp}},
          json{{"model", "tabulated"}, {"file", path}}}) {
        job["spec"]["atmosphere"] = atm;
        aga::api::JobContext local;  // as `aga run` reads files: local paths
        local.files = aga::api::FilePolicy::local();
        const auto t = aga::api::run_job(job, local);
        for (const char* k :
             {"duration_s", "velocity_bending_deg", "v_inf_out_mps", "max_g_load", "heat_load_j_cm2"})
            EXPECT_NEAR(t.result["summary"][k].get<double>(), reference.result["summary"][k].get<double>(),
                        1e-7 * std::abs(reference.result["summary"][k].get<double>()))
                << k;
    }
    job["spec"]["atmosphere"] = {{"model", "tabulated"}, {"file", "/nonexistent.csv"}};
    try {
        aga::api::validate_job(job, aga::api::FilePolicy::local());
        ADD_FAILURE();
    } catch (const aga::api::ValidationError& e) {
        EXPECT_EQ(e.field(), "spec.atmosphere.file");
    }
}
