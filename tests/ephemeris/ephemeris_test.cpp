// The Ephemeris service: chaining through centres, priority, frames, errors, the built-in
// fallback against DE405, and bounded reads of truncated or corrupt files.
#include "aga/ephemeris/ephemeris.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <thread>

#include "aga/ephemeris/builtin.hpp"
#include "aga/ephemeris/daf.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/frames.hpp"
#include "aga/ephemeris/spk.hpp"
#include "test_helpers.hpp"

using namespace aga::ephemeris;

namespace {

constexpr double de405_start = -94651138.0 + 1.0, de405_stop = 315662463.0 - 1.0;

Eigen::Vector3d pos(const std::array<double, 6>& s) { return Eigen::Vector3d(s[0], s[1], s[2]) * 1000.0; }
Eigen::Vector3d vel(const std::array<double, 6>& s) { return Eigen::Vector3d(s[3], s[4], s[5]) * 1000.0; }

std::size_t find(const SpkFile& f, int target, int center) {
    for (std::size_t i = 0; i < f.segments().size(); ++i)
        if (f.segments()[i].target == target && f.segments()[i].center == center) return i;
    return f.segments().size();
}

std::string temp_file(const std::string& name) {
    return (std::filesystem::temp_directory_path() / name).string();
}

void write_prefix(const std::string& from, const std::string& to, std::size_t bytes) {
    std::ifstream in(from, std::ios::binary);
    std::string data(bytes, '\0');
    in.read(data.data(), static_cast<std::streamsize>(bytes));
    std::ofstream(to, std::ios::binary).write(data.data(), static_cast<std::streamsize>(bytes));
}

}  // namespace

TEST(Ephemeris, ChainsThroughCentres) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    SpkFile f(aga_test::kernel("de405s_littleendian.bsp"));
    for (double et = de405_start; et < de405_stop; et += 2.7e7) {
        // 499 wrt 10 = (499 wrt 4) + (4 wrt 0) - (10 wrt 0)
        const Eigen::Vector3d expect_p = pos(f.evaluate(find(f, 499, 4), et)) +
                                         pos(f.evaluate(find(f, 4, 0), et)) -
                                         pos(f.evaluate(find(f, 10, 0), et));
        const Eigen::Vector3d expect_v = vel(f.evaluate(find(f, 499, 4), et)) +
                                         vel(f.evaluate(find(f, 4, 0), et)) -
                                         vel(f.evaluate(find(f, 10, 0), et));
        const SourcedState s = e.state("Mars", "Sun", et);
        EXPECT_LT((s.position_m() - expect_p).norm(), 1e-3);
        EXPECT_LT((s.velocity_mps() - expect_v).norm(), 1e-9);
        EXPECT_EQ(s.source, "de405s_littleendian.bsp");
        // Moon wrt Earth: 301 wrt 3 minus 399 wrt 3 (common node 3, not the SSB)
        const SourcedState m = e.state(301, 399, et);
        EXPECT_GT(m.position_m().norm(), 3.5e8);
        EXPECT_LT(m.position_m().norm(), 4.1e8);
        // Antisymmetry and identity
        const SourcedState r = e.state("Sun", "Mars", et);
        EXPECT_LT((r.position_m() + s.position_m()).norm(), 1e-3);
        EXPECT_EQ(e.state(499, 499, et).position_m().norm(), 0.0);
    }
}

TEST(Ephemeris, SpacecraftRelativeToPlanetCentre) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));  // gives 499 wrt 4
    e.load(aga_test::kernel("mro_psp4_ssd_mro95a_sub.bsp"));
    const double et = (2454373.5 - 2451545.0) * 86400.0;
    const SourcedState s = e.state("MRO", "MARS", et);
    EXPECT_GT(s.position_m().norm(), 3.60e6);
    EXPECT_LT(s.position_m().norm(), 3.73e6);
    EXPECT_NE(s.source.find("mro_psp4_ssd_mro95a_sub.bsp"), std::string::npos);
    EXPECT_NE(s.source.find("de405s_littleendian.bsp"), std::string::npos);
    // And relative to the Earth, through 4 -> 0 <- 3 <- 399
    const SourcedState g = e.state(-74, 399, et);
    EXPECT_GT(g.position_m().norm(), 0.5 * 1.496e11);
    EXPECT_LT(g.position_m().norm(), 2.7 * 1.496e11);
}

TEST(Ephemeris, LaterFileWinsWhereItCovers) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    e.load(aga_test::kernel("de430sub.bsp"));
    const double inside = (2454373.5 - 2451545.0) * 86400.0, outside = 0.0;
    const SourcedState a = e.state("EARTH", "SSB", inside);
    EXPECT_EQ(a.source, "de430sub.bsp");
    EXPECT_EQ(e.state("EARTH", "SSB", outside).source, "de405s_littleendian.bsp");
    // DE405 and DE430 agree to kilometres for the Earth in 2007.
    Ephemeris only405;
    only405.load(aga_test::kernel("de405s_littleendian.bsp"));
    EXPECT_LT((only405.state("EARTH", "SSB", inside).position_m() - a.position_m()).norm(), 1.0e4);
    // Loading in the other order flips the priority.
    Ephemeris r;
    r.load(aga_test::kernel("de430sub.bsp"));
    r.load(aga_test::kernel("de405s_littleendian.bsp"));
    EXPECT_EQ(r.state("EARTH", "SSB", inside).source, "de405s_littleendian.bsp");
}

TEST(Ephemeris, EclipticFrame) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    const double et = 1.0e8;
    const SourcedState eq = e.state("EARTH BARYCENTER", "SUN", et, "J2000");
    const SourcedState ec = e.state("EARTH BARYCENTER", "SUN", et, "ECLIPJ2000");
    const double eps = 84381.448 / 3600.0 * std::numbers::pi / 180.0;
    const Eigen::Vector3d expect(eq.position_m().x(),
                                 std::cos(eps) * eq.position_m().y() + std::sin(eps) * eq.position_m().z(),
                                 -std::sin(eps) * eq.position_m().y() + std::cos(eps) * eq.position_m().z());
    EXPECT_LT((ec.position_m() - expect).norm(), 1e-3);
    EXPECT_LT(std::abs(ec.position_m().z()), 1.0e7);  // the EMB stays within ~1e4 km of the ecliptic
    EXPECT_LT((e.state(3, 10, et, 17).position_m() - ec.position_m()).norm(), 1e-6);
    EXPECT_THROW(e.state("EARTH", "SUN", et, "NOT_A_FRAME"), InvalidInputError);
    EXPECT_THROW(e.state("EARTH", "SUN", et, "13000"), InvalidInputError);
}

TEST(Ephemeris, B1950MatchesIau1976Precession) {
    // B1950 -> J2000 is the IAU 1976 precession from B1950.0 (JD 2433282.4235) to J2000.
    const Eigen::Matrix3d r = rotation_from_j2000(2).transpose();
    const double zeta = 1152.84248596724, z = 1153.04066200330, theta = 1002.26108439117;
    const double as = std::numbers::pi / 180.0 / 3600.0;
    const Eigen::Matrix3d p =
        axis_rotation(3, -z * as) * axis_rotation(2, theta * as) * axis_rotation(3, -zeta * as);
    EXPECT_LT((r - p).norm(), 1e-15);
    EXPECT_EQ(inertial_frame_id("ECLIPJ2000"), 17);
    EXPECT_EQ(inertial_frame_name(4), "DE-118");
}

TEST(Ephemeris, CoverageErrorNamesBodyEpochAndCoverage) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    const double ulysses_jupiter = parse_epoch_tdb("1992-02-08T12:00:00 TDB", nullptr);
    try {
        e.state("JUPITER BARYCENTER", "SUN", ulysses_jupiter);
        FAIL() << "DE405s does not cover 1992: must not fall back silently";
    } catch (const CoverageError& ex) {
        const std::string m = ex.what();
        EXPECT_NE(m.find("JUPITER BARYCENTER (5)"), std::string::npos) << m;
        EXPECT_NE(m.find("1992-02-08"), std::string::npos) << m;
        EXPECT_NE(m.find("-94651137"), std::string::npos) << m;  // loaded coverage start
        EXPECT_NE(m.find("315662463"), std::string::npos) << m;
        EXPECT_NE(m.find("1997-01-01"), std::string::npos) << m;
    }
    // The builtin answers only when asked.
    const SourcedState b =
        e.state("JUPITER BARYCENTER", "SUN", ulysses_jupiter, "J2000", EphemerisMode::builtin);
    EXPECT_EQ(b.source, "builtin");
    EXPECT_NEAR(b.position_m().norm(), 5.4 * 1.496e11, 0.4 * 1.496e11);
}

TEST(Ephemeris, UnknownBodyErrorsNameTheBody) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    try {
        e.state("TITAN", "SUN", 0.0);
        FAIL();
    } catch (const UnknownBodyError& ex) {
        const std::string m = ex.what();
        EXPECT_NE(m.find("TITAN (606)"), std::string::npos) << m;
        EXPECT_NE(m.find("de405s_littleendian.bsp"), std::string::npos) << m;
        EXPECT_NE(m.find("2000-01-01"), std::string::npos) << m;
    }
    EXPECT_THROW(e.state("NO SUCH BODY", "SUN", 0.0), UnknownBodyError);
    EXPECT_THROW(e.state("PLUTO", "SUN", 0.0, "J2000", EphemerisMode::builtin), UnknownBodyError);
    Ephemeris none;
    EXPECT_THROW(none.state("EARTH", "SUN", 0.0, "J2000", EphemerisMode::kernels), CoverageError);
}

TEST(Ephemeris, NoKernelsMeansBuiltin) {
    Ephemeris e;
    const SourcedState s = e.state("EARTH", "SUN", 0.0);
    EXPECT_EQ(s.source, "builtin");
    EXPECT_NEAR(s.position_m().norm(), 1.4710e11, 0.0005e11);  // early January: near perihelion
    EXPECT_NEAR(s.velocity_mps().norm(), 30287.0, 30.0);
    const SourcedState b = Ephemeris::builtin().state("MARS", "SUN", 0.0);
    EXPECT_EQ(b.source, "builtin");
}

TEST(Ephemeris, BuiltinAgainstDe405Over1997To2010) {
    Ephemeris de405;
    de405.load(aga_test::kernel("de405s_littleendian.bsp"));
    struct Case {
        const char* name;
        int body;
        double max_pos_m, max_vel_mps;
    };
    // Expected accuracy: eraEpv00 (Earth) a few km; eraPlan94 a few arcsec for the inner
    // planets and tens of arcsec for Jupiter (Simon et al. 1994).
    const Case cases[] = {
        {"Earth", 399, 5.0e4, 0.05}, {"Mars", 499, 2.0e7, 5.0}, {"Jupiter", 5, 1.0e9, 20.0}};
    for (const Case& c : cases) {
        double dp = 0, dv = 0;
        for (double et = de405_start; et < de405_stop; et += 86400.0 * 5) {
            const SourcedState a = de405.state(c.body, 10, et);
            const SourcedState b = de405.state(c.body, 10, et, 1, EphemerisMode::builtin);
            dp = std::max(dp, (a.position_m() - b.position_m()).norm());
            dv = std::max(dv, (a.velocity_mps() - b.velocity_mps()).norm());
        }
        std::printf("[builtin vs DE405 1997-2010] %-7s max |dr| = %.1f km, max |dv| = %.4f m/s\n", c.name,
                    dp / 1e3, dv);
        EXPECT_LT(dp, c.max_pos_m) << c.name;
        EXPECT_LT(dv, c.max_vel_mps) << c.name;
    }
}

TEST(Ephemeris, SegmentsListing) {
    const auto segs = Ephemeris::segments_of_file(aga_test::kernel("mar022-1.bsp"));
    ASSERT_EQ(segs.size(), 7u);
    EXPECT_EQ(segs[0].target, 401);
    EXPECT_EQ(segs[0].center, 4);
    EXPECT_EQ(segs[0].frame, 4);  // DE-118
    EXPECT_EQ(segs[0].type, 3);
    EXPECT_NEAR(segs[0].start_tdb_s, (2441225.5 - 2451545.0) * 86400.0, 1e-3);
    EXPECT_NEAR(segs[0].stop_tdb_s, (2441591.5 - 2451545.0) * 86400.0, 1e-3);
    EXPECT_EQ(segs[0].file, "mar022-1.bsp");
    Ephemeris e;
    e.load(aga_test::kernel("de405s_bigendian.bsp"));
    e.load(aga_test::kernel("mar022-1.bsp"));
    EXPECT_EQ(e.segments().size(), 22u);
    EXPECT_EQ(e.segments("mar022-1.bsp").size(), 7u);
}

TEST(DafReader, TruncatedAndCorruptFilesGiveErrorsNamingTheFile) {
    const std::string src = aga_test::kernel("de405s_littleendian.bsp");
    const std::string small = temp_file("aga_eph_trunc_small.bsp"), mid = temp_file("aga_eph_trunc_mid.bsp"),
                      junk = temp_file("aga_eph_junk.bsp");
    write_prefix(src, small, 700);
    write_prefix(src, mid, 700000);
    std::ofstream(junk) << std::string(4096, 'x');
    for (const auto& [path, words] :
         {std::pair<std::string, const char*>{small, "truncated"}, {mid, "truncated"}, {junk, "not a DAF"}}) {
        try {
            SpkFile f(path);
            FAIL() << path;
        } catch (const KernelFormatError& ex) {
            const std::string m = ex.what();
            EXPECT_NE(m.find(path), std::string::npos) << m;
            EXPECT_NE(m.find(words), std::string::npos) << m;
        }
        Ephemeris e;
        EXPECT_THROW(e.load(path), KernelFormatError);
    }
    EXPECT_THROW(SpkFile("/nonexistent/file.bsp"), KernelFormatError);
    // A text kernel handed to the SPK reader is refused, not misread.
    EXPECT_THROW(SpkFile(aga_test::kernel("naif0012.tls")), KernelFormatError);
    std::filesystem::remove(small);
    std::filesystem::remove(mid);
    std::filesystem::remove(junk);
}

TEST(DafReader, FileRecordAndComments) {
    DafFile d(aga_test::kernel("allspk_littleendian.bsp"));
    EXPECT_EQ(d.id_word(), "DAF/SPK");
    EXPECT_EQ(d.nd(), 2);
    EXPECT_EQ(d.ni(), 6);
    EXPECT_EQ(d.internal_name(), "SPKMERGE");
    EXPECT_EQ(d.arrays().size(), 71u);
    const std::string c = d.comments();
    EXPECT_GT(c.size(), 100u);
    DafFile old(aga_test::kernel("de405s_bigendian.bsp"));
    EXPECT_EQ(old.id_word(), "NAIF/DAF");  // pre-LOCFMT file: order inferred from ND
    EXPECT_EQ(old.byte_order(), ByteOrder::big_endian);
}

TEST(Performance, Type2LookupUnderAMicrosecond) {
    SpkFile f(aga_test::kernel("de405s_littleendian.bsp"));
    const std::size_t seg = find(f, 3, 0);
    double sink = 0;
    const int n = 200000;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sink += f.evaluate(seg, de405_start + 2000.0 * i)[0];
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
    std::printf("[perf] type 2 segment evaluation: %.3f us per state (checksum %g)\n", us, sink);
    EXPECT_LT(us, 5.0);  // target 1 us; loose bound so a loaded CI machine does not flake
}

TEST(Performance, ChainedStateLookup) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    double sink = 0;
    const int n = 50000;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sink += e.state(499, 10, de405_start + 7000.0 * i, 17).position_m().x();
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
    std::printf("[perf] Ephemeris::state Mars wrt Sun, ECLIPJ2000 (3 segments): %.3f us (checksum %g)\n", us,
                sink);
    EXPECT_LT(us, 50.0);
}

namespace {
long resident_kb() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return -1;
}
}  // namespace

TEST(Performance, LargeKernelIsMappedNotRead) {
    // de405s followed by 200 MB of (sparse) padding: opening must touch only the file and
    // summary records plus each segment's directory words.
    const std::string path = temp_file("aga_eph_large.bsp");
    std::filesystem::copy_file(aga_test::kernel("de405s_littleendian.bsp"), path,
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::resize_file(path, std::filesystem::file_size(path) + (200u << 20));
    const long before = resident_kb();
    const auto t0 = std::chrono::steady_clock::now();
    Ephemeris e;
    e.load(path);
    const SourcedState s = e.state("EARTH", "SUN", 1.0e8);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const long grown = resident_kb() - before;
    std::printf("[perf] open + first state of a %zu MB kernel: %.2f ms, resident memory +%ld kB\n",
                static_cast<std::size_t>(std::filesystem::file_size(path) >> 20), ms, grown);
    EXPECT_GT(s.position_m().norm(), 1.4e11);
    EXPECT_LT(grown, 20 * 1024);
    EXPECT_LT(ms, 500.0);
    std::filesystem::remove(path);
}

TEST(Ephemeris, ConcurrentLookupsAgreeWithSerial) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_bigendian.bsp"));
    e.load(aga_test::kernel("mro_psp4_ssd_mro95a_sub.bsp"));
    const double t0 = (2454373.0 - 2451545.0) * 86400.0;
    std::vector<double> serial(4000);
    for (std::size_t i = 0; i < serial.size(); ++i)
        serial[i] = e.state(i % 2 ? -74 : 499, 10, t0 + 30.0 * static_cast<double>(i), 17).position_m().x();
    std::vector<std::thread> threads;
    std::atomic<int> mismatches{0};
    for (int k = 0; k < 4; ++k)
        threads.emplace_back([&, k] {
            const Ephemeris copy = e;  // copies share the mapped files
            for (std::size_t i = static_cast<std::size_t>(k); i < serial.size(); i += 4)
                if ((k % 2 ? copy : e)
                        .state(i % 2 ? -74 : 499, 10, t0 + 30.0 * static_cast<double>(i), 17)
                        .position_m()
                        .x() != serial[i])
                    ++mismatches;
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(mismatches.load(), 0);
}
