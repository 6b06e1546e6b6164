// `aga state` and `aga kernels` glue (tools/ephemeris_commands.cpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "aga/ephemeris/ephemeris.hpp"
#include "ephemeris_commands.hpp"
#include "test_helpers.hpp"

using nlohmann::json;

namespace {
int run_state(const std::vector<std::string>& args, json& j, std::string& err) {
    std::ostringstream out, e;
    const int rc = aga_state_command(args, out, e);
    err = e.str();
    if (rc == 0) j = json::parse(out.str());
    return rc;
}
}  // namespace

TEST(Cli, StateWithKernels) {
    json j;
    std::string err;
    const int rc = run_state({"--target", "Mars", "--observer", "Sun", "--epoch", "2007-02-25T01:54:00 UTC",
                              "--frame", "ECLIPJ2000", "--kernels", aga_test::kernel("naif0012.tls"),
                              "--kernels", aga_test::kernel("de405s_littleendian.bsp")},
                             j, err);
    ASSERT_EQ(rc, 0) << err;
    EXPECT_EQ(j["target"], "MARS");
    EXPECT_EQ(j["observer"], "SUN");
    EXPECT_EQ(j["frame"], "ECLIPJ2000");
    EXPECT_EQ(j["source"], "de405s_littleendian.bsp");
    EXPECT_NEAR(j["epoch_tdb_s"].get<double>(), 225640440.0 + 65.184, 2e-3);
    aga::ephemeris::Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    const auto s = e.state("MARS", "SUN", j["epoch_tdb_s"].get<double>(), "ECLIPJ2000");
    for (int k = 0; k < 3; ++k) {
        EXPECT_DOUBLE_EQ(j["position_m"][k].get<double>(), s.position_m()[k]);
        EXPECT_DOUBLE_EQ(j["velocity_mps"][k].get<double>(), s.velocity_mps()[k]);
    }
}

TEST(Cli, StateBuiltinByDefault) {
    json j;
    std::string err;
    ASSERT_EQ(run_state({"--target", "399", "--observer", "10", "--epoch", "0"}, j, err), 0) << err;
    EXPECT_EQ(j["source"], "builtin");
    EXPECT_EQ(j["frame"], "J2000");
    EXPECT_EQ(j["position_m"].size(), 3u);
}

TEST(Cli, StateExitCodes) {
    json j;
    std::string err;
    EXPECT_EQ(run_state({"--target", "Mars"}, j, err), 2);
    EXPECT_EQ(run_state({"--target", "Mars", "--observer", "Sun", "--epoch", "not a date"}, j, err), 2);
    EXPECT_NE(err.find("not a date"), std::string::npos) << err;
    EXPECT_EQ(run_state({"--target", "Vulcan", "--observer", "Sun"}, j, err), 2);
    EXPECT_EQ(run_state({"--target", "Mars", "--observer", "Sun", "--frame", "B2000"}, j, err), 2);
    EXPECT_EQ(run_state({"--target", "Mars", "--observer", "Sun", "--bogus"}, j, err), 2);
    EXPECT_EQ(run_state({"--target", "Mars", "--observer", "Sun", "--kernels", "/nonexistent.bsp"}, j, err),
              1);
    // Outside the loaded coverage: a failure naming the body, not a silent fallback.
    EXPECT_EQ(run_state({"--target", "Jupiter barycenter", "--observer", "Sun", "--epoch",
                         "1992-02-08T12:00:00 TDB", "--kernels", aga_test::kernel("de405s_littleendian.bsp")},
                        j, err),
              1);
    EXPECT_NE(err.find("JUPITER BARYCENTER"), std::string::npos) << err;
}

TEST(Cli, Kernels) {
    std::ostringstream out, err;
    ASSERT_EQ(aga_kernels_command({aga_test::kernel("de405s_bigendian.bsp")}, out, err), 0) << err.str();
    const json j = json::parse(out.str());
    EXPECT_EQ(j["format"], "BIG-IEEE");
    ASSERT_EQ(j["segments"].size(), 15u);
    EXPECT_EQ(j["segments"][0]["target"], 1);
    EXPECT_EQ(j["segments"][0]["center"], 0);
    EXPECT_EQ(j["segments"][0]["frame_name"], "J2000");
    EXPECT_EQ(j["segments"][0]["type"], 2);
    EXPECT_NEAR(j["segments"][0]["start_tdb_s"].get<double>(), -94651136.0, 5.0);
    std::ostringstream o2, e2;
    EXPECT_EQ(aga_kernels_command({}, o2, e2), 2);
    EXPECT_EQ(aga_kernels_command({"/nonexistent.bsp"}, o2, e2), 1);
}

TEST(Cli, KernelsOfAMetaKernel) {
    const std::string meta = (std::filesystem::temp_directory_path() / "aga_eph_cli.tm").string();
    {
        std::ofstream f(meta);
        f << "\\begindata\nKERNELS_TO_LOAD = ( '" << aga_test::kernel("naif0012.tls") << "' '"
          << aga_test::kernel("mar022-1.bsp") << "' '" << aga_test::kernel("de430sub.bsp") << "' )\n";
    }
    std::ostringstream out, err;
    ASSERT_EQ(aga_kernels_command({meta}, out, err), 0) << err.str();
    const json j = json::parse(out.str());
    ASSERT_TRUE(j.is_array());
    ASSERT_EQ(j.size(), 2u);
    EXPECT_EQ(j[0]["segments"].size(), 7u);
    EXPECT_EQ(j[1]["segments"].size(), 14u);
    std::filesystem::remove(meta);
}

TEST(Cli, KernelsWithANonUtf8SegmentName) {
    // A DAF segment name holding a byte that is not UTF-8 would make `aga kernels` abort (nlohmann
    // type_error.316 when the JSON is written); the name is listed with the byte escaped as \xHH.
    const std::string source = aga_test::kernel("de430sub.bsp");
    std::ifstream in(source, std::ios::binary);
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string name0 = aga::ephemeris::SpkFile(source).segments()[0].name;
    ASSERT_GE(name0.size(), 2u);
    const auto at = data.find(name0);
    ASSERT_NE(at, std::string::npos);
    data[at] = '\xff';
    const std::string path = (std::filesystem::temp_directory_path() / "aga_eph_cli_name.bsp").string();
    std::ofstream(path, std::ios::binary).write(data.data(), static_cast<std::streamsize>(data.size()));
    std::ostringstream out, err;
    ASSERT_EQ(aga_kernels_command({path}, out, err), 0) << err.str();
    const json j = json::parse(out.str());
    EXPECT_EQ(j["segments"][0]["name"], "\\xFF" + name0.substr(1));
    std::filesystem::remove(path);
}
