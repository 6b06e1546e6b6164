#include "aga/ephemeris/oem.hpp"

#include <cctype>
#include <cstdio>

#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/time_scales.hpp"

namespace aga::ephemeris {

void write_oem(std::ostream& os, const std::vector<StateSample>& samples, const OemMetadata& meta) {
    if (samples.empty()) throw InvalidInputError("OEM writer: no samples to write");
    auto cal = [](double et) { return format_calendar(j2000_seconds_to_calendar(et), 6); };
    std::string center = meta.center_name;
    for (auto& c : center) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    os << "CCSDS_OEM_VERS = 2.0\nCOMMENT " << meta.comment
       << "\nCREATION_DATE = " << cal(samples.front().et_tdb_s)
       << "\nORIGINATOR = aga\n\nMETA_START\nOBJECT_NAME = " << meta.object_name
       << "\nOBJECT_ID = " << meta.object_id << "\nCENTER_NAME = " << center
       << "\nREF_FRAME = EME2000\nTIME_SYSTEM = TDB\nSTART_TIME = " << cal(samples.front().et_tdb_s)
       << "\nSTOP_TIME = " << cal(samples.back().et_tdb_s) << "\nMETA_STOP\n\n";
    char buf[256];
    for (const auto& s : samples) {
        std::snprintf(buf, sizeof buf, "%s %.9f %.9f %.9f %.12f %.12f %.12f\n", cal(s.et_tdb_s).c_str(),
                      s.position_m.x() * 1e-3, s.position_m.y() * 1e-3, s.position_m.z() * 1e-3,
                      s.velocity_mps.x() * 1e-3, s.velocity_mps.y() * 1e-3, s.velocity_mps.z() * 1e-3);
        os << buf;
    }
}

}  // namespace aga::ephemeris
