// Density profiles read from tables in a Monte Carlo (spec.dispersions.density_profiles) and the
// Gauss-Markov perturbation with a sigma and L per altitude band: each sample flies the profile
// its engine drew exactly as a simulate job with that table inline flies it, the files are read
// only inside the data folder, and bad tables are refused naming the field.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "aga/api/errors.hpp"
#include "aga/api/file_policy.hpp"
#include "aga/api/job.hpp"

using aga::api::FilePolicy;
using aga::api::json;
namespace fs = std::filesystem;

namespace {

json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    return json::parse(in);
}

struct TempDir {
    fs::path root;
    TempDir() {
        root = fs::temp_directory_path() / ("aga_profiles_" + std::to_string(::getpid()) + "_" +
                                            std::to_string(reinterpret_cast<std::uintptr_t>(this)));
        fs::create_directories(root / "data");
        fs::create_directories(root / "outside");
    }
    ~TempDir() { fs::remove_all(root); }
    void write(const fs::path& rel, const std::string& text) const {
        fs::create_directories((root / rel).parent_path());
        std::ofstream(root / rel) << text;
    }
};

// A GRAM-Suite-like export (Height_km, Density_kgm3, Temperature_K among other columns) of
// Mars' exponential density (Table 3.3: rho0 0.0525 kg/m^3... scaled by `factor`), 0-200 km.
std::string gram_csv(double factor) {
    std::ostringstream o;
    o.precision(17);
    o << "ElapsedTime_s,Height_km,Latitude_deg,Density_kgm3,Temperature_K,Pressure_Pa\n";
    for (int k = 0; k <= 100; ++k) {
        const double h = 2.0 * k;
        o << k << "," << h << ",0," << factor * 0.02 * std::exp(-h / 11.1) << "," << 210.0 - 0.3 * h
          << ",1\n";
    }
    return o.str();
}

// The Monte Carlo of these tests: Mars 9 km/s, a constant bank (no guidance model to keep
// nominal), only the profiles dispersed.
json mc_job(const json& dispersions, std::size_t samples = 8) {
    json job = example("montecarlo_mars_steep_entry.json");
    job["spec"]["control"] = {{"type", "constant"}, {"bank_deg", 110.0}};
    job["spec"]["samples"] = samples;
    job["spec"]["dispersions"] = dispersions;
    return job;
}

std::string field_of(const json& job, const FilePolicy& p) {
    try {
        aga::api::validate_job(job, p);
    } catch (const aga::api::ValidationError& e) {
        return e.field() + ": " + e.what();
    }
    return "(accepted)";
}

std::string field_only(const json& job, const FilePolicy& p) {
    const std::string f = field_of(job, p);
    return f.substr(0, f.find(':'));
}

}  // namespace

TEST(DensityProfiles, EachSampleFliesTheProfileItDrew) {
    TempDir d;
    d.write("data/mars/low.csv", gram_csv(0.8));
    d.write("data/mars/high.csv", gram_csv(1.25));
    d.write("data/mars/notes.txt", "not a profile");
    const FilePolicy policy = FilePolicy::within((d.root / "data").string());
    const json job = mc_job({{"density_profiles", {{"folder", "mars"}, {"format", "gram_suite"}}}});
    const json norm = aga::api::validate_job(job, policy);
    const json& prof = norm["spec"]["dispersions"]["density_profiles"];
    ASSERT_EQ(prof["profiles"].size(), 2u);  // the .csv files, sorted
    EXPECT_EQ(prof["profiles"][0]["source_file"], "mars/high.csv");
    EXPECT_EQ(prof["profiles"][1]["source_file"], "mars/low.csv");
    EXPECT_EQ(prof["profiles"][1]["altitude_m"][1], 2000.0);  // km read as km
    EXPECT_EQ(prof["columns"]["density"], "Density_kgm3");

    aga::api::JobContext ctx;
    ctx.files = policy;
    const json r = aga::api::run_job(job, ctx).result;
    // Each profile flown alone as a simulate job with the table inline.
    std::map<std::string, double> bending;
    for (const auto& p : prof["profiles"]) {
        json sim = {{"type", "simulate"}, {"spec", job["spec"]}};
        for (const char* k : {"samples", "seed", "dispersions"}) sim["spec"].erase(k);
        sim["spec"]["atmosphere"] = {{"model", "tabulated"},
                                     {"altitude_m", p["altitude_m"]},
                                     {"density_kg_m3", p["density_kg_m3"]},
                                     {"temperature_k", p["temperature_k"]}};
        bending[p["source_file"]] =
            aga::api::run_job(sim).result["summary"]["velocity_bending_deg"].get<double>();
    }
    EXPECT_GT(std::abs(bending["mars/high.csv"] - bending["mars/low.csv"]), 1.0);
    std::set<std::string> drawn;
    for (const auto& s : r["samples"]) {
        const std::string name = s["dispersed"]["density_profile"];
        drawn.insert(name);
        EXPECT_EQ(s["velocity_bending_deg"].get<double>(), bending.at(name)) << name;
    }
    EXPECT_EQ(drawn.size(), 2u);
    // The normalised job (profiles inline) runs without the files and draws the same samples.
    EXPECT_EQ(aga::api::run_job(norm).result["samples"], r["samples"]);
}

TEST(DensityProfiles, BadFoldersAndTablesNameTheField) {
    TempDir d;
    d.write("data/ok/a.csv", gram_csv(1.0));
    d.write("outside/a.csv", gram_csv(1.0));
    std::string down = "altitude_m,density_kg_m3\n0,1e-2\n2000,8e-3\n1000,9e-3\n";
    d.write("data/down/a.csv", down);
    d.write("data/nan/a.csv", "altitude_m,density_kg_m3\n0,1e-2\n1000,nan\n");
    d.write("data/nocol/a.csv", "height,density_kg_m3\n0,1e-2\n1000,9e-3\n");
    std::string many = "altitude_m,density_kg_m3\n";
    for (int k = 0; k <= 100000; ++k) many += std::to_string(k) + ",1e-3\n";
    d.write("data/many/a.csv", many);
    fs::create_directory_symlink(d.root / "outside", d.root / "data" / "link");
    const FilePolicy policy = FilePolicy::within((d.root / "data").string());
    const auto with = [&](const json& p) { return mc_job({{"density_profiles", p}}); };
    const std::string folder = "spec.dispersions.density_profiles.folder";
    EXPECT_EQ(field_of(with({{"folder", "ok"}, {"format", "gram_suite"}}), policy), "(accepted)");
    EXPECT_EQ(field_only(with({{"folder", "../outside"}}), policy), folder);
    EXPECT_EQ(field_only(with({{"folder", (d.root / "outside").string()}}), policy), folder);
    EXPECT_EQ(field_only(with({{"folder", "link"}}), policy), folder);  // a symlink out of the folder
    EXPECT_EQ(field_only(with({{"folder", "missing"}}), policy), folder);
    EXPECT_NE(field_of(with({{"folder", "down"}}), policy).find("must increase"), std::string::npos);
    EXPECT_EQ(field_only(with({{"folder", "down"}}), policy), folder);
    EXPECT_NE(field_of(with({{"folder", "nan"}}), policy).find("not a number"), std::string::npos);
    EXPECT_NE(field_of(with({{"folder", "nocol"}}), policy).find("missing column altitude_m"),
              std::string::npos);
    EXPECT_NE(field_of(with({{"folder", "many"}}), policy).find("more than 100000 rows"), std::string::npos);
    // Over HTTP without --data-dir no folder is read at all.
    EXPECT_EQ(field_only(with({{"folder", "ok"}}), FilePolicy::refuse()), folder);
    EXPECT_EQ(field_only(with({{"folder", "ok"}, {"format", "mcd9"}}), policy),
              "spec.dispersions.density_profiles.format");
    EXPECT_EQ(field_only(with({{"folder", "ok"}, {"columns", {{"height", "x"}}}}), policy),
              "spec.dispersions.density_profiles.columns.height");
    // The inline form is checked as the files are.
    json inline_down = {
        {"profiles", {{{"altitude_m", {0, 2000, 1000}}, {"density_kg_m3", {1e-2, 8e-3, 9e-3}}}}}};
    EXPECT_EQ(field_only(with(inline_down), FilePolicy::refuse()),
              "spec.dispersions.density_profiles.profiles[0].altitude_m");
    json inline_bad = {{"profiles", {{{"altitude_m", {0, 1000}}, {"density_kg_m3", {1e-2, -1}}}}}};
    EXPECT_EQ(field_only(with(inline_bad), FilePolicy::refuse()),
              "spec.dispersions.density_profiles.profiles[0].density_kg_m3[1]");
}

TEST(DensityPerturbationBands, NormalisedAndBadBandsNameTheField) {
    const json bands = {{{"top_altitude_m", 40000.0}, {"sigma", 0.05}, {"correlation_length_m", 4000.0}},
                        {{"top_altitude_m", 300000.0}, {"sigma", 0.15}, {"correlation_length_m", 12000.0}}};
    json job = mc_job({{"density_perturbation", {{"bands", bands}}}}, 3);
    const json norm = aga::api::validate_job(job);
    const json& gm = norm["spec"]["dispersions"]["density_perturbation"];
    EXPECT_EQ(gm["bands"], bands);
    EXPECT_EQ(gm["step_m"], 1000.0);  // min(1000, shortest L / 4)
    const json r = aga::api::run_job(job).result;
    EXPECT_GT(r["samples"][0]["dispersed"]["density_perturbation_rms"].get<double>(), 0.0);
    EXPECT_EQ(aga::api::run_job(norm).result["samples"], r["samples"]);
    json b2 = bands;
    b2[1]["top_altitude_m"] = 30000.0;
    EXPECT_EQ(field_only(mc_job({{"density_perturbation", {{"bands", b2}}}}), FilePolicy::refuse()),
              "spec.dispersions.density_perturbation.bands[1].top_altitude_m");
    b2 = bands;
    b2[0]["correlation_length_m"] = -1.0;
    EXPECT_EQ(field_only(mc_job({{"density_perturbation", {{"bands", b2}}}}), FilePolicy::refuse()),
              "spec.dispersions.density_perturbation.bands[0].correlation_length_m");
    EXPECT_EQ(field_only(mc_job({{"density_perturbation", {{"bands", bands}, {"sigma", 0.1}}}}),
                         FilePolicy::refuse()),
              "spec.dispersions.density_perturbation.sigma");
    EXPECT_EQ(
        field_only(mc_job({{"density_perturbation", {{"bands", json::array()}}}}), FilePolicy::refuse()),
        "spec.dispersions.density_perturbation.bands");
}
