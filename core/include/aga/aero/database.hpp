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
    AeroLookup lookup(double alpha_rad, double x_value) const;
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

}  // namespace aga::aero
