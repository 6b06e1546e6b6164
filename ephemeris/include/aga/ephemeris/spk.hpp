#pragma once
// SPK (Spacecraft and Planet Kernel) segments on top of a DAF, after NAIF's "SPK Required
// Reading": segment descriptors (ND=2, NI=6) and the evaluation of data types 1, 2, 3, 8, 9, 12,
// 13 and 21. States come out in the segment's own frame, in km and km/s, as in the file.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "aga/ephemeris/daf.hpp"

namespace aga::ephemeris {

/// One SPK segment as its descriptor states it.
struct SpkSegmentInfo {
    int target = 0;
    int center = 0;
    int frame = 0;           ///< NAIF frame id (1 = J2000, 17 = ECLIPJ2000, ...)
    int type = 0;            ///< SPK data type
    double start_tdb_s = 0;  ///< coverage start, TDB seconds past J2000
    double stop_tdb_s = 0;   ///< coverage stop
    std::string name;        ///< segment identifier
    std::int64_t begin = 0;  ///< first DAF word address of the segment's data
    std::int64_t end = 0;    ///< last DAF word address
};

/// Is the SPK data type one this reader evaluates?
bool spk_type_supported(int type);

class SpkFile {
public:
    /// Opens the file and checks every segment's layout it can check cheaply (throws KernelFormatError).
    explicit SpkFile(const std::string& path);

    const std::string& path() const { return m_daf->path(); }
    /// File name without its directory (what a state reports as its "source").
    const std::string& file_name() const { return m_file_name; }
    const DafFile& daf() const { return *m_daf; }
    const std::vector<SpkSegmentInfo>& segments() const { return m_segments; }

    /// State of segment `index` at `et` (TDB s past J2000) in the segment frame: km, km/s.
    /// Throws CoverageError outside the segment's coverage and KernelFormatError on bad data.
    std::array<double, 6> evaluate(std::size_t index, double et) const;

private:
    struct Layout {  // per-type metadata read once at open
        double init = 0, intlen = 0, step = 0;
        std::int64_t rsize = 0, n = 0, window = 0;
    };
    std::array<double, 6> eval_chebyshev(const SpkSegmentInfo& s, const Layout& l, double et) const;
    std::array<double, 6> eval_type1(const SpkSegmentInfo& s, const Layout& l, double et) const;
    std::array<double, 6> eval_discrete(const SpkSegmentInfo& s, const Layout& l, double et) const;
    std::int64_t locate_epoch(std::int64_t epochs_addr, std::int64_t n, double et) const;
    [[noreturn]] void fail(const SpkSegmentInfo& s, const std::string& what) const;

    std::unique_ptr<DafFile> m_daf;
    std::string m_file_name;
    std::vector<SpkSegmentInfo> m_segments;
    std::vector<Layout> m_layouts;
};

/// Interpolation helpers, public so the writer's tests and other modules can reuse them.
/// Lagrange polynomial through (t[i], y[i]), value at x.
double lagrange_value(const double* t, const double* y, int n, double x);
/// Hermite polynomial matching values y and derivatives dy at t; value and derivative at x.
void hermite_value(const double* t, const double* y, const double* dy, int n, double x, double& value,
                   double& derivative);

}  // namespace aga::ephemeris
