// SPK types 1 and 8 (no independent reader covers them): self-consistency of position and
// velocity, continuity across record boundaries, and distances within the published orbits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "aga/ephemeris/daf.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/frames.hpp"
#include "aga/ephemeris/spk.hpp"
#include "aga/ephemeris/spk_writer.hpp"
#include "test_helpers.hpp"

using namespace aga::ephemeris;

namespace {

double norm3(const std::array<double, 6>& s, int off = 0) {
    return std::sqrt(s[off] * s[off] + s[off + 1] * s[off + 1] + s[off + 2] * s[off + 2]);
}

/// Max over sampled epochs of |(r(t+h) - r(t-h)) / 2h - v(t)| / |v(t)|, km/s relative.
double finite_difference_check(const SpkFile& f, std::size_t seg, int samples, double h) {
    const auto& s = f.segments()[seg];
    double worst = 0;
    for (int i = 1; i < samples; ++i) {
        const double et = s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * i / samples;
        const auto a = f.evaluate(seg, et - h), b = f.evaluate(seg, et + h), c = f.evaluate(seg, et);
        double err = 0;
        for (int k = 0; k < 3; ++k) {
            const double fd = (b[k] - a[k]) / (2 * h);
            err += (fd - c[k + 3]) * (fd - c[k + 3]);
        }
        worst = std::max(worst, std::sqrt(err) / norm3(c, 3));
    }
    return worst;
}

/// Record boundary epochs of a type 1 segment: its final-epoch table (SPK RR type 1 layout).
std::vector<double> type1_boundaries(const SpkFile& f, std::size_t seg) {
    const auto& s = f.segments()[seg];
    const auto n = static_cast<std::int64_t>(f.daf().read_double(s.end));
    std::vector<double> out;
    for (std::int64_t i = 0; i + 1 < n; ++i) out.push_back(f.daf().read_double(s.begin + 71 * n + i));
    return out;
}

struct Jumps {
    double max_position_km = 0, max_velocity_km_s = 0;
    std::size_t boundaries = 0, velocity_jumps = 0;  // boundaries with a jump above 0.1 mm/s
};

/// State from the record ending at a boundary against the state from the next record at the
/// very next representable epoch: a wrong record layout or evaluation shows as a jump at every
/// boundary; a real impulsive event (a momentum desaturation) at a few.
Jumps boundary_jumps(const SpkFile& f, std::size_t seg) {
    Jumps j;
    const auto& s = f.segments()[seg];
    for (double t : type1_boundaries(f, seg)) {
        if (t <= s.start_tdb_s || t >= s.stop_tdb_s) continue;
        const auto a = f.evaluate(seg, t), b = f.evaluate(seg, std::nextafter(t, s.stop_tdb_s));
        std::array<double, 6> d{};
        for (int k = 0; k < 6; ++k) d[k] = b[k] - a[k];
        j.max_position_km = std::max(j.max_position_km, norm3(d));
        j.max_velocity_km_s = std::max(j.max_velocity_km_s, norm3(d, 3));
        ++j.boundaries;
        if (norm3(d, 3) > 1e-7) ++j.velocity_jumps;
    }
    return j;
}

}  // namespace

TEST(SpkType1, MroWithinItsPublishedOrbitAndSelfConsistent) {
    SpkFile f(aga_test::kernel("mro_psp4_ssd_mro95a_sub.bsp"));
    ASSERT_EQ(f.segments().size(), 1u);
    const auto& s = f.segments()[0];
    EXPECT_EQ(s.type, 1);
    EXPECT_EQ(s.target, -74);
    EXPECT_EQ(s.center, 4);
    // MRO's primary science orbit: 255 x 320 km altitude, Mars mean radius 3389.5 km.
    double rmin = 1e30, rmax = 0;
    for (int i = 0; i <= 2000; ++i) {
        const double et = s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * i / 2000;
        const auto st = f.evaluate(0, et);
        rmin = std::min(rmin, norm3(st));
        rmax = std::max(rmax, norm3(st));
        const double v = norm3(st, 3);
        EXPECT_GT(v, 3.2);
        EXPECT_LT(v, 3.6);
    }
    std::printf("[type 1] MRO distance from Mars barycentre: %.1f .. %.1f km\n", rmin, rmax);
    EXPECT_GT(rmin, 3389.5 + 200);
    EXPECT_LT(rmax, 3396.2 + 330);
    const double fd = finite_difference_check(f, 0, 400, 0.5);
    std::printf("[type 1] MRO finite-difference vs velocity: %.2e relative\n", fd);
    EXPECT_LT(fd, 1e-7);
    const Jumps j = boundary_jumps(f, 0);
    std::printf("[type 1] MRO %zu record boundaries: max jump %.3e m, %.3e m/s; %zu above 0.1 mm/s\n",
                j.boundaries, j.max_position_km * 1e3, j.max_velocity_km_s * 1e3, j.velocity_jumps);
    EXPECT_GT(j.boundaries, 1000u);
    EXPECT_LT(j.max_position_km, 1e-3);               // 1 m
    EXPECT_LT(j.max_velocity_km_s, 1e-5);             // 1 cm/s even at an impulsive event
    EXPECT_LE(j.velocity_jumps * 100, j.boundaries);  // smooth at 99 % of the boundaries
}

TEST(SpkType1, CassiniWithinItsOrbitAndContinuous) {
    SpkFile f(aga_test::kernel("130212AP_SK_13043_13058.bsp"));
    ASSERT_EQ(f.segments().size(), 4u);
    EXPECT_EQ(f.daf().byte_order(), ByteOrder::big_endian);
    double rmin = 1e30, rmax = 0;
    for (std::size_t seg = 0; seg < f.segments().size(); ++seg) {
        const auto& s = f.segments()[seg];
        EXPECT_EQ(s.type, 1);
        EXPECT_EQ(s.target, -82);
        EXPECT_EQ(s.center, 6);
        for (int i = 0; i <= 500; ++i) {
            const auto st = f.evaluate(seg, s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * i / 500);
            rmin = std::min(rmin, norm3(st));
            rmax = std::max(rmax, norm3(st));
        }
        EXPECT_LT(finite_difference_check(f, seg, 200, 1.0), 1e-7);
        const Jumps j = boundary_jumps(f, seg);
        std::printf(
            "[type 1] Cassini segment %zu, %zu boundaries: max jump %.3e m, %.3e m/s; %zu above 0.1 mm/s\n",
            seg, j.boundaries, j.max_position_km * 1e3, j.max_velocity_km_s * 1e3, j.velocity_jumps);
        EXPECT_LT(j.max_position_km, 1e-3) << "segment " << seg;
        EXPECT_LE(j.velocity_jumps * 100, j.boundaries) << "segment " << seg;
    }
    // Cassini's 2013 inclined orbits: periapsis a few Saturn radii (60268 km), apoapsis < 60 Rs.
    std::printf("[type 1] Cassini distance from Saturn barycentre: %.0f .. %.0f km\n", rmin, rmax);
    EXPECT_GT(rmin, 1.5 * 60268.0);
    EXPECT_LT(rmax, 60.0 * 60268.0);
    // Consecutive segments meet: the state at a shared boundary agrees from both sides.
    for (std::size_t seg = 0; seg + 1 < f.segments().size(); ++seg) {
        const double t = f.segments()[seg].stop_tdb_s;
        ASSERT_NEAR(t, f.segments()[seg + 1].start_tdb_s, 1e-6);
        const auto a = f.evaluate(seg, t), b = f.evaluate(seg + 1, t);
        std::array<double, 6> d{};
        for (int k = 0; k < 6; ++k) d[k] = a[k] - b[k];
        EXPECT_LT(norm3(d), 1.0) << "segments " << seg << "/" << seg + 1;  // km, independent fits
    }
}

TEST(SpkType1, LittleEndianCassiniInMergedFileAgreesWithBigEndianFile) {
    // allspk_littleendian.bsp carries a separately produced MONTE type 1 segment for -82.
    SpkFile merged(aga_test::kernel("allspk_littleendian.bsp"));
    SpkFile cassini(aga_test::kernel("130212AP_SK_13043_13058.bsp"));
    std::size_t seg = merged.segments().size();
    for (std::size_t i = 0; i < merged.segments().size(); ++i)
        if (merged.segments()[i].target == -82 && merged.segments()[i].type == 1) seg = i;
    ASSERT_LT(seg, merged.segments().size());
    EXPECT_LT(finite_difference_check(merged, seg, 200, 1.0), 1e-7);
    const auto& s = merged.segments()[seg];
    for (int i = 1; i < 50; ++i) {
        const double et = s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * i / 50;
        for (std::size_t k = 0; k < cassini.segments().size(); ++k) {
            const auto& c = cassini.segments()[k];
            if (et < c.start_tdb_s || et > c.stop_tdb_s) continue;
            const auto a = merged.evaluate(seg, et), b = cassini.evaluate(k, et);
            std::array<double, 6> d{};
            for (int j = 0; j < 6; ++j) d[j] = a[j] - b[j];
            EXPECT_LT(norm3(d), 50.0);  // different reconstructions of the same orbit: tens of km at most
            break;
        }
    }
}

TEST(SpkType8, GoldstoneStationFixedOnEarth) {
    SpkFile f(aga_test::kernel("allspk_littleendian.bsp"));
    int found = 0;
    for (std::size_t i = 0; i < f.segments().size(); ++i) {
        const auto& s = f.segments()[i];
        if (s.type != 8) continue;
        ++found;
        EXPECT_EQ(s.target, 399013);
        EXPECT_EQ(s.frame, 13000);  // ITRF93: a station is fixed there
        for (int k = 0; k <= 20; ++k) {
            const auto st = f.evaluate(i, s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * k / 20);
            EXPECT_GT(norm3(st), 6350.0);  // Goldstone DSS-13 ~ 6372 km from the geocentre
            EXPECT_LT(norm3(st), 6385.0);
            EXPECT_LT(norm3(st, 3), 1e-6);
        }
    }
    EXPECT_EQ(found, 2);
    // The Ephemeris refuses the non-inertial frame clearly instead of guessing.
    Ephemeris e;
    e.load(aga_test::kernel("allspk_littleendian.bsp"));
    double et = 0;
    for (const auto& s : f.segments())
        if (s.type == 8) et = 0.5 * (s.start_tdb_s + s.stop_tdb_s);
    try {
        e.state(399013, 399, et);
        FAIL() << "expected an error for frame 13000";
    } catch (const EphemerisError& ex) {
        EXPECT_NE(std::string(ex.what()).find("13000"), std::string::npos) << ex.what();
    }
}

TEST(SpkFrames, De125SegmentsRotateToJ2000) {
    // mar022-1.bsp gives the planets in frame 11 (DE-125, a B1950-based frame) for 1971-72. The
    // B1950 -> J2000 precession is ~0.7 deg, i.e. ~3e6 km at Mars: rotated to J2000 the DE-125
    // Mars barycentre must agree with the built-in (J2000) theory to its ~2e4 km accuracy.
    Ephemeris e;
    e.load(aga_test::kernel("mar022-1.bsp"));
    SpkFile f(aga_test::kernel("mar022-1.bsp"));
    std::size_t seg = f.segments().size();
    for (std::size_t i = 0; i < f.segments().size(); ++i)
        if (f.segments()[i].target == 4 && f.segments()[i].center == 0) seg = i;
    ASSERT_LT(seg, f.segments().size());
    ASSERT_EQ(f.segments()[seg].frame, 11);
    double rotated = 0, raw = 0;
    for (int k = 1; k < 20; ++k) {
        const auto& s = f.segments()[seg];
        const double et = s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * k / 20;
        const SourcedState j2000 = e.state(4, 10, et);  // rotated from frame 11 by the reader
        const SourcedState builtin = e.state(4, 10, et, 1, EphemerisMode::builtin);
        const auto m = f.evaluate(seg, et);
        rotated = std::max(rotated, (j2000.position_m() - builtin.position_m()).norm());
        // the same chain without rotation: frame-11 components taken as J2000
        Eigen::Vector3d p(m[0], m[1], m[2]);
        const SourcedState sun_j2000 = e.state(10, 0, et);
        const Eigen::Matrix3d r = rotation_from_j2000(11);
        const Eigen::Vector3d unrotated = p * 1e3 - r * sun_j2000.position_m();
        raw = std::max(raw, (unrotated - builtin.position_m()).norm());
    }
    std::printf(
        "[frames] Mars barycentre 1971-72 from DE-125 frame vs builtin: rotated %.0f km, unrotated %.0f km\n",
        rotated / 1e3, raw / 1e3);
    EXPECT_LT(rotated, 1.0e8);            // 1e5 km
    EXPECT_GT(raw, 1.0e9);                // 1e6 km: the rotation matters and has the right sense
    EXPECT_EQ(f.segments()[0].frame, 4);  // the satellites are in DE-118
}

TEST(SpkType21, MroDifferenceLinesRepackedAsType21GiveTheSameStates) {
    // Type 21 is type 1 with a variable MAXDIM. Repack MRO's type 1 records with MAXDIM 15 and
    // 20 (zero padding, which the orders KQ never reach) and check the states are identical.
    SpkFile f(aga_test::kernel("mro_psp4_ssd_mro95a_sub.bsp"));
    const auto& s = f.segments()[0];
    const auto n = static_cast<std::int64_t>(f.daf().read_double(s.end));
    std::vector<double> words(static_cast<std::size_t>(s.end - s.begin + 1));
    f.daf().read_doubles(s.begin, words.size(), words.data());
    const std::string path = (std::filesystem::temp_directory_path() / "aga_eph_type21.bsp").string();
    std::vector<RawSpkSegment> raw;
    for (int maxdim : {15, 20}) {
        RawSpkSegment r;
        r.target = -74;
        r.center = 4;
        r.type = 21;
        r.start_tdb_s = s.start_tdb_s;
        r.stop_tdb_s = s.stop_tdb_s;
        r.name = "MRO AS TYPE 21 MAXDIM " + std::to_string(maxdim);
        for (std::int64_t i = 0; i < n; ++i) {
            const double* rec = words.data() + 71 * i;
            r.data.push_back(rec[0]);
            for (int k = 0; k < maxdim; ++k) r.data.push_back(k < 15 ? rec[1 + k] : 0.0);
            for (int k = 0; k < 6; ++k) r.data.push_back(rec[16 + k]);
            for (int c = 0; c < 3; ++c)
                for (int k = 0; k < maxdim; ++k) r.data.push_back(k < 15 ? rec[22 + 15 * c + k] : 0.0);
            for (int k = 0; k < 4; ++k) r.data.push_back(rec[67 + k]);
        }
        // final epochs and directory as in type 1, then MAXDIM and N
        r.data.insert(r.data.end(), words.begin() + 71 * n, words.end() - 1);
        r.data.push_back(maxdim);
        r.data.push_back(static_cast<double>(n));
        raw.push_back(std::move(r));
    }
    write_spk_raw(path, raw);
    SpkFile t21(path);
    ASSERT_EQ(t21.segments().size(), 2u);
    for (std::size_t seg = 0; seg < 2; ++seg) {
        EXPECT_EQ(t21.segments()[seg].type, 21);
        for (int i = 0; i <= 500; ++i) {
            const double et = s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * i / 500;
            const auto a = f.evaluate(0, et), b = t21.evaluate(seg, et);
            for (int k = 0; k < 6; ++k) ASSERT_EQ(a[k], b[k]) << "maxdim segment " << seg << " at " << et;
        }
    }
    std::filesystem::remove(path);
}
