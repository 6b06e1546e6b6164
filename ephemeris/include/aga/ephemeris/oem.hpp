#pragma once
// CCSDS 502.0-B-3 Orbit Data Messages: the Orbit Ephemeris Message (OEM) in KVN. A header
// (CCSDS_OEM_VERS = 3.0, CREATION_DATE in UTC when the message is made, ORIGINATOR), then one or
// more segments, each a metadata block (OBJECT_NAME, OBJECT_ID, CENTER_NAME, REF_FRAME,
// TIME_SYSTEM, START_TIME, STOP_TIME, INTERPOLATION, INTERPOLATION_DEGREE) and its states in km
// and km/s at TDB epochs, EME2000 (J2000) axes about the centre body.
#include <ostream>
#include <string>
#include <vector>

#include "aga/ephemeris/spk_writer.hpp"

namespace aga::ephemeris {

struct OemMetadata {
    std::string comment;                    ///< the segment's COMMENT line (empty: none)
    std::string object_name;                ///< OBJECT_NAME
    int object_id = -999;                   ///< OBJECT_ID when object_id_text is empty (a NAIF id)
    std::string center_name;                ///< CENTER_NAME, written in upper case
    std::string object_id_text;             ///< OBJECT_ID as given (e.g. an international designator)
    std::string interpolation = "HERMITE";  ///< INTERPOLATION (empty: the key is left out)
    int interpolation_degree = 7;           ///< INTERPOLATION_DEGREE (with INTERPOLATION)
};

struct OemSegment {
    OemMetadata meta;
    std::vector<StateSample> samples;  ///< at least one, epochs increasing
};

struct OemHeader {
    std::string comment;  ///< header COMMENT line (empty: none)
    std::string originator = "aga";
    std::string creation_date;  ///< CREATION_DATE (UTC); empty: now (oem_creation_date_now())
};

/// The current UTC time as CCSDS writes it: YYYY-MM-DDThh:mm:ss.sss.
std::string oem_creation_date_now();

/// Writes the message. Throws InvalidInputError for no segment or a segment without samples.
void write_oem(std::ostream& out, const OemHeader& header, const std::vector<OemSegment>& segments);

/// One segment; the header's COMMENT is meta.comment, CREATION_DATE now.
void write_oem(std::ostream& out, const std::vector<StateSample>& samples, const OemMetadata& meta);

}  // namespace aga::ephemeris
