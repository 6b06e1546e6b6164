// Corrupted kernels: every failure is an exception naming the file, never a crash or a read past
// the end (run under ASan/UBSan to make the latter visible; the test itself checks no escape).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/spk.hpp"
#include "aga/ephemeris/spk_writer.hpp"
#include "test_helpers.hpp"

using namespace aga::ephemeris;

namespace {

std::string read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_all(const std::string& path, const std::string& data) {
    std::ofstream(path, std::ios::binary).write(data.data(), static_cast<std::streamsize>(data.size()));
}

/// Opens `path` and evaluates every segment at a spread of epochs; returns false if any
/// exception other than EphemerisError escapes.
bool exercise(const std::string& path, int& errors) {
    try {
        SpkFile f(path);
        for (std::size_t i = 0; i < f.segments().size(); ++i) {
            const auto& s = f.segments()[i];
            for (int k = 0; k <= 8; ++k) {
                const double et = std::isfinite(s.start_tdb_s) && std::isfinite(s.stop_tdb_s)
                                      ? s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * k / 8
                                      : 0.0;
                try {
                    (void)f.evaluate(i, et);
                } catch (const EphemerisError&) {
                    ++errors;
                }
            }
        }
    } catch (const EphemerisError& e) {
        ++errors;
        if (std::string(e.what()).find(path) == std::string::npos) return false;
    } catch (...) {
        return false;
    }
    return true;
}

}  // namespace

TEST(Robustness, RandomCorruptionNeverEscapes) {
    const std::string base = (std::filesystem::temp_directory_path() / "aga_eph_fuzz_base.bsp").string();
    const std::string path = (std::filesystem::temp_directory_path() / "aga_eph_fuzz.bsp").string();
    std::vector<SpkSegmentSpec> segs(4);
    const int types[] = {13, 9, 12, 8};
    for (int k = 0; k < 4; ++k) {
        segs[k].target = -10 - k;
        segs[k].type = types[k];
        for (int i = 0; i < 150; ++i) {
            StateSample s;
            s.et_tdb_s = 1000.0 * i;
            s.position_m = Eigen::Vector3d(7e6 * std::cos(i * 0.01), 7e6 * std::sin(i * 0.01), 1e5);
            s.velocity_mps = Eigen::Vector3d(-70 * std::sin(i * 0.01), 70 * std::cos(i * 0.01), 0);
            segs[k].samples.push_back(s);
        }
    }
    write_spk(base, segs);
    const std::string good = read_all(base);
    std::mt19937 rng(12345);
    int errors = 0;
    for (int trial = 0; trial < 400; ++trial) {
        std::string data = good;
        const int hits = 1 + static_cast<int>(rng() % 6);
        for (int h = 0; h < hits; ++h) {
            // Aim at the file record, the summary record and the metadata words most of the time.
            std::size_t at;
            switch (rng() % 4) {
                case 0:
                    at = rng() % 1024;
                    break;
                case 1:
                    at = data.size() - 2048 + rng() % 2048;
                    break;
                default:
                    at = rng() % data.size();
                    break;
            }
            if (rng() % 2) {
                const double v[] = {NAN, INFINITY, -1.0, 1e300, 0.0, 3.0, 1e9, -1e18};
                const double x = v[rng() % 8];
                std::memcpy(data.data() + (at & ~std::size_t{7}) % (data.size() - 8), &x, 8);
            } else {
                data[at] = static_cast<char>(rng());
            }
        }
        if (trial % 10 == 0) data.resize(rng() % data.size());  // truncation
        write_all(path, data);
        EXPECT_TRUE(exercise(path, errors)) << "trial " << trial;
        Ephemeris e;
        try {
            e.load(path);
            (void)e.state(-10, 0, 5000.0);
        } catch (const EphemerisError&) {
        } catch (...) {
            ADD_FAILURE() << "non-ephemeris exception, trial " << trial;
        }
    }
    EXPECT_GT(errors, 50);  // corruption is detected, not just survived
    std::filesystem::remove(base);
    std::filesystem::remove(path);
}

TEST(Robustness, MarsCentreMissingHintsAtBarycentre) {
    Ephemeris e;
    e.load(aga_test::kernel("de430sub.bsp"));  // planets as barycentres only, no 499
    try {
        e.state("MARS", "SUN", (2454373.5 - 2451545.0) * 86400.0);
        FAIL();
    } catch (const UnknownBodyError& ex) {
        const std::string m = ex.what();
        EXPECT_NE(m.find("MARS (499)"), std::string::npos) << m;
        EXPECT_NE(m.find("MARS BARYCENTER (4)"), std::string::npos) << m;
    }
    EXPECT_NO_THROW(e.state("MARS BARYCENTER", "SUN", (2454373.5 - 2451545.0) * 86400.0));
}

TEST(Robustness, AbsurdEpochsFailCleanly) {
    Ephemeris e;
    e.load(aga_test::kernel("de405s_littleendian.bsp"));
    EXPECT_THROW(e.state("EARTH", "SUN", 1e300), CoverageError);
    EXPECT_THROW(e.state("EARTH", "SUN", NAN), InvalidInputError);
    EXPECT_THROW(e.state("EARTH", "SUN", 1e300, "J2000", EphemerisMode::builtin), CoverageError);
}
