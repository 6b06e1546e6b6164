// Corrupted kernels: every failure is an exception naming the file, never a crash or a read past
// the end (run under ASan/UBSan to make the latter visible; the test itself checks no escape).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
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

namespace {

// A copy of de405s_littleendian.bsp with `edit` applied to its bytes, at `name` in the temp folder.
std::string edited_copy(const std::string& name,
                        const std::function<void(std::string&, const SpkFile&)>& edit) {
    const std::string src = aga_test::kernel("de405s_littleendian.bsp");
    std::string data = read_all(src);
    const SpkFile original(src);
    edit(data, original);
    const std::string path = (std::filesystem::temp_directory_path() / name).string();
    write_all(path, data);
    return path;
}

void put_double(std::string& data, std::int64_t word, double v) {
    std::memcpy(data.data() + (word - 1) * 8, &v, 8);  // little-endian file on a little-endian host
}

}  // namespace

TEST(Robustness, NonFiniteOrHugeCoefficientsAreAnErrorNotANullState) {
    // NaN/Inf/1e308 Chebyshev coefficients must be an error naming the file, not null states and a
    // "succeeded" patch with null deltas.
    for (const double bad : {std::nan(""), HUGE_VAL, 1e308, -1e200}) {
        SCOPED_TRACE(bad);
        const std::string path =
            edited_copy("aga_eph_bad_coefficients.bsp", [&](std::string& d, const SpkFile& f) {
                const auto& s = f.segments()[0];
                ASSERT_TRUE(s.type == 2 || s.type == 3);
                for (std::int64_t w = s.begin + 2; w < s.begin + 8; ++w)
                    put_double(d, w, bad);  // record 1: x coefficients
            });
        const SpkFile f(path);
        const auto& s = f.segments()[0];
        try {
            const auto st = f.evaluate(0, s.start_tdb_s);
            FAIL() << "no error; x = " << st[0];
        } catch (const KernelFormatError& e) {
            EXPECT_NE(std::string(e.what()).find("corrupt data"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        }
        std::filesystem::remove(path);
    }
}

TEST(Robustness, NonAsciiSegmentNamesAreEscaped) {
    // A non-UTF-8 name byte would make `aga kernels` abort (nlohmann type_error.316): it is escaped.
    std::string name0;
    const std::string path = edited_copy("aga_eph_bad_name.bsp", [&](std::string& d, const SpkFile& f) {
        name0 = f.segments()[0].name;
        ASSERT_FALSE(name0.empty());
        const auto at = d.find(name0);
        ASSERT_NE(at, std::string::npos);
        d[at] = '\xff';
        d[at + 1] = '\x01';
    });
    const SpkFile f(path);
    const std::string& n = f.segments()[0].name;
    EXPECT_EQ(n.substr(0, 8), "\\xFF\\x01") << n;
    EXPECT_EQ(n.substr(8), name0.substr(2));
    EXPECT_NO_THROW((void)nlohmann::json(n).dump());
    std::filesystem::remove(path);
}

TEST(Robustness, AFifoIsRefusedWithoutBlocking) {
    // A FIFO as --kernels would block agad's start-up (the open waits for a writer): it is refused.
    const std::string fifo = (std::filesystem::temp_directory_path() / "aga_eph_fifo.bsp").string();
    std::filesystem::remove(fifo);
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    Ephemeris e;
    EXPECT_THROW(e.load(fifo), KernelFormatError);
    EXPECT_THROW(SpkFile{fifo}, KernelFormatError);
    std::filesystem::remove(fifo);
}
