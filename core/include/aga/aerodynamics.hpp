#pragma once
// Vehicle aerodynamics: coefficients in the aerodynamic frame (Eq. 2.9 / 2.13) as functions of
// the attitude and the free-stream conditions. The simulator only sees this interface; constant,
// tabulated and waverider (panel-method) models implement it.

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace aga {

// Free-stream conditions at the vehicle, computed by the equations of motion from the atmosphere.
struct FlowConditions {
    double airspeed_mps = 0.0;  // |V_R|, Eq. (2.19)
    double mach = 0.0;          // airspeed / speed of sound (NaN when unknown)
    double density_kg_m3 = 0.0;
    double temperature_k = 0.0;        // NaN when the atmosphere gives none
    double mean_free_path_m = 0.0;     // Eq. (4.1) numerator, inf in vacuum
    double gas_constant_j_kg_k = 0.0;  // specific gas constant R of Eq. (3.9)
    double ratio_of_specific_heats = 1.4;
};

struct AeroCoefficients {
    double cl = 0.0;  // lift, along -Z_A
    double cd = 0.0;  // drag, along -X_A
    double cs = 0.0;  // side force, along +Y_A
};

class AerodynamicModel {
public:
    virtual ~AerodynamicModel() = default;
    // alpha, beta in radians (Eq. 2.9 sign conventions: alpha nose-up positive).
    virtual AeroCoefficients coefficients(double alpha_rad, double beta_rad,
                                          const FlowConditions& flow) const = 0;
    // The angle of attack of maximum L/D where the model knows it (used for "angle_of_attack": "max_ld").
    virtual std::optional<double> alpha_at_max_lift_to_drag_rad() const { return std::nullopt; }
    // False when coefficients() does not read its FlowConditions beyond the airspeed and density
    // (constant coefficients, a table over alpha only): the equations of motion then leave the
    // flow's Mach number, temperature and mean free path unset between the output instants.
    virtual bool reads_flow_conditions() const { return true; }
    virtual std::string name() const = 0;
};

using AerodynamicModelPtr = std::shared_ptr<const AerodynamicModel>;

// C_L, C_D (and C_S) independent of attitude and flow.
AerodynamicModelPtr make_constant_aerodynamics(double cl, double cd, double cs = 0.0);

// A table over angle of attack (rad) and, optionally, Mach: coefficient grids stored row-major
// [i_alpha * n_mach + i_mach]; with a single Mach column the table depends on alpha only.
// Bilinear interpolation, clamped at the edges.
struct AeroTable {
    std::vector<double> alpha_rad;
    std::vector<double> mach;        // may be empty (alpha only)
    std::vector<double> cl, cd, cs;  // cs may be empty
    bool operator==(const AeroTable&) const = default;
};
AerodynamicModelPtr make_table_aerodynamics(AeroTable table);
// The checks make_table_aerodynamics makes (std::invalid_argument naming the problem).
void check_aero_table(const AeroTable& table);
// The built table model's angle of maximum L/D: the best grid node of the highest Mach column.
double table_alpha_at_max_lift_to_drag_rad(const AeroTable& table);

}  // namespace aga
