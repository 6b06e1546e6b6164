#pragma once
// Time scales: calendar parsing, UTC <-> TDB after NAIF's "Time Required Reading" (the LSK's
// DELTET model) and the same through ERFA for the built-in fallback.
#include <string>
#include <utility>
#include <vector>

namespace aga::ephemeris {

class KernelPool;

struct CalendarTime {
    int year = 2000, month = 1, day = 1, hour = 12, minute = 0;
    double second = 0.0;  ///< may reach 60.x inside a UTC leap second
};

enum class TimeScale { utc, tdb, tt, tai };

/// Parses "2007-02-25T01:54:00", "2007-02-25 01:54:00.5", "1972-JAN-1", "2007-056T01:54" (day of
/// year), with an optional trailing 'Z'. Throws InvalidInputError.
CalendarTime parse_calendar(const std::string& text);
/// Seconds past 2000-01-01T12:00:00 of the calendar, counting every day as 86400 s (SPICE's
/// "formal" calendar seconds; @dates in text kernels use it).
double calendar_to_j2000_seconds(const CalendarTime& c);
/// Inverse of calendar_to_j2000_seconds (no leap seconds).
CalendarTime j2000_seconds_to_calendar(double seconds);
/// "YYYY-MM-DDTHH:MM:SS.sss" with `decimals` fraction digits.
std::string format_calendar(const CalendarTime& c, int decimals = 3);

/// The LSK's time model (Time RR, "The Leapseconds Kernel"; DELTET):
///   TAI = UTC + DELTA_AT,  TT = TAI + DELTA_T_A,  TDB = TT + K sin(E),
///   E = M + EB sin(M),  M = M0 + M1 * TT.
class LeapSecondModel {
public:
    /// From a pool holding DELTET/* (throws KernelFormatError if incomplete).
    static LeapSecondModel from_pool(const KernelPool& pool, const std::string& origin);
    /// The built-in model: ERFA's leap-second table (eraDat) and eraDtdb.
    static LeapSecondModel builtin();

    bool is_builtin() const { return m_builtin; }
    const std::string& source() const { return m_source; }

    double tai_minus_utc(const CalendarTime& utc) const;
    double utc_to_tdb(const CalendarTime& utc) const;
    CalendarTime tdb_to_utc(double tdb) const;
    double tt_to_tdb(double tt) const;
    double tdb_to_tt(double tdb) const;
    /// Epoch in `scale` given as a calendar -> TDB seconds past J2000.
    double to_tdb(const CalendarTime& c, TimeScale scale) const;

private:
    bool m_builtin = true;
    std::string m_source = "builtin";
    double m_delta_t_a = 32.184, m_k = 1.657e-3, m_eb = 1.671e-2, m_m0 = 6.239996, m_m1 = 1.99096871e-7;
    std::vector<std::pair<double, double>> m_delta_at;  // (formal UTC seconds of the day it starts, TAI-UTC)
};

/// Parses an epoch (docs/api.md, "Conventions"): "2007-02-25T01:54:00 UTC", "... TDB", "... TT", "... TAI",
/// an ISO string ending in Z (UTC), "JD 2454156.5 TDB" (a Julian date), or a bare number (TDB seconds past
/// J2000). Without a scale SPICE's default, UTC, applies. Throws InvalidInputError.
double parse_epoch_tdb(const std::string& text, const LeapSecondModel& model);

}  // namespace aga::ephemeris
