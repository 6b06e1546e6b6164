#pragma once
// Aerodynamic databases (Section 4.3, "stored in an aerodynamic database ... a numerical
// interpolator"): C_L, C_D, C_S on a grid of angle of attack and one flow variable -- Mach for the
// continuum regime, speed ratio (Eq. 4.12) or velocity for the free-molecular regime -- at
// sideslip beta = 0, with bilinear interpolation clamped (and flagged) outside the grid.
//
// CSV format (read_database_csv / write_database_csv):
//   # aga aerodynamic database            <- comment lines start with '#'
//   # regime: continuum                   <- optional "# key: value" metadata
//   # reference_area_m2: 6.6666666666667
//   alpha_deg,mach,cl,cd,cs               <- header; the second column is mach, speed_ratio or velocity_mps
//   -10,1.5,0.01,0.2,0                    <- one row per grid point, any order, full grid required
// cs is optional (zero when absent); extra columns are ignored; column order is free.

#include <algorithm>
#include <cstddef>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "aga/aerodynamics.hpp"

namespace aga::aero {

enum class DatabaseAxis { mach, speed_ratio, velocity_mps };
const char* axis_column_name(DatabaseAxis axis);  // "mach", "speed_ratio", "velocity_mps"

struct AeroLookup {
    AeroCoefficients coefficients;
    bool clamped = false;  // alpha or the flow variable was outside the grid and held at its edge
};

// The four grid cells a bilinear look-up reads and their weights (a weight may be zero: a value
// on a node still reads its neighbour), so that a table filled on demand (LazyAeroDatabase) can
// fill exactly the cells a look-up reads before reading them.
struct AeroStencil {
    std::size_t k00 = 0, k01 = 0, k10 = 0, k11 = 0;
    double w00 = 0.0, w01 = 0.0, w10 = 0.0, w11 = 0.0;
    bool clamped = false;
};

struct AeroDatabase {
    std::string regime = "continuum";  // "continuum" or "free_molecular" (metadata only)
    DatabaseAxis axis = DatabaseAxis::mach;
    std::vector<double> alpha_rad;   // strictly ascending, at least one value
    std::vector<double> x;           // strictly ascending, at least one value
    std::vector<double> cl, cd, cs;  // row-major [i_alpha * x.size() + i_x]
    double reference_area_m2 = 0.0;  // metadata (0 when unknown)

    std::size_t index(std::size_t i_alpha, std::size_t i_x) const { return i_alpha * x.size() + i_x; }
    // Throws std::invalid_argument when the grids are not ascending or the sizes do not match.
    void check() const;
    AeroLookup lookup(double alpha_rad, double x_value) const {
        return interpolate(stencil(alpha_rad, x_value));
    }
    AeroStencil stencil(double alpha_rad, double x_value) const;
    AeroLookup interpolate(const AeroStencil& s) const;
};

// A malformed database file; `column()` names the missing or bad column when there is one.
class DatabaseFormatError : public std::runtime_error {
public:
    DatabaseFormatError(std::string column, const std::string& message)
        : std::runtime_error(message), m_column(std::move(column)) {}
    const std::string& column() const noexcept { return m_column; }

private:
    std::string m_column;
};

void write_database_csv(std::ostream& os, const AeroDatabase& db);
AeroDatabase read_database_csv(std::istream& is);

struct MaxLiftToDrag {
    double alpha_rad = 0.0;
    double lift_to_drag = 0.0;
    double cl = 0.0;
    double cd = 0.0;
};
// Maximum of C_L / C_D over alpha at the flow variable x: the best grid angle, refined by a
// parabola through it and its neighbours (bilinear L/D between nodes peaks at a node, so the
// parabola estimates where the underlying smooth curve peaks).
MaxLiftToDrag max_lift_to_drag(const AeroDatabase& db, double x_value);
// The same on any table over the ascending grid `alpha_rad`: `lookup(alpha, x)` returns its
// AeroLookup (a LazyAeroDatabase fills only the cells this reads: two columns).
template <class Lookup>
MaxLiftToDrag max_lift_to_drag(const std::vector<double>& alpha_rad, double x_value, Lookup&& lookup);

// ---- implementation of the template ----
template <class Lookup>
MaxLiftToDrag max_lift_to_drag(const std::vector<double>& alpha_rad, double x_value, Lookup&& lookup) {
    std::vector<double> ld(alpha_rad.size());
    std::size_t best = 0;
    for (std::size_t i = 0; i < alpha_rad.size(); ++i) {
        const AeroCoefficients c = lookup(alpha_rad[i], x_value).coefficients;
        ld[i] = c.cd != 0.0 ? c.cl / c.cd : 0.0;
        if (ld[i] > ld[best]) best = i;
    }
    double alpha = alpha_rad[best];
    if (best > 0 && best + 1 < ld.size()) {
        // Vertex of the parabola through the three points (non-uniform spacing allowed).
        const double x0 = alpha_rad[best - 1], x1 = alpha_rad[best], x2 = alpha_rad[best + 1];
        const double y0 = ld[best - 1], y1 = ld[best], y2 = ld[best + 1];
        const double d1 = (y1 - y0) / (x1 - x0), d2 = (y2 - y1) / (x2 - x1);
        const double curvature = (d2 - d1) / (x2 - x0);
        if (curvature < 0.0) {
            const double v = 0.5 * (x0 + x1) - d1 / (2.0 * curvature);
            alpha = std::clamp(v, x0, x2);
        }
    }
    MaxLiftToDrag out;
    const AeroCoefficients c = lookup(alpha, x_value).coefficients;
    out.alpha_rad = alpha;
    out.cl = c.cl;
    out.cd = c.cd;
    out.lift_to_drag = c.cd != 0.0 ? c.cl / c.cd : 0.0;
    // The interpolated L/D at the refined angle cannot exceed the best node's value (see header).
    if (out.lift_to_drag < ld[best]) out.lift_to_drag = ld[best];
    return out;
}

}  // namespace aga::aero
