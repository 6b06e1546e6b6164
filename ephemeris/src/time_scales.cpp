#include "aga/ephemeris/time_scales.hpp"

#include <erfa.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/text_kernel.hpp"

namespace aga::ephemeris {

namespace {

// Days from 1970-01-01 of a proleptic Gregorian date (era arithmetic, exact for any year).
long long days_from_civil(long long y, int m, int d) {
    y -= m <= 2;
    const long long era = (y >= 0 ? y : y - 399) / 400;
    const long long yoe = y - era * 400;
    const long long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    const long long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

void civil_from_days(long long z, int& y, int& m, int& d) {
    z += 719468;
    const long long era = (z >= 0 ? z : z - 146096) / 146097;
    const long long doe = z - era * 146097;
    const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    long long yy = yoe + era * 400;
    const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    const long long mp = (5 * doy + 2) / 153;
    d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
    m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
    y = static_cast<int>(yy + (m <= 2));
}

const long long j2000_day = days_from_civil(2000, 1, 1);

bool is_leap_year(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }
int days_in_month(int y, int m) {
    static const int dm[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    return m == 2 && is_leap_year(y) ? 29 : dm[m - 1];
}

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

int parse_int(const std::string& s, const std::string& whole) {
    int v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || p != s.data() + s.size())
        throw InvalidInputError("bad calendar date '" + whole + "': '" + s + "' is not an integer");
    return v;
}

double formal_day_start(const CalendarTime& c) {
    return static_cast<double>(days_from_civil(c.year, c.month, c.day) - j2000_day) * 86400.0 - 43200.0;
}

// TDB - TT from eraDtdb, remembered for the last few arguments. eraDtdb sums the ~790 periodic
// terms of Fairhead and Bretagnon's series (SOFA's iauDtdb), about 80,000 instructions a call,
// and jobs ask for the same few epochs over and over: every case of a 1,000-case sweep of a
// patch job reads its base's arrival epoch again, which was a quarter of checking the sweep. A
// hit returns the very double eraDtdb gave, so nothing downstream changes.
class DtdbMemo {
public:
    double operator()(double tt) {
        {
            const std::lock_guard<std::mutex> lock(m_mutex);
            for (std::size_t i = 0; i < m_used; ++i)
                if (m_entries[i].tt == tt) return m_entries[i].dtdb;
        }
        // At the geocentre, with UT1 taken as TT: eraDtdb wants TDB, but TT stands in for it to
        // well under a nanosecond.
        const double d2 = tt / 86400.0;
        const double ut = d2 - std::floor(d2 + 0.5) + 0.5;  // fraction of day from midnight
        const double dtdb = eraDtdb(2451545.0, d2, ut, 0.0, 0.0, 0.0);
        const std::lock_guard<std::mutex> lock(m_mutex);
        m_entries[m_next] = {tt, dtdb};
        m_next = (m_next + 1) % m_entries.size();
        m_used = std::min(m_used + 1, m_entries.size());
        return dtdb;
    }

private:
    struct Entry {
        double tt, dtdb;
    };
    std::mutex m_mutex;
    std::array<Entry, 16> m_entries{};
    std::size_t m_used = 0, m_next = 0;
};

DtdbMemo& dtdb_memo() {
    static DtdbMemo memo;
    return memo;
}

}  // namespace

CalendarTime parse_calendar(const std::string& text) {
    std::string s = upper(text);
    s.erase(0, s.find_first_not_of(" \t"));
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
    if (!s.empty() && s.back() == 'Z') s.pop_back();
    if (s.empty()) throw InvalidInputError("empty calendar date");
    // Split date and time at 'T', '/' (SPICE style) or the first blank after the date.
    std::size_t sep = s.find_first_of("T /", 1);
    std::string date = s.substr(0, sep), time = sep == std::string::npos ? "" : s.substr(sep + 1);
    time.erase(0, time.find_first_not_of(' '));
    CalendarTime c;
    c.hour = 0;
    std::vector<std::string> parts;
    {
        std::size_t start = 0;
        for (;;) {
            std::size_t dash = date.find('-', start == 0 ? 1 : start);  // allow a leading minus year
            parts.push_back(date.substr(start, dash - start));
            if (dash == std::string::npos) break;
            start = dash + 1;
        }
    }
    static const char* months[] = {"JAN", "FEB", "MAR", "APR", "MAY", "JUN",
                                   "JUL", "AUG", "SEP", "OCT", "NOV", "DEC"};
    if (parts.size() == 3) {
        int mon = 0;
        for (int i = 0; i < 12; ++i)
            if (parts[1].rfind(months[i], 0) == 0 && parts[1].size() >= 3) mon = i + 1;
        // YYYY-MON-DD, or DD-MON-YYYY when the last field is the year
        const bool day_first = mon && parts[2].size() == 4 && parts[0].size() <= 2;
        c.year = parse_int(parts[day_first ? 2 : 0], text);
        c.month = mon ? mon : parse_int(parts[1], text);
        c.day = parse_int(parts[day_first ? 0 : 2], text);
    } else if (parts.size() == 2) {  // ISO ordinal date YYYY-DDD
        c.year = parse_int(parts[0], text);
        int doy = parse_int(parts[1], text);
        if (doy < 1 || doy > (is_leap_year(c.year) ? 366 : 365))
            throw InvalidInputError("bad calendar date '" + text + "': day of year out of range");
        long long z = days_from_civil(c.year, 1, 1) + doy - 1;
        civil_from_days(z, c.year, c.month, c.day);
    } else {
        throw InvalidInputError("bad calendar date '" + text + "': expected YYYY-MM-DD[THH:MM:SS]");
    }
    if (c.month < 1 || c.month > 12)
        throw InvalidInputError("bad calendar date '" + text + "': month out of range");
    if (c.day < 1 || c.day > days_in_month(c.year, c.month))
        throw InvalidInputError("bad calendar date '" + text + "': day out of range");
    if (!time.empty()) {
        std::vector<std::string> tp;
        std::size_t start = 0;
        for (;;) {
            std::size_t colon = time.find(':', start);
            tp.push_back(time.substr(start, colon - start));
            if (colon == std::string::npos) break;
            start = colon + 1;
        }
        if (tp.size() < 2 || tp.size() > 3) throw InvalidInputError("bad time of day in '" + text + "'");
        c.hour = parse_int(tp[0], text);
        c.minute = parse_int(tp[1], text);
        if (tp.size() == 3) {
            char* end = nullptr;
            c.second = std::strtod(tp[2].c_str(), &end);
            if (tp[2].empty() || *end != '\0') throw InvalidInputError("bad seconds in '" + text + "'");
        }
        if (c.hour < 0 || c.hour > 23 || c.minute < 0 || c.minute > 59 || !(c.second >= 0.0) ||
            !(c.second < 61.0))
            throw InvalidInputError("time of day out of range in '" + text + "'");
    }
    return c;
}

double calendar_to_j2000_seconds(const CalendarTime& c) {
    return formal_day_start(c) + c.hour * 3600.0 + c.minute * 60.0 + c.second;
}

CalendarTime j2000_seconds_to_calendar(double seconds) {
    if (!std::isfinite(seconds) || std::abs(seconds) > 3.0e13)  // ~ +-950000 years
        throw InvalidInputError("epoch " + std::to_string(seconds) +
                                " s past J2000 is outside the calendar range");
    const double from_midnight = seconds + 43200.0;
    const double day = std::floor(from_midnight / 86400.0);
    double sod = from_midnight - day * 86400.0;
    CalendarTime c;
    civil_from_days(static_cast<long long>(day) + j2000_day, c.year, c.month, c.day);
    c.hour = static_cast<int>(sod / 3600.0);
    sod -= c.hour * 3600.0;
    c.minute = static_cast<int>(sod / 60.0);
    c.second = sod - c.minute * 60.0;
    return c;
}

std::string format_calendar(const CalendarTime& c, int decimals) {
    char buf[64];
    const double scale = std::pow(10.0, decimals);
    double sec = std::floor(c.second * scale + 0.5) / scale;
    CalendarTime t = c;
    if (sec >= 60.0 && c.second < 60.0) {  // rounding carried into the next minute
        t = j2000_seconds_to_calendar(calendar_to_j2000_seconds(c) + (sec - c.second));
        sec = std::floor(t.second * scale + 0.5) / scale;
    }
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%0*.*f", t.year, t.month, t.day, t.hour,
                  t.minute, decimals > 0 ? decimals + 3 : 2, decimals, sec);
    return buf;
}

LeapSecondModel LeapSecondModel::from_pool(const KernelPool& pool, const std::string& origin) {
    LeapSecondModel m;
    m.m_builtin = false;
    m.m_source = origin;
    auto need = [&](const char* name) {
        auto v = pool.number(name);
        if (!v) throw KernelFormatError("leapseconds kernel '" + origin + "': missing " + name);
        return *v;
    };
    m.m_delta_t_a = need("DELTET/DELTA_T_A");
    m.m_k = need("DELTET/K");
    m.m_eb = need("DELTET/EB");
    const auto mm = pool.numbers("DELTET/M");
    if (mm.size() != 2)
        throw KernelFormatError("leapseconds kernel '" + origin + "': DELTET/M needs 2 values");
    m.m_m0 = mm[0];
    m.m_m1 = mm[1];
    const auto at = pool.numbers("DELTET/DELTA_AT");
    if (at.size() < 2 || at.size() % 2 != 0)
        throw KernelFormatError("leapseconds kernel '" + origin +
                                "': DELTET/DELTA_AT needs (value, @date) pairs");
    for (std::size_t i = 0; i < at.size(); i += 2) {
        if (!m.m_delta_at.empty() && at[i + 1] <= m.m_delta_at.back().first)
            throw KernelFormatError("leapseconds kernel '" + origin +
                                    "': DELTET/DELTA_AT dates not increasing");
        m.m_delta_at.emplace_back(at[i + 1], at[i]);
    }
    return m;
}

LeapSecondModel LeapSecondModel::builtin() { return LeapSecondModel{}; }

double LeapSecondModel::tai_minus_utc(const CalendarTime& utc) const {
    if (m_builtin) {
        double dat = 0.0;
        const double fd = (utc.hour * 3600.0 + utc.minute * 60.0 + utc.second) / 86400.0;
        if (eraDat(utc.year, utc.month, utc.day, std::min(fd, 0.999999999), &dat) < 0)
            throw InvalidInputError("date " + format_calendar(utc) + " rejected by ERFA eraDat");
        return dat;
    }
    // The value in force is the one of the last entry whose date is not after the UTC day
    // (looked up by the day, so 23:59:60 still uses the old count).
    const double day = formal_day_start(utc);
    double value = m_delta_at.front().second;
    for (const auto& [date, v] : m_delta_at)
        if (date <= day + 1e-6) value = v;
    return value;
}

double LeapSecondModel::tt_to_tdb(double tt) const {
    if (m_builtin) {
        return tt + dtdb_memo()(tt);
    }
    const double mean = m_m0 + m_m1 * tt;
    const double e = mean + m_eb * std::sin(mean);
    return tt + m_k * std::sin(e);
}

double LeapSecondModel::tdb_to_tt(double tdb) const {
    double tt = tdb;
    for (int i = 0; i < 5; ++i) tt = tdb - (tt_to_tdb(tt) - tt);  // fixed point, |d/dt| ~ 1e-8
    return tt;
}

double LeapSecondModel::utc_to_tdb(const CalendarTime& utc) const {
    if (m_builtin) {
        // SOFA/ERFA chain: calendar -> UTC quasi-JD -> TAI -> TT, then TDB - TT from eraDtdb.
        double u1 = 0, u2 = 0, a1 = 0, a2 = 0, t1 = 0, t2 = 0;
        if (eraDtf2d("UTC", utc.year, utc.month, utc.day, utc.hour, utc.minute, utc.second, &u1, &u2) < 0 ||
            eraUtctai(u1, u2, &a1, &a2) < 0 || eraTaitt(a1, a2, &t1, &t2) != 0)
            throw InvalidInputError("UTC " + format_calendar(utc) + " rejected by ERFA");
        return tt_to_tdb(((t1 - 2451545.0) + t2) * 86400.0);
    }
    const double tai = calendar_to_j2000_seconds(utc) + tai_minus_utc(utc);
    return tt_to_tdb(tai + m_delta_t_a);
}

CalendarTime LeapSecondModel::tdb_to_utc(double tdb) const {
    const double tai = tdb_to_tt(tdb) - m_delta_t_a;
    if (m_builtin) {
        double u1 = 0, u2 = 0;
        int y = 0, mo = 0, d = 0, hmsf[4] = {0, 0, 0, 0};
        if (eraTaiutc(2451545.0, tai / 86400.0, &u1, &u2) < 0 ||
            eraD2dtf("UTC", 6, u1, u2, &y, &mo, &d, hmsf) < 0)
            throw InvalidInputError("TDB " + std::to_string(tdb) + " s outside ERFA's UTC range");
        return CalendarTime{y, mo, d, hmsf[0], hmsf[1], hmsf[2] + hmsf[3] * 1e-6};
    }
    // In TAI the entry i of DELTA_AT starts at date_i + value_i. Take the last entry started;
    // an instant in [date_{i+1} + value_i, date_{i+1} + value_{i+1}) is the leap second that
    // ends the day before date_{i+1}, written 23:59:60.x.
    std::size_t i = 0;
    for (std::size_t k = 0; k < m_delta_at.size(); ++k)
        if (m_delta_at[k].first + m_delta_at[k].second <= tai) i = k;
    const double value = m_delta_at[i].second;
    const double utc_formal = tai - value;
    if (i + 1 < m_delta_at.size() && utc_formal >= m_delta_at[i + 1].first) {
        CalendarTime c = j2000_seconds_to_calendar(m_delta_at[i + 1].first - 1.0);
        c.second = 59.0 + (utc_formal - m_delta_at[i + 1].first) + 1.0;
        return c;
    }
    return j2000_seconds_to_calendar(utc_formal);
}

double LeapSecondModel::to_tdb(const CalendarTime& c, TimeScale scale) const {
    const double formal = calendar_to_j2000_seconds(c);
    switch (scale) {
        case TimeScale::utc:
            return utc_to_tdb(c);
        case TimeScale::tdb:
            return formal;
        case TimeScale::tt:
            return tt_to_tdb(formal);
        case TimeScale::tai:
            return tt_to_tdb(formal + m_delta_t_a);
    }
    return formal;
}

double parse_epoch_tdb(const std::string& text, const LeapSecondModel& model) {
    std::string s = text;
    s.erase(0, s.find_first_not_of(" \t"));
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
    if (s.empty()) throw InvalidInputError("empty epoch");
    {  // a bare number: TDB seconds past J2000
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (end != s.c_str() && *end == '\0') {
            if (!std::isfinite(v)) throw InvalidInputError("epoch '" + text + "' is not finite");
            return v;
        }
    }
    TimeScale scale = TimeScale::utc;
    const std::string u = upper(s);
    struct Suffix {
        const char* name;
        TimeScale scale;
    };
    static const Suffix suffixes[] = {{" UTC", TimeScale::utc}, {" TDB", TimeScale::tdb},
                                      {" TT", TimeScale::tt},   {" TDT", TimeScale::tt},
                                      {" TAI", TimeScale::tai}, {" ET", TimeScale::tdb}};
    for (const Suffix& x : suffixes) {
        const std::string suf = x.name;
        if (u.size() > suf.size() && u.compare(u.size() - suf.size(), suf.size(), suf) == 0) {
            scale = x.scale;
            s = s.substr(0, s.size() - suf.size());
            break;
        }
    }
    CalendarTime c;
    try {
        // "JD 2451545.0 [scale]": a Julian date in the given scale (Time RR: "JD" prefix).
        const std::string us = upper(s);
        if (us.rfind("JD", 0) == 0) {
            const std::string num = s.substr(2);
            char* end = nullptr;
            const double jd = std::strtod(num.c_str(), &end);
            std::string rest = end ? std::string(end) : std::string();
            rest.erase(0, rest.find_first_not_of(" \t"));
            if (end == num.c_str() || !rest.empty() || !std::isfinite(jd))
                throw InvalidInputError("bad Julian date '" + s + "'");
            c = j2000_seconds_to_calendar((jd - 2451545.0) * 86400.0);
        } else {
            c = parse_calendar(s);
        }
    } catch (const InvalidInputError& e) {
        throw InvalidInputError(
            "bad epoch '" + text + "': " + e.what() +
            " (expected e.g. \"2007-02-25T01:54:00 UTC\", \"... TDB\" or seconds past J2000 TDB)");
    }
    if (c.second >= 60.0 && scale == TimeScale::utc) {
        // 23:59:60 exists only on a day that ends with a leap second.
        const CalendarTime next_day = j2000_seconds_to_calendar(formal_day_start(c) + 86400.0);
        const double leap = model.tai_minus_utc(next_day) -
                            model.tai_minus_utc(CalendarTime{c.year, c.month, c.day, 0, 0, 0.0});
        if (c.hour != 23 || c.minute != 59 || !(c.second < 60.0 + leap))
            throw InvalidInputError("epoch '" + text + "': no leap second at that time (UTC day " +
                                    format_calendar(c, 0).substr(0, 10) + " has 86400 s)");
    } else if (c.second >= 60.0) {
        throw InvalidInputError("epoch '" + text + "': seconds must be below 60 outside UTC");
    }
    return model.to_tdb(c, scale);
}

}  // namespace aga::ephemeris
