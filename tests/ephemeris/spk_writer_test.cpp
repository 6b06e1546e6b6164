// SPK writer round trip: types 13, 12, 9 and 8 of an analytic orbit, read back by our reader,
// and the DAF structure read by python3-jplephem.
#include "aga/ephemeris/spk_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "aga/ephemeris/daf.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/spk.hpp"
#include "test_helpers.hpp"

using namespace aga::ephemeris;

namespace {

constexpr double mu = 4.282837e13;  // Mars, m^3/s^2
constexpr double radius = 3.8e6;    // circular orbit radius, m

StateSample circular(double et) {
    const double n = std::sqrt(mu / (radius * radius * radius));
    const double i = 0.6;  // inclination, rad
    const double u = n * (et - 2.0e8);
    StateSample s;
    s.et_tdb_s = et;
    s.position_m =
        radius * Eigen::Vector3d(std::cos(u), std::sin(u) * std::cos(i), std::sin(u) * std::sin(i));
    s.velocity_mps =
        radius * n * Eigen::Vector3d(-std::sin(u), std::cos(u) * std::cos(i), std::cos(u) * std::sin(i));
    return s;
}

}  // namespace

TEST(SpkWriter, RoundTripAllWrittenTypes) {
    const std::string path = (std::filesystem::temp_directory_path() / "aga_eph_writer_test.bsp").string();
    std::vector<SpkSegmentSpec> segs;
    const int types[] = {13, 12, 9, 8};
    for (int k = 0; k < 4; ++k) {
        SpkSegmentSpec s;
        s.target = -1001 - k;
        s.center = 499;
        s.type = types[k];
        s.degree = 7;
        s.name = "AGA TEST TYPE " + std::to_string(types[k]);
        // unequal steps for 9/13 (jittered), equal for 8/12; 1441 states exercise the directory
        for (int i = 0; i <= 1440; ++i) {
            const double jitter = (types[k] == 13 || types[k] == 9) ? 7.0 * std::sin(i * 1.3) : 0.0;
            s.samples.push_back(circular(2.0e8 + 60.0 * i + jitter));
        }
        segs.push_back(s);
    }
    write_spk(path, segs, "AGA WRITER TEST", "Written by aga_ephemeris tests.\nSecond line.");

    SpkFile f(path);
    ASSERT_EQ(f.segments().size(), 4u);
    EXPECT_EQ(f.daf().byte_order(), ByteOrder::little_endian);
    EXPECT_EQ(f.daf().internal_name(), "AGA WRITER TEST");
    EXPECT_EQ(f.daf().comments(), "Written by aga_ephemeris tests.\nSecond line.");
    for (int k = 0; k < 4; ++k) {
        const auto& info = f.segments()[k];
        EXPECT_EQ(info.type, types[k]);
        EXPECT_EQ(info.target, -1001 - k);
        EXPECT_EQ(info.center, 499);
        EXPECT_EQ(info.name, segs[k].name);
        EXPECT_EQ(info.start_tdb_s, segs[k].samples.front().et_tdb_s);
        EXPECT_EQ(info.stop_tdb_s, segs[k].samples.back().et_tdb_s);
        // At the samples: the stored state comes back.
        double at_nodes = 0, between_p = 0, between_v = 0;
        for (std::size_t i = 0; i < segs[k].samples.size(); i += 37) {
            const auto& x = segs[k].samples[i];
            const auto s = f.evaluate(k, x.et_tdb_s);
            at_nodes = std::max(at_nodes, (Eigen::Vector3d(s[0], s[1], s[2]) * 1e3 - x.position_m).norm());
        }
        // Between samples: the analytic orbit, to interpolation accuracy.
        for (double et = info.start_tdb_s + 13.0; et < info.stop_tdb_s; et += 977.0) {
            const auto s = f.evaluate(k, et);
            const StateSample truth = circular(et);
            between_p =
                std::max(between_p, (Eigen::Vector3d(s[0], s[1], s[2]) * 1e3 - truth.position_m).norm());
            between_v =
                std::max(between_v, (Eigen::Vector3d(s[3], s[4], s[5]) * 1e3 - truth.velocity_mps).norm());
        }
        std::printf("[writer] type %2d: at samples %.2e m; between %.2e m, %.2e m/s\n", types[k], at_nodes,
                    between_p, between_v);
        EXPECT_LT(at_nodes, 1e-6);
        EXPECT_LT(between_p, 1e-2);
        EXPECT_LT(between_v, 1e-4);
    }
    // Through the Ephemeris as well: the written file is a normal kernel.
    Ephemeris e;
    e.load(path);
    const SourcedState s = e.state(-1001, 499, 2.0e8 + 3000.0);
    EXPECT_NEAR(s.position_m().norm(), radius, 1e-2);
    EXPECT_EQ(s.source, "aga_eph_writer_test.bsp");

    // An independent DAF reader (python3-jplephem) sees the same segments.
    const std::string cmd = std::string(AGA_PYTHON3) + " -m jplephem spk '" + path + "' 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    EXPECT_EQ(::pclose(p), 0) << out;
    EXPECT_NE(out.find("LTL-IEEE with 4 segments"), std::string::npos) << out;
    EXPECT_NE(out.find("Type 13"), std::string::npos) << out;
    EXPECT_NE(out.find("Type 8"), std::string::npos) << out;
    std::filesystem::remove(path);
}

TEST(SpkWriter, ManySegmentsSpanSeveralSummaryRecords) {
    const std::string path = (std::filesystem::temp_directory_path() / "aga_eph_writer_many.bsp").string();
    std::vector<SpkSegmentSpec> segs;
    for (int k = 0; k < 30; ++k) {  // 25 summaries fit one record
        SpkSegmentSpec s;
        s.target = -2000 - k;
        s.center = 499;
        for (int i = 0; i < 10; ++i) s.samples.push_back(circular(2.0e8 + 100.0 * i));
        segs.push_back(s);
    }
    write_spk(path, segs);
    SpkFile f(path);
    ASSERT_EQ(f.segments().size(), 30u);
    EXPECT_EQ(f.segments()[29].target, -2029);
    std::filesystem::remove(path);
}

TEST(SpkWriter, LaterSegmentInAFileWins) {
    const std::string path = (std::filesystem::temp_directory_path() / "aga_eph_writer_prio.bsp").string();
    SpkSegmentSpec a, b;
    a.target = b.target = -3000;
    a.center = b.center = 499;
    for (int i = 0; i < 20; ++i) {
        a.samples.push_back(circular(2.0e8 + 100.0 * i));
        StateSample s = circular(2.0e8 + 100.0 * i + 500.0);
        s.position_m *= 2.0;  // distinguishable
        b.samples.push_back(s);
    }
    write_spk(path, {a, b});
    Ephemeris e;
    e.load(path);
    EXPECT_NEAR(e.state(-3000, 499, 2.0e8 + 200.0).position_m().norm(), radius, 1e-3);  // only a covers
    EXPECT_NEAR(e.state(-3000, 499, 2.0e8 + 1000.0).position_m().norm(), 2 * radius,
                1e-3);  // both: b (later) wins
    std::filesystem::remove(path);
}

TEST(SpkWriter, RejectsBadInput) {
    SpkSegmentSpec s;
    s.samples = {circular(0.0), circular(10.0), circular(5.0), circular(20.0), circular(30.0)};
    EXPECT_THROW(write_spk("/tmp/aga_eph_bad.bsp", {s}), InvalidInputError);  // not increasing
    s.samples = {circular(0.0)};
    EXPECT_THROW(write_spk("/tmp/aga_eph_bad.bsp", {s}), InvalidInputError);  // too few
    s.samples = {circular(0.0), circular(10.0), circular(20.0), circular(30.0)};
    s.degree = 4;
    EXPECT_THROW(write_spk("/tmp/aga_eph_bad.bsp", {s}), InvalidInputError);  // even Hermite degree
    EXPECT_THROW(write_spk("/tmp/aga_eph_bad.bsp", {}), InvalidInputError);
}
