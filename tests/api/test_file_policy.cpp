// The file policy (docs/service.md, "Files named by a spec"): which files a spec may name, and that
// no answer leaks a file's content or whether a path outside the data folder exists, since a spec
// POSTed to agad is written by a remote client.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "aga/api/file_policy.hpp"
#include "aga/api/job.hpp"

namespace fs = std::filesystem;
using aga::api::FilePolicy;
using aga::api::json;
using aga::api::ValidationError;

namespace {

struct Folder {
    fs::path root;
    Folder() {
        root = fs::temp_directory_path() / ("aga_file_policy_" + std::to_string(::getpid()));
        fs::remove_all(root);
        fs::create_directories(root / "data" / "sub");
        std::ofstream(root / "data" / "table.csv") << "alpha_deg,cl,cd\n0,0.1,1.0\n10,0.3,1.2\n";
        std::ofstream(root / "data" / "sub" / "x.csv") << "x\n";
        std::ofstream(root / "secret.txt") << "daemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n";
        fs::create_symlink(root / "secret.txt", root / "data" / "link_out.csv");
        fs::create_symlink(root / "data" / "table.csv", root / "data" / "link_in.csv");
        ::mkfifo((root / "data" / "fifo.csv").c_str(), 0600);
    }
    ~Folder() { fs::remove_all(root); }
};

// The message of the ValidationError `f` throws ("" when none), and its field.
std::pair<std::string, std::string> error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const ValidationError& e) {
        return {e.field(), e.what()};
    }
    return {"", ""};
}

json table_job(const std::string& file) {
    return {{"type", "simulate"},
            {"spec",
             {{"body", "mars"},
              {"initial_state",
               {{"altitude_m", 130000},
                {"latitude_deg", 0},
                {"longitude_deg", 0},
                {"velocity_mps", 6000},
                {"flight_path_angle_deg", -10},
                {"heading_deg", 90}}},
              {"vehicle",
               {{"mass_kg", 1000},
                {"reference_area_m2", 10},
                {"aerodynamics", {{"model", "table"}, {"file", file}}}}},
              {"control", {{"type", "constant"}, {"bank_deg", 0}}}}}};
}

}  // namespace

TEST(FilePolicy, RefusedByDefaultNamingTheFieldAndNothingElse) {
    // The default of validate_job (and of any reader outside a scope) reads nothing: not even
    // an existing file, and the answer is the same for an existing and a missing one.
    const auto [f1, m1] = error_of([] { aga::api::validate_job(table_job("/etc/passwd")); });
    const auto [f2, m2] = error_of([] { aga::api::validate_job(table_job("/no/such/file")); });
    EXPECT_EQ(f1, "spec.vehicle.aerodynamics.file");
    EXPECT_EQ(m1, m2);
    EXPECT_EQ(m1.find("passwd"), std::string::npos) << m1;
    EXPECT_NE(m1.find("inline"), std::string::npos) << m1;
}

TEST(FilePolicy, EveryFileTakingKeyIsRefused) {
    const FilePolicy refuse = FilePolicy::refuse();
    const json geom = {{"type", "waverider"},    {"width_m", 2.0},        {"length_m", 5.0}, {"n", 0.5},
                       {"wedge_angle_deg", 5.0}, {"shock_angle_deg", 9.0}};
    json atm = table_job("x");
    atm["spec"]["vehicle"]["aerodynamics"] = {{"model", "constant"}, {"cl", 0.1}, {"cd", 1.0}};
    atm["spec"]["atmosphere"] = {{"model", "tabulated"}, {"file", "/etc/passwd"}};
    std::vector<std::pair<json, std::string>> cases;
    cases.emplace_back(table_job("/etc/passwd"), "spec.vehicle.aerodynamics.file");
    cases.emplace_back(atm, "spec.atmosphere.file");
    auto aerodb = [&](const json& extra) {
        json spec = {{"geometry", geom}};
        spec.update(extra);
        return json{{"type", "aerodb"}, {"spec", spec}};
    };
    cases.emplace_back(aerodb(json::parse(R"({"geometry": {"type": "mesh", "path": "/etc/passwd",
                                              "reference_area_m2": 1, "length_m": 1}})")),
                       "spec.geometry.path");
    cases.emplace_back(aerodb(json::parse(R"({"databases": {"continuum_file": "/etc/passwd"}})")),
                       "spec.databases.continuum_file");
    cases.emplace_back(aerodb(json::parse(R"({"databases": {"free_molecular_file": "/etc/passwd"}})")),
                       "spec.databases.free_molecular_file");
    cases.emplace_back(
        aerodb(json::parse(
            R"({"databases": {"free_molecular_dsmc": {"surface_file": "/etc/passwd", "cases": []}}})")),
        "spec.databases.free_molecular_dsmc.surface_file");
    for (const auto& [job, field] : cases) {
        SCOPED_TRACE(field);
        const auto [f, m] = error_of([&] { aga::api::validate_job(job, refuse); });
        EXPECT_EQ(f, field) << m;
        EXPECT_EQ(m.find("daemon:"), std::string::npos) << m;
    }
}

TEST(FilePolicy, DataFolderAllowsRelativeRegularFilesOnly) {
    Folder d;
    const FilePolicy p = FilePolicy::within((d.root / "data").string(), 1 << 20);
    // A relative name inside the folder (also through a symlink that stays inside).
    EXPECT_NE(aga::api::read_spec_file(p, "table.csv", "f", "").find("alpha_deg"), std::string::npos);
    EXPECT_NE(aga::api::read_spec_file(p, "link_in.csv", "f", "").find("alpha_deg"), std::string::npos);
    EXPECT_EQ(aga::api::read_spec_file(p, "sub/x.csv", "f", ""), "x\n");
    // Refused: absolute, '..', a symlink leading out, a FIFO (without blocking), a directory, a
    // missing file. The last four give one message, so nothing tells what exists outside.
    EXPECT_NE(
        error_of([&] { aga::api::read_spec_file(p, (d.root / "secret.txt").string(), "f", ""); }).second, "");
    EXPECT_NE(error_of([&] { aga::api::read_spec_file(p, "../secret.txt", "f", ""); }).second, "");
    EXPECT_NE(error_of([&] { aga::api::read_spec_file(p, "sub/../../secret.txt", "f", ""); }).second, "");
    const std::string missing = error_of([&] { aga::api::read_spec_file(p, "nothing.csv", "f", ""); }).second;
    ASSERT_NE(missing, "");
    for (const char* name : {"link_out.csv", "fifo.csv", "sub", "sub/"}) {
        SCOPED_TRACE(name);
        const auto [f, m] = error_of([&] { aga::api::read_spec_file(p, name, "f", ""); });
        EXPECT_EQ(f, "f");
        EXPECT_EQ(m, missing);
    }
    // The size is checked before reading.
    const FilePolicy tiny = FilePolicy::within((d.root / "data").string(), 10);
    EXPECT_NE(
        error_of([&] { aga::api::read_spec_file(tiny, "table.csv", "f", ""); }).second.find("at most 10"),
        std::string::npos);
    EXPECT_THROW(FilePolicy::within((d.root / "nothing").string()), std::runtime_error);
}

TEST(FilePolicy, LocalPolicyRefusesDevicesAndFifosWithoutBlocking) {
    Folder d;
    const FilePolicy local = FilePolicy::local(1 << 20);
    for (const std::string& path :
         std::vector<std::string>{"/dev/zero", "/dev/urandom", (d.root / "data" / "fifo.csv").string()}) {
        SCOPED_TRACE(path);
        const auto [f, m] = error_of([&] { aga::api::read_spec_file(local, path, "f", ""); });
        EXPECT_EQ(f, "f");
        EXPECT_NE(m.find("not a regular file"), std::string::npos) << m;
    }
}

TEST(FilePolicy, ErrorsNeverQuoteTheFile) {
    // A file that is not a table: the answer says where (line, column), not what is there.
    Folder d;
    const FilePolicy local = FilePolicy::local();
    const auto [f, m] =
        error_of([&] { aga::api::validate_job(table_job((d.root / "secret.txt").string()), local); });
    EXPECT_EQ(f, "spec.vehicle.aerodynamics.file");
    EXPECT_EQ(m.find("daemon"), std::string::npos) << m;
    std::ofstream(d.root / "data" / "bad.csv") << "alpha_deg,cl,cd\n0,0.1,1.0\n10,root:x:0:0,1.2\n";
    const auto [f2, m2] =
        error_of([&] { aga::api::validate_job(table_job((d.root / "data" / "bad.csv").string()), local); });
    EXPECT_NE(m2.find("line 3, column 2"), std::string::npos) << m2;
    EXPECT_EQ(m2.find("root"), std::string::npos) << m2;
}

TEST(FilePolicy, NormalisedSpecCarriesTheTableInline) {
    // What validation read is kept inline: the stored job re-runs without the file (and the
    // refusing policy accepts it).
    Folder d;
    const json v =
        aga::api::validate_job(table_job("table.csv"), FilePolicy::within((d.root / "data").string()));
    const json& a = v["spec"]["vehicle"]["aerodynamics"];
    EXPECT_FALSE(a.contains("file"));
    EXPECT_EQ(a["source_file"], "table.csv");
    EXPECT_EQ(a["alpha_deg"], json::array({0.0, 10.0}));
    EXPECT_EQ(aga::api::validate_job(v), v);
}

TEST(FilePolicy, Base64) {
    EXPECT_EQ(aga::api::decode_base64("c29saWQgeAo="), "solid x\n");
    EXPECT_EQ(aga::api::decode_base64("c29saWQgeAo"), "solid x\n");
    EXPECT_THROW(aga::api::decode_base64("c29s*"), std::invalid_argument);
}
