// The SPK reader against python3-jplephem, an independent implementation (types 2 and 3):
// positions within 1 m and velocities within 1 mm/s for every segment at a few hundred epochs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "aga/ephemeris/spk.hpp"
#include "test_helpers.hpp"

using aga::ephemeris::SpkFile;

namespace {

struct Maxima {
    double position_km = 0, velocity_km_s = 0;
    std::size_t compared = 0;
};

Maxima compare_with_jplephem(const std::string& name, int epochs_per_segment) {
    Maxima m;
    std::string error;
    const auto ref = aga_test::jplephem_reference(aga_test::kernel(name), epochs_per_segment, error);
    if (ref.empty()) {
        ADD_FAILURE() << "jplephem reference unavailable: " << error;
        return m;
    }
    SpkFile f(aga_test::kernel(name));
    for (const auto& r : ref) {
        const std::size_t idx = r.segment;
        if (idx >= f.segments().size() || f.segments()[idx].target != r.target ||
            f.segments()[idx].center != r.center) {
            ADD_FAILURE() << name << ": segment " << idx << " is not " << r.target << " wrt " << r.center;
            continue;
        }
        const auto s = f.evaluate(idx, r.et);
        double dp = 0, dv = 0;
        for (int k = 0; k < 3; ++k) {
            dp += (s[k] - r.state[k]) * (s[k] - r.state[k]);
            dv += (s[k + 3] - r.state[k + 3]) * (s[k + 3] - r.state[k + 3]);
        }
        dp = std::sqrt(dp);
        dv = std::sqrt(dv);
        m.position_km = std::max(m.position_km, dp);
        m.velocity_km_s = std::max(m.velocity_km_s, dv);
        ++m.compared;
        EXPECT_LT(dp, 1e-3) << name << " " << r.target << " wrt " << r.center << " at " << r.et;
        EXPECT_LT(dv, 1e-6) << name << " " << r.target << " wrt " << r.center << " at " << r.et;
    }
    std::printf("[jplephem] %-26s %5zu states: max |dr| = %.3e m, max |dv| = %.3e m/s\n", name.c_str(),
                m.compared, m.position_km * 1e3, m.velocity_km_s * 1e3);
    return m;
}

}  // namespace

TEST(SpkReference, De405LittleEndianAllSegmentsMatchJplephem) {
    const Maxima m = compare_with_jplephem("de405s_littleendian.bsp", 300);
    EXPECT_GE(m.compared, 15u * 250u);
}

TEST(SpkReference, De405BigEndianAllSegmentsMatchJplephem) {
    const Maxima m = compare_with_jplephem("de405s_bigendian.bsp", 300);
    EXPECT_GE(m.compared, 15u * 250u);
}

TEST(SpkReference, Mar022Type3AndType2MatchJplephem) {
    const Maxima m = compare_with_jplephem("mar022-1.bsp", 300);
    EXPECT_GE(m.compared, 7u * 250u);
}

TEST(SpkReference, Saturn130220Type3MatchJplephem) {
    const Maxima m = compare_with_jplephem("130220AP_SE_13043_13073.bsp", 40);
    EXPECT_GE(m.compared, 22u * 30u);
}

TEST(SpkReference, MergedFileType2And3SegmentsMatchJplephem) {
    // allspk_littleendian.bsp: 71 segments of types 1, 2, 3, 8 in frames 1, 4, 11, 13000; the
    // 68 Chebyshev ones, each in its own frame, 20 epochs apiece.
    const Maxima m = compare_with_jplephem("allspk_littleendian.bsp", 20);
    EXPECT_GE(m.compared, 65u * 2u);
}

TEST(SpkReference, BothByteOrdersGiveIdenticalStates) {
    SpkFile le(aga_test::kernel("de405s_littleendian.bsp"));
    SpkFile be(aga_test::kernel("de405s_bigendian.bsp"));
    ASSERT_EQ(le.segments().size(), be.segments().size());
    EXPECT_EQ(le.daf().byte_order(), aga::ephemeris::ByteOrder::little_endian);
    EXPECT_EQ(be.daf().byte_order(), aga::ephemeris::ByteOrder::big_endian);
    for (std::size_t i = 0; i < le.segments().size(); ++i) {
        EXPECT_EQ(le.segments()[i].target, be.segments()[i].target);
        for (double et = -9.0e7; et < 3.1e8; et += 1.37e7) {
            const auto a = le.evaluate(i, et), b = be.evaluate(i, et);
            for (int k = 0; k < 6; ++k) EXPECT_EQ(a[k], b[k]);
        }
    }
}
