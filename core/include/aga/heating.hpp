#pragma once
// Stagnation-point heating of Section 4.5 and the mechanical load of Eq. (2.26).

#include <vector>

#include "aga/body.hpp"

namespace aga {

// Prandtl number assumed constant in Eq. (4.18), as Sutton and Graves (1971) do for hot gases.
inline constexpr double sutton_graves_prandtl = 0.71;

// Eq. (4.18)-(4.19): the Sutton-Graves heat-transfer coefficient K (kg/s m^-3/2 atm^-1/2) from
// a composition given in mole fractions (converted to the mass fractions the equation uses).
// Species without Table 4.2 data are left out and the rest renormalised.
double sutton_graves_k(const std::vector<CompositionEntry>& composition,
                       double prandtl = sutton_graves_prandtl);

// Eq. (4.20): k_c = (1/4) sqrt(2) 101325^-1/2 K, so that q_c = k_c sqrt(rho / R_N) V^3 in W/m^2.
double convective_coefficient_from_k(double k);

// Eq. (4.20): cold-wall convective heat flux, W/m^2.
double convective_heat_flux(double k_c, double density, double nose_radius, double speed);

// Radiative heat flux, W/m^2: Eq. (4.21) with Table 4.3 for Earth and Mars, Eqs. (4.22)-(4.23)
// for Venus, Eq. (4.24) for Jupiter (and the other giant planets).
double radiative_heat_flux(RadiativeModel model, double density, double nose_radius, double speed,
                           bool extrapolate_table = false);

// radiative_heat_flux at one nose radius, with the factor of the radius (a power of it in
// Eqs. 4.21 Mars, 4.23, 4.24) computed once: bit for bit radiative_heat_flux (the same products
// in the same order), a pow call fewer an evaluation. Earth's exponent depends on the flow, so
// that model is computed in full.
class RadiativeHeatFlux {
public:
    RadiativeHeatFlux(RadiativeModel model, double nose_radius, bool extrapolate_table);
    double operator()(double density, double speed) const;

private:
    RadiativeModel m_model;
    double m_rn;
    bool m_extrapolate;
    double m_factor = 0.0;  // the constant times the radius's power (Venus: the power alone)
};

// The Table 4.3 velocity functions f_E(V), f_M(V): linear between the tabulated points, zero below
// the first (radiative heating is negligible there, Tauber and Sutton 1991) and held at the last
// value above the table (the seed's), or with extrapolate_table the last interval's slope
// continued (linear extrapolation; no data support either above 9 km/s at Mars, 16 km/s at Earth).
double tauber_sutton_f(RadiativeModel model, double speed, bool extrapolate_table = false);

// Last speed of the Table 4.3 function of a model (m/s); infinity for the closed-form correlations.
double tauber_sutton_table_max_speed(RadiativeModel model);

// The convective coefficient of the standard Sutton-Graves form (Sutton and Graves 1971, NASA TR
// R-376, with the Newtonian stagnation pressure p_s = rho V^2): sqrt(2) times Eq. (4.20)'s, which
// takes p_s = rho V^2 / 2. For air (K = 0.1106) it gives 1.74e-4, the textbook value.
double standard_convective_coefficient_from_k(double k);

// Eq. (2.26): n_G = sqrt(L^2 + D^2) / g0, with L, D accelerations (m/s^2).
double g_load(double lift_acc, double drag_acc);

}  // namespace aga
