// Heating and g-load against hand calculations of Eqs. (2.26), (4.18)-(4.24).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "aga/body.hpp"
#include "aga/heating.hpp"

using namespace aga;

TEST(Heating, SuttonGravesKForPureCO2ByHand) {
    // Eq. (4.19): gamma = 1 / (sigma^2 (eps/k)^0.15) with Table 4.2 CO2: sigma 3.941, eps/k 195.2, M 44.01.
    const double gamma = 1.0 / (3.941 * 3.941 * std::pow(195.2, 0.15));
    // Eq. (4.18) with c = 1: K = 0.0885 Pr^-0.6 (1 / (M gamma))^-1/2.
    const double k = 0.0885 / std::pow(0.71, 0.6) * std::sqrt(44.01 * gamma);
    EXPECT_NEAR(sutton_graves_k({{"CO2", 1.0}}), k, 1e-15);
    EXPECT_NEAR(k, 0.1232, 5e-4);  // by hand: 0.10869 * sqrt(44.01 / 34.258)
}

TEST(Heating, SuttonGravesKMixesByMassFraction) {
    // 50/50 by mole N2/He: mass fractions 28.02/32.023 and 4.003/32.023.
    const double cn = 28.02 / 32.023, che = 4.003 / 32.023;
    const double gn = 1.0 / (3.798 * 3.798 * std::pow(71.4, 0.15));
    const double ghe = 1.0 / (2.551 * 2.551 * std::pow(10.22, 0.15));
    const double sum = cn / (28.02 * gn) + che / (4.003 * ghe);
    EXPECT_NEAR(sutton_graves_k({{"N2", 0.5}, {"He", 0.5}}), 0.0885 / std::pow(0.71, 0.6) / std::sqrt(sum),
                1e-15);
    // Unknown species (no Table 4.2 data) are left out.
    EXPECT_NEAR(sutton_graves_k({{"N2", 0.5}, {"He", 0.5}, {"CH4", 0.1}}),
                sutton_graves_k({{"N2", 0.5}, {"He", 0.5}}), 1e-15);
}

TEST(Heating, ConvectiveHeatFluxEq4_20) {
    const double k = 0.11;
    const double kc = convective_coefficient_from_k(k);
    EXPECT_NEAR(kc, 0.25 * std::sqrt(2.0) / std::sqrt(101325.0) * 0.11, 1e-18);
    // q = k_c sqrt(rho / R_N) V^3: rho 1e-4, R_N 1, V 7000 -> k_c * 0.01 * 3.43e11.
    EXPECT_NEAR(convective_heat_flux(kc, 1e-4, 1.0, 7000.0), kc * 0.01 * 3.43e11, 1e-6);
    EXPECT_NEAR(convective_heat_flux(kc, 1e-4, 4.0, 7000.0), kc * 0.005 * 3.43e11, 1e-6);
    EXPECT_EQ(convective_heat_flux(kc, 0.0, 1.0, 7000.0), 0.0);
}

TEST(Heating, TauberSuttonMarsAtTableNodesAndBetween) {
    // Eq. (4.21), Mars: C = 2.35e8 W/m^2, a = 0.526, b = 1.19; Table 4.3 f_M(7000) = 8.1.
    const double rho = 2e-4, rn = 1.5;
    EXPECT_NEAR(radiative_heat_flux(RadiativeModel::mars, rho, rn, 7000.0),
                2.35e8 * std::pow(1.5, 0.526) * std::pow(2e-4, 1.19) * 8.1, 1e-6);
    EXPECT_NEAR(tauber_sutton_f(RadiativeModel::mars, 7100.0), 0.5 * (8.1 + 10.2), 1e-12);
    EXPECT_EQ(tauber_sutton_f(RadiativeModel::mars, 5999.0), 0.0);
    EXPECT_EQ(tauber_sutton_f(RadiativeModel::mars, 9500.0), 32.8);
}

TEST(Heating, TauberSuttonEarthWithTheCapOnA) {
    const double rho = 1e-4, v = 11000.0;
    double a = 1.072e6 * std::pow(v, -1.88) * std::pow(rho, -0.325);
    a = std::min(a, 0.6);
    EXPECT_NEAR(radiative_heat_flux(RadiativeModel::earth, rho, 1.0, v),
                4.736e8 * std::pow(rho, 1.22) * 151.0, 1e-6);
    EXPECT_NEAR(radiative_heat_flux(RadiativeModel::earth, rho, 1.5, v),
                4.736e8 * std::pow(1.5, a) * std::pow(rho, 1.22) * 151.0, 1e-6);
}

TEST(Heating, VenusBranchesMeetAt10028) {
    const double rho = 3e-4, rn = 1.0;
    const double below = radiative_heat_flux(RadiativeModel::venus, rho, rn, 10027.999);
    const double above = radiative_heat_flux(RadiativeModel::venus, rho, rn, 10028.0);
    EXPECT_NEAR(below, 9.497e-63 * std::pow(10027.999, 18.0) * std::pow(rho, 1.2), 1e-9 * below);
    EXPECT_NEAR(above, 2.195e-22 * std::pow(10028.0, 7.9) * std::pow(rho, 1.2), 1e-9 * above);
    // The two published fits meet within 12 % at the seam; with the exponent as printed in the
    // seed (2.195e+22) they would differ by 44 orders of magnitude.
    EXPECT_LT(std::abs(std::log10(below / above)), 0.1);
}

TEST(Heating, JupiterEq4_24) {
    const double rho = 1e-4, v = 60000.0, rn = 1.0;
    EXPECT_NEAR(radiative_heat_flux(RadiativeModel::jupiter, rho, rn, v),
                9.7632379e-40 * std::pow(2.0, -0.17905) * std::pow(rho, 1.763827469) * std::pow(v, 10.993852),
                1e-9 * radiative_heat_flux(RadiativeModel::jupiter, rho, rn, v));
}

TEST(Heating, GLoadEq2_26) {
    EXPECT_NEAR(g_load(3.0, 4.0), 5.0 / 9.81, 1e-15);
    EXPECT_EQ(g_load(0.0, 0.0), 0.0);
}

// heating.convention "standard": Sutton and Graves (1971) with the Newtonian stagnation pressure
// p_s = rho V^2, q = K sqrt(p_s / (101325 R_N)) V^2 / 2, i.e. k_c = K / (2 sqrt(101325)); the seed's
// Eq. (4.20) takes p_s = rho V^2 / 2 and is sqrt(2) lower. For air's K = 0.1106 the standard form
// gives the textbook 1.74e-4 (SI).
TEST(Heating, StandardSuttonGravesIsSqrt2AboveTheSeeds) {
    EXPECT_NEAR(standard_convective_coefficient_from_k(0.1106), 0.1106 / (2.0 * std::sqrt(101325.0)), 1e-18);
    EXPECT_NEAR(standard_convective_coefficient_from_k(0.1106), 1.7373e-4, 1e-8);
    EXPECT_NEAR(standard_convective_coefficient_from_k(0.1232) / convective_coefficient_from_k(0.1232),
                std::sqrt(2.0), 1e-14);
}

// Table 4.3 beyond its last speed: held (the seed's) or the last interval's slope continued.
// Mars: (8800, 28.9), (9000, 32.8): slope 0.0195 per m/s, so f_M(10300) = 32.8 + 1300 * 0.0195 = 58.15.
TEST(Heating, MarsRadiativeTableHeldOrExtrapolated) {
    EXPECT_DOUBLE_EQ(tauber_sutton_f(RadiativeModel::mars, 10300.0), 32.8);
    EXPECT_NEAR(tauber_sutton_f(RadiativeModel::mars, 10300.0, true), 58.15, 1e-12);
    EXPECT_NEAR(tauber_sutton_f(RadiativeModel::mars, 8900.0, true), 30.85, 1e-12);  // inside: unchanged
    EXPECT_DOUBLE_EQ(tauber_sutton_table_max_speed(RadiativeModel::mars), 9000.0);
    EXPECT_DOUBLE_EQ(tauber_sutton_table_max_speed(RadiativeModel::earth), 16000.0);
    EXPECT_TRUE(std::isinf(tauber_sutton_table_max_speed(RadiativeModel::jupiter)));
    // Eq. (4.21) scales with f: rho 1e-4, R_N 1 at 10.3 km/s.
    const double q_hold = radiative_heat_flux(RadiativeModel::mars, 1e-4, 1.0, 10300.0);
    EXPECT_NEAR(q_hold, 2.35e8 * std::pow(1e-4, 1.19) * 32.8, 1e-9 * q_hold);
    EXPECT_NEAR(radiative_heat_flux(RadiativeModel::mars, 1e-4, 1.0, 10300.0, true) / q_hold, 58.15 / 32.8,
                1e-12);
}

// The per-radius form the simulator keeps for a pass (the radius's power computed once) against
// Eqs. (4.21), (4.23) and (4.24) written out, for every model, both sides of the Venus branch and
// the table's ends; radiative_heat_flux is that object made for one evaluation.
TEST(Heating, RadiativeAtOneRadiusIsEquations4_21To4_24) {
    const auto equation = [](RadiativeModel m, double rho, double rn, double v, bool x) {
        if (rho <= 0.0 || v <= 0.0) return 0.0;
        switch (m) {
            case RadiativeModel::earth: {
                const double a =
                    std::min(1.072e6 * std::pow(v, -1.88) * std::pow(rho, -0.325), rn <= 2.0 ? 0.6 : 0.5);
                return 4.736e8 * std::pow(rn, a) * std::pow(rho, 1.22) * tauber_sutton_f(m, v, x);
            }
            case RadiativeModel::mars:
                return 2.35e8 * std::pow(rn, 0.526) * std::pow(rho, 1.19) * tauber_sutton_f(m, v, x);
            case RadiativeModel::venus:
                return (v < 10028.0 ? 9.497e-63 * std::pow(v, 18.0) : 2.195e-22 * std::pow(v, 7.9)) *
                       std::pow(rho, 1.2) * std::pow(rn, 0.49);
            case RadiativeModel::jupiter:
                return 9.7632379e-40 * std::pow(2.0 * rn, -0.17905) * std::pow(rho, 1.763827469) *
                       std::pow(v, 10.993852);
            default:
                return 0.0;
        }
    };
    for (RadiativeModel m : {RadiativeModel::none, RadiativeModel::earth, RadiativeModel::mars,
                             RadiativeModel::venus, RadiativeModel::jupiter}) {
        for (double rn : {0.3, 1.0, 2.5}) {
            for (bool extrapolate : {false, true}) {
                const RadiativeHeatFlux q(m, rn, extrapolate);
                for (double rho : {0.0, 1e-6, 3e-4, 0.02})
                    for (double v : {0.0, 5000.0, 7333.0, 9500.0, 10027.0, 10029.0, 16500.0, 47000.0}) {
                        const double want = equation(m, rho, rn, v, extrapolate);
                        EXPECT_DOUBLE_EQ(q(rho, v), want)
                            << static_cast<int>(m) << " rn " << rn << " rho " << rho << " v " << v;
                        EXPECT_EQ(radiative_heat_flux(m, rho, rn, v, extrapolate), q(rho, v));
                    }
            }
        }
    }
}
