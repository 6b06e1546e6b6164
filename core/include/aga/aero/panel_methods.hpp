#pragma once
// Local-inclination panel methods of Section 4.3.1 and the force integration of Eqs. (4.6)-(4.8).
//
// Conventions: the airspeed direction is X_A expressed in the body frame (first row of C^{A/B},
// Eq. 2.9); the local inclination theta_i of panel i satisfies sin(theta_i) = n_i . X_A, so a panel
// that faces the oncoming air has theta_i > 0. The tangential vector of Eq. (4.6) is taken with V
// the airspeed (vehicle relative to the air), so that -C_t A t in Eq. (4.7) points downstream.
// The coefficients follow aga::AeroCoefficients: C_D along -X_A, C_S along +Y_A, C_L along -Z_A.

#include <Eigen/Core>
#include <vector>

#include "aga/aero/mesh.hpp"
#include "aga/aerodynamics.hpp"

namespace aga::aero {

// C^{A/B} of Eq. (2.9): body-frame vectors to the aerodynamic frame.
Eigen::Matrix3d body_to_aerodynamic(double alpha_rad, double beta_rad);

// Pressure and shear coefficients of one panel (Eq. 4.7's C_p,i and C_t,i).
struct PanelLoad {
    double cp = 0.0;
    double ct = 0.0;
};

// Integrates Eqs. (4.7)-(4.8): `load(panel, sin_theta)` gives C_p and C_t of a panel.
template <class LoadFunction>
AeroCoefficients integrate_panels(const std::vector<Panel>& panels, double alpha_rad, double beta_rad,
                                  double reference_area_m2, LoadFunction&& load);

// Modified Newtonian (Eq. 4.9) with the Gabeaud base pressure (Eq. 4.16).
struct NewtonianSettings {
    double gamma = 1.4;
    bool base_pressure = true;  // Eq. (4.16) on the panels tagged `base` that face away from the flow
    // Not in the seed (Eq. 4.9 has no shear): an optional constant skin-friction coefficient C_f
    // applied as C_t on every non-base panel, along the local flow direction, for users who want
    // the inviscid L/D of thin bodies tempered. 0 reproduces the seed.
    double skin_friction_coefficient = 0.0;
};
// C_p,max of Eq. (4.9) (Rayleigh pitot-tube stagnation pressure); M = inf gives its limit.
double newtonian_cp_max(double mach, double gamma);
// Eq. (4.16); zero for M = inf.
double gabeaud_base_pressure(double mach, double gamma);
AeroCoefficients newtonian_coefficients(const std::vector<Panel>& panels, double alpha_rad, double beta_rad,
                                        double mach, double reference_area_m2,
                                        const NewtonianSettings& settings = {});

// Schaaf-Chambre free-molecular flow (Eqs. 4.10-4.12).
struct FreeMolecularSettings {
    double sigma_n = 1.0;                         // normal accommodation coefficient
    double sigma_t = 1.0;                         // tangential accommodation coefficient
    double wall_to_freestream_temperature = 1.0;  // T_w / T_inf
    // The seed zeroed shadowed panels (Section 4.3.1), which causes the jumps of Fig. 4.5;
    // Eqs. (4.10)-(4.11) hold for negative inclinations too (the thermal motion still reaches the
    // lee side), so by default they are applied everywhere.
    bool shadow_lee_panels = false;
};
PanelLoad schaaf_chambre_load(double sin_theta, double speed_ratio, const FreeMolecularSettings& settings);
AeroCoefficients free_molecular_coefficients(const std::vector<Panel>& panels, double alpha_rad,
                                             double beta_rad, double speed_ratio, double reference_area_m2,
                                             const FreeMolecularSettings& settings = {});
// Eq. (4.12): s = M sqrt(gamma / 2) (= V / sqrt(2 R T)).
double speed_ratio_from_mach(double mach, double gamma);

// Transition regime.
// Eq. (4.1): Kn = lambda / L.
double knudsen_number(double mean_free_path_m, double length_m);
// Eq. (4.13): F = sin^2(pi (c + log10 Kn) / 8), with c = 2 as the thesis prints it; F is held at 0
// below Kn = 10^-c and at 1 above Kn = 10^(4-c), where the sine reaches its extremes (outside that
// band the formula would oscillate). c = 3 gives the common 10^-3 < Kn < 10 band of Section 4.1.
double bridging_function(double knudsen, double log10_offset = 2.0);
// Eq. (4.14): C = C_cont + F (C_free - C_cont).
AeroCoefficients bridge(const AeroCoefficients& continuum, const AeroCoefficients& free_molecular, double f);

// ---- implementation of the template ----
template <class LoadFunction>
AeroCoefficients integrate_panels(const std::vector<Panel>& panels, double alpha_rad, double beta_rad,
                                  double reference_area_m2, LoadFunction&& load) {
    const Eigen::Matrix3d c_ab = body_to_aerodynamic(alpha_rad, beta_rad);
    const Eigen::Vector3d v_hat = c_ab.row(0).transpose();  // X_A in the body frame
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    for (const Panel& p : panels) {
        const double sin_theta = p.normal.dot(v_hat);
        const PanelLoad pl = load(p, sin_theta);
        // Eq. (4.7): pressure along -n, shear along -t with t from Eq. (4.6).
        force -= pl.cp * p.area * p.normal;
        if (pl.ct != 0.0) {
            const Eigen::Vector3d tangential = v_hat - sin_theta * p.normal;  // (n x V) x n for unit n
            const double norm = tangential.norm();
            if (norm > 1e-12) force -= pl.ct * p.area * (tangential / norm);
        }
    }
    const Eigen::Vector3d ca = c_ab * force / reference_area_m2;  // Eq. (4.8)
    return AeroCoefficients{-ca.z(), -ca.x(), ca.y()};
}

}  // namespace aga::aero
