#pragma once
// CCSDS 502.0-B-2 Orbit Ephemeris Message (OEM) in KVN: one segment of states in km and km/s,
// TDB epochs, EME2000 (J2000) axes about a centre body.
#include <ostream>
#include <string>
#include <vector>

#include "aga/ephemeris/spk_writer.hpp"

namespace aga::ephemeris {

struct OemMetadata {
    std::string comment;      ///< one COMMENT line
    std::string object_name;  ///< OBJECT_NAME
    int object_id = -999;     ///< OBJECT_ID (the NAIF id of the object)
    std::string center_name;  ///< CENTER_NAME, written in upper case
};

/// Writes `samples` (at least one, epochs in TDB seconds past J2000, J2000 axes, m and m/s) as an
/// OEM to `out`. CREATION_DATE is the first sample's epoch, so the message is reproducible.
void write_oem(std::ostream& out, const std::vector<StateSample>& samples, const OemMetadata& meta);

}  // namespace aga::ephemeris
