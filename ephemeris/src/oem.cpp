#include "aga/ephemeris/oem.hpp"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <ctime>

#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/time_scales.hpp"

namespace aga::ephemeris {

std::string oem_creation_date_now() {
    // CCSDS 502.0-B-3 sec. 5.2 (header): CREATION_DATE is the UTC time the message was made,
    // not an epoch of its data.
    const auto now = std::chrono::system_clock::now();
    const std::time_t t = std::chrono::system_clock::to_time_t(now);
    const auto ms =
        std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
    std::tm utc{};
    gmtime_r(&t, &utc);
    // Room for any int in each field (-Wformat-truncation cannot know that tm holds a date).
    char buf[96];
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03d", utc.tm_year + 1900, utc.tm_mon + 1,
                  utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, static_cast<int>(ms));
    return buf;
}

void write_oem(std::ostream& os, const OemHeader& header, const std::vector<OemSegment>& segments) {
    if (segments.empty()) throw InvalidInputError("OEM writer: no segment to write");
    for (const auto& s : segments)
        if (s.samples.empty())
            throw InvalidInputError("OEM writer: segment '" + s.meta.object_name + "' has no samples");
    auto cal = [](double et) { return format_calendar(j2000_seconds_to_calendar(et), 6); };
    os << "CCSDS_OEM_VERS = 3.0\n";
    if (!header.comment.empty()) os << "COMMENT " << header.comment << "\n";
    os << "CREATION_DATE = "
       << (header.creation_date.empty() ? oem_creation_date_now() : header.creation_date)
       << "\nORIGINATOR = " << header.originator << "\n";
    char buf[256];
    for (const auto& seg : segments) {
        const OemMetadata& m = seg.meta;
        std::string center = m.center_name;
        for (auto& c : center) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        os << "\nMETA_START\n";
        if (!m.comment.empty()) os << "COMMENT " << m.comment << "\n";
        os << "OBJECT_NAME = " << m.object_name
           << "\nOBJECT_ID = " << (m.object_id_text.empty() ? std::to_string(m.object_id) : m.object_id_text)
           << "\nCENTER_NAME = " << center
           << "\nREF_FRAME = EME2000\nTIME_SYSTEM = TDB\nSTART_TIME = " << cal(seg.samples.front().et_tdb_s)
           << "\nSTOP_TIME = " << cal(seg.samples.back().et_tdb_s) << "\n";
        if (!m.interpolation.empty())
            os << "INTERPOLATION = " << m.interpolation
               << "\nINTERPOLATION_DEGREE = " << m.interpolation_degree << "\n";
        os << "META_STOP\n\n";
        for (const auto& s : seg.samples) {
            std::snprintf(buf, sizeof buf, "%s %.9f %.9f %.9f %.12f %.12f %.12f\n", cal(s.et_tdb_s).c_str(),
                          s.position_m.x() * 1e-3, s.position_m.y() * 1e-3, s.position_m.z() * 1e-3,
                          s.velocity_mps.x() * 1e-3, s.velocity_mps.y() * 1e-3, s.velocity_mps.z() * 1e-3);
            os << buf;
        }
    }
}

void write_oem(std::ostream& out, const std::vector<StateSample>& samples, const OemMetadata& meta) {
    OemHeader h;
    h.comment = meta.comment;
    OemMetadata m = meta;
    m.comment.clear();
    write_oem(out, h, {OemSegment{m, samples}});
}

}  // namespace aga::ephemeris
