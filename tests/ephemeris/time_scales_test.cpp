// UTC <-> TDB with the LSK (SPICE's DELTET model) and with ERFA; leap-second boundaries.
#include "aga/ephemeris/time_scales.hpp"

#include <erfa.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/text_kernel.hpp"
#include "test_helpers.hpp"

using namespace aga::ephemeris;

namespace {

LeapSecondModel lsk() {
    KernelPool pool;
    pool.load_file(aga_test::kernel("naif0012.tls"));
    return LeapSecondModel::from_pool(pool, "naif0012.tls");
}

}  // namespace

class TimeModels : public ::testing::TestWithParam<bool> {
protected:
    LeapSecondModel model() const { return GetParam() ? lsk() : LeapSecondModel::builtin(); }
};

TEST_P(TimeModels, J2000IsTdbZero) {
    const LeapSecondModel m = model();
    // Time RR: J2000 (TDB 0) = 2000-01-01T11:58:55.816 UTC.
    EXPECT_NEAR(parse_epoch_tdb("2000-01-01T11:58:55.816 UTC", m), 0.0, 1e-3);
    EXPECT_NEAR(parse_epoch_tdb("2000-01-01T12:00:00 TDB", m), 0.0, 1e-9);
    EXPECT_NEAR(parse_epoch_tdb("2000-01-01T12:00:00 TT", m), 0.0, 2e-3);  // |TDB-TT| < 1.7 ms
    EXPECT_NEAR(parse_epoch_tdb("2000-01-01T11:59:27.816 TAI", m), 0.0, 2e-3);
    EXPECT_NEAR(parse_epoch_tdb("2000-01-01T11:58:55.816Z", m), 0.0, 1e-3);
    EXPECT_EQ(parse_epoch_tdb("225640800", m), 225640800.0);
    EXPECT_NEAR(parse_epoch_tdb("JD 2451545.0 TDB", m), 0.0, 1e-6);
    EXPECT_NEAR(parse_epoch_tdb("JD2454156.5 TDB", m), (2454156.5 - 2451545.0) * 86400.0, 1e-5);
    EXPECT_NEAR(parse_epoch_tdb("JD 2451544.9992571296 UTC", m), 0.0, 1e-3);  // 11:58:55.816 UTC
    EXPECT_THROW(parse_epoch_tdb("JD x TDB", m), InvalidInputError);
    EXPECT_EQ(parse_epoch_tdb(" -1.5e3 ", m), -1500.0);
    const CalendarTime c = m.tdb_to_utc(0.0);
    EXPECT_EQ(c.year, 2000);
    EXPECT_EQ(c.hour, 11);
    EXPECT_EQ(c.minute, 58);
    EXPECT_NEAR(c.second, 55.816, 1e-3);
}

TEST_P(TimeModels, LeapSecondEndOf2016) {
    const LeapSecondModel m = model();
    EXPECT_EQ(m.tai_minus_utc(parse_calendar("2016-12-31T12:00:00")), 36.0);
    EXPECT_EQ(m.tai_minus_utc(parse_calendar("2016-12-31T23:59:60.5")), 36.0);
    EXPECT_EQ(m.tai_minus_utc(parse_calendar("2017-01-01T00:00:00")), 37.0);
    const double t59 = parse_epoch_tdb("2016-12-31T23:59:59 UTC", m);
    const double t60 = parse_epoch_tdb("2016-12-31T23:59:60 UTC", m);
    const double t00 = parse_epoch_tdb("2017-01-01T00:00:00 UTC", m);
    EXPECT_NEAR(t60 - t59, 1.0, 1e-6);
    EXPECT_NEAR(t00 - t59, 2.0, 1e-6);  // the minute had 61 seconds
    // Back from TDB: the instant half-way through the leap second prints as 23:59:60.5.
    const CalendarTime c = m.tdb_to_utc(t60 + 0.5);
    EXPECT_EQ(c.day, 31);
    EXPECT_EQ(c.hour, 23);
    EXPECT_EQ(c.minute, 59);
    EXPECT_NEAR(c.second, 60.5, 1e-5);
    const CalendarTime d = m.tdb_to_utc(t00 + 0.25);
    EXPECT_EQ(d.year, 2017);
    EXPECT_EQ(d.hour, 0);
    EXPECT_NEAR(d.second, 0.25, 1e-5);
    // No leap second on other days, nor past 23:59:61.
    EXPECT_THROW(parse_epoch_tdb("2016-12-30T23:59:60 UTC", m), InvalidInputError);
    EXPECT_THROW(parse_epoch_tdb("2016-12-31T23:58:60 UTC", m), InvalidInputError);
    EXPECT_THROW(parse_epoch_tdb("2016-12-31T23:59:60 TDB", m), InvalidInputError);
    // 1972-06-30 was the first leap second: 10 -> 11.
    EXPECT_EQ(m.tai_minus_utc(parse_calendar("1972-06-30")), 10.0);
    EXPECT_EQ(m.tai_minus_utc(parse_calendar("1972-07-01")), 11.0);
}

TEST_P(TimeModels, RoundTripUtcTdb) {
    const LeapSecondModel m = model();
    for (double et = -8.0e8; et < 6.0e8; et += 3.3e6 + 0.123) {
        const CalendarTime c = m.tdb_to_utc(et);
        EXPECT_NEAR(m.utc_to_tdb(c), et, 2e-6) << format_calendar(c);
    }
}

INSTANTIATE_TEST_SUITE_P(LskAndErfa, TimeModels, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "naif0012" : "erfa"; });

TEST(TimeScales, LskAndErfaAgree) {
    const LeapSecondModel a = lsk(), b = LeapSecondModel::builtin();
    double worst = 0;
    for (int year = 1973; year <= 2016; ++year)
        for (int month = 1; month <= 12; month += 3) {
            const CalendarTime c{year, month, 15, 6, 30, 12.5};
            worst = std::max(worst, std::abs(a.utc_to_tdb(c) - b.utc_to_tdb(c)));
        }
    std::printf("[time] LSK (DELTET) vs ERFA UTC->TDB, 1973-2016: max difference %.1f us\n", worst * 1e6);
    EXPECT_LT(worst, 1e-4);  // the LSK's 2-term TDB-TT model is good to ~30 us
}

// The built-in TDB - TT is remembered for recent arguments: whatever the order of the calls, and
// more distinct epochs than it keeps, every answer is the very double eraDtdb gives directly.
TEST(TimeScales, RememberedTdbIsErfasToTheBit) {
    const LeapSecondModel m = LeapSecondModel::builtin();
    const auto direct = [](double tt) {
        const double d2 = tt / 86400.0;
        return tt + eraDtdb(2451545.0, d2, d2 - std::floor(d2 + 0.5) + 0.5, 0.0, 0.0, 0.0);
    };
    std::vector<double> epochs;
    for (int k = 0; k < 40; ++k) epochs.push_back(-3.0e8 + 1.7e7 * k + 0.125 * k);
    for (int round = 0; round < 3; ++round)
        for (std::size_t i = 0; i < epochs.size(); ++i) {
            // Forward, backward and a stride: hits, misses and evictions all happen.
            const double tt = epochs[round == 0   ? i
                                     : round == 1 ? epochs.size() - 1 - i
                                                  : (7 * i) % epochs.size()];
            EXPECT_EQ(m.tt_to_tdb(tt), direct(tt)) << tt;
            EXPECT_EQ(m.tt_to_tdb(tt), direct(tt)) << tt;  // a hit
        }
}

TEST(TimeScales, CalendarParsing) {
    const CalendarTime a = parse_calendar("1972-JAN-1");
    EXPECT_EQ(a.year, 1972);
    EXPECT_EQ(a.month, 1);
    EXPECT_EQ(a.day, 1);
    EXPECT_EQ(a.hour, 0);
    const CalendarTime b = parse_calendar("2007-056T01:54:00.25");  // day of year 56 = Feb 25
    EXPECT_EQ(b.month, 2);
    EXPECT_EQ(b.day, 25);
    EXPECT_EQ(b.second, 0.25);
    EXPECT_EQ(calendar_to_j2000_seconds(parse_calendar("2000-01-01T12:00:00")), 0.0);
    EXPECT_EQ(calendar_to_j2000_seconds(parse_calendar("2000-01-02 12:00")), 86400.0);
    EXPECT_THROW(parse_calendar("2007-02-30"), InvalidInputError);
    EXPECT_THROW(parse_calendar("2007-13-01"), InvalidInputError);
    EXPECT_THROW(parse_calendar("yesterday"), InvalidInputError);
    EXPECT_THROW(parse_epoch_tdb("2007-02-25T25:00:00 UTC", LeapSecondModel::builtin()), InvalidInputError);
    EXPECT_THROW(parse_epoch_tdb("", LeapSecondModel::builtin()), InvalidInputError);
    EXPECT_EQ(format_calendar(parse_calendar("2007-02-25T01:54:00.5"), 3), "2007-02-25T01:54:00.500");
}

TEST(TimeScales, EphemerisUsesLoadedLsk) {
    Ephemeris e;
    const double erfa_value = parse_epoch_tdb("2007-02-25T01:54:00 UTC", nullptr);
    e.load(aga_test::kernel("naif0012.tls"));
    EXPECT_FALSE(e.time_model().is_builtin());
    const double lsk_value = parse_epoch_tdb("2007-02-25T01:54:00 UTC", &e);
    EXPECT_NEAR(lsk_value, erfa_value, 1e-4);
    EXPECT_NEAR(lsk_value, 225640440.0 + 65.184, 2e-3);  // 2007: TAI-UTC = 33 s
}
