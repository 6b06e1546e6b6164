#pragma once
// Writes SPK type 13/12 (Hermite, unequal/equal steps) or 9/8 (Lagrange) segments into a
// new little-endian (LTL-IEEE) DAF file, laid out as the SPK and DAF Required Readings describe,
// so propagated trajectories can go to any SPICE user.
#include <Eigen/Dense>
#include <ostream>
#include <string>
#include <vector>

namespace aga::ephemeris {

struct StateSample {
    double et_tdb_s = 0;
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
};

struct SpkSegmentSpec {
    int target = -999;
    int center = 0;
    int frame = 1;     ///< NAIF frame id; J2000 by default
    int type = 13;     ///< 13 (Hermite), 9 (Lagrange); 12 and 8 for equally spaced samples
    int degree = 7;    ///< interpolation degree: odd 1..27 for type 13, 1..27 for type 9
    std::string name;  ///< segment identifier, up to 40 characters
    std::vector<StateSample>
        samples;  ///< strictly increasing epochs, at least (degree+1)/2 (13) or degree+1 (9)
};

/// Writes `segments` to `path` (overwriting it). Throws InvalidInputError for bad input and
/// EphemerisError on I/O failure.
void write_spk(const std::string& path, const std::vector<SpkSegmentSpec>& segments,
               const std::string& internal_name = "AGA SPK", const std::string& comments = "");

/// Writes `segments` as one SPK file's bytes to `out` (opened in binary mode), so a job can return
/// the file without a temporary one. Throws as the file version does.
void write_spk(std::ostream& out, const std::vector<SpkSegmentSpec>& segments,
               const std::string& internal_name = "AGA SPK", const std::string& comments = "");

/// A segment given as its descriptor and its data words exactly as they go into the DAF (SPK
/// units: km, km/s, TDB seconds), for any SPK type; the caller is responsible for the layout.
struct RawSpkSegment {
    int target = 0, center = 0, frame = 1, type = 0;
    double start_tdb_s = 0, stop_tdb_s = 0;
    std::string name;
    std::vector<double> data;
};

/// Writes raw segments into a new little-endian DAF/SPK file.
void write_spk_raw(const std::string& path, const std::vector<RawSpkSegment>& segments,
                   const std::string& internal_name = "AGA SPK", const std::string& comments = "");
void write_spk_raw(std::ostream& out, const std::vector<RawSpkSegment>& segments,
                   const std::string& internal_name = "AGA SPK", const std::string& comments = "");

}  // namespace aga::ephemeris
