#include "aga/heating.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "aga/constants.hpp"

namespace aga {

double sutton_graves_k(const std::vector<CompositionEntry>& composition, double prandtl) {
    // Mole fractions -> mass fractions c_i = x_i M_i / sum(x_j M_j).
    double sum_xm = 0.0;
    for (const auto& c : composition)
        if (auto s = species_by_name(c.species)) sum_xm += c.mole_fraction * s->molar_mass_g_mol;
    if (sum_xm <= 0.0) return 0.0;
    double sum = 0.0;
    for (const auto& c : composition) {
        auto s = species_by_name(c.species);
        if (!s) continue;
        const double mass_fraction = c.mole_fraction * s->molar_mass_g_mol / sum_xm;
        const double gamma_i = 1.0 / (s->collision_diameter_angstrom * s->collision_diameter_angstrom *
                                      std::pow(s->epsilon_over_k_k, 0.15));  // Eq. (4.19)
        sum += mass_fraction / (s->molar_mass_g_mol * gamma_i);
    }
    return 0.0885 / std::pow(prandtl, 0.6) / std::sqrt(sum);  // Eq. (4.18)
}

double convective_coefficient_from_k(double k) {
    return 0.25 * std::sqrt(2.0) / std::sqrt(constants::standard_atmosphere_pa) * k;  // Eq. (4.20)
}

double standard_convective_coefficient_from_k(double k) {
    // q = K sqrt(p_s / R_N) h_s with p_s = rho V^2 in atm and h_s = V^2 / 2.
    return 0.5 / std::sqrt(constants::standard_atmosphere_pa) * k;
}

double convective_heat_flux(double k_c, double density, double nose_radius, double speed) {
    if (density <= 0.0) return 0.0;
    return k_c * std::sqrt(density / nose_radius) * speed * speed * speed;  // Eq. (4.20)
}

namespace {

struct Point {
    double v, f;
};

// Table 4.3 (Tauber and Sutton, 1991).
constexpr std::array<Point, 19> f_earth{{{9000, 1.5},
                                         {9250, 4.3},
                                         {9500, 9.7},
                                         {9750, 19.5},
                                         {10000, 35},
                                         {10250, 55},
                                         {10500, 81},
                                         {10750, 115},
                                         {11000, 151},
                                         {11500, 238},
                                         {12000, 359},
                                         {12500, 495},
                                         {13000, 660},
                                         {13500, 850},
                                         {14000, 1065},
                                         {14500, 1313},
                                         {15000, 1550},
                                         {15500, 1780},
                                         {16000, 2040}}};
constexpr std::array<Point, 17> f_mars{{{6000, 0.2},
                                        {6150, 1.0},
                                        {6300, 1.95},
                                        {6500, 3.42},
                                        {6700, 5.1},
                                        {6900, 7.1},
                                        {7000, 8.1},
                                        {7200, 10.2},
                                        {7400, 12.5},
                                        {7600, 14.8},
                                        {7800, 17.1},
                                        {8000, 19.2},
                                        {8200, 21.4},
                                        {8400, 24.1},
                                        {8600, 26.0},
                                        {8800, 28.9},
                                        {9000, 32.8}}};

template <std::size_t N>
double interpolate(const std::array<Point, N>& t, double v, bool extrapolate) {
    if (v < t.front().v) return 0.0;
    if (v >= t.back().v) {
        if (!extrapolate) return t.back().f;
        const Point& a = t[N - 2];
        const Point& b = t[N - 1];
        return b.f + (v - b.v) / (b.v - a.v) * (b.f - a.f);
    }
    const auto it = std::upper_bound(t.begin(), t.end(), v, [](double x, const Point& p) { return x < p.v; });
    const Point& b = *it;
    const Point& a = *(it - 1);
    return a.f + (v - a.v) / (b.v - a.v) * (b.f - a.f);
}

}  // namespace

double tauber_sutton_f(RadiativeModel model, double speed, bool extrapolate_table) {
    switch (model) {
        case RadiativeModel::earth:
            return interpolate(f_earth, speed, extrapolate_table);
        case RadiativeModel::mars:
            return interpolate(f_mars, speed, extrapolate_table);
        default:
            return 0.0;
    }
}

double tauber_sutton_table_max_speed(RadiativeModel model) {
    switch (model) {
        case RadiativeModel::earth:
            return f_earth.back().v;
        case RadiativeModel::mars:
            return f_mars.back().v;
        default:
            return std::numeric_limits<double>::infinity();
    }
}

double radiative_heat_flux(RadiativeModel model, double rho, double rn, double v, bool extrapolate_table) {
    return RadiativeHeatFlux(model, rn, extrapolate_table)(rho, v);
}

// The factor of the nose radius is computed once; each formula multiplies its factors left to
// right in the order written below, so the flux is the same number whether the object is made for
// one evaluation (radiative_heat_flux) or for a whole pass (the simulator's).
RadiativeHeatFlux::RadiativeHeatFlux(RadiativeModel model, double rn, bool extrapolate)
    : m_model(model), m_rn(rn), m_extrapolate(extrapolate) {
    switch (model) {
        case RadiativeModel::mars:
            // Eq. (4.21), Mars constants: C = 2.35e8 W/m^2 (2.35e4 W/cm^2), a = 0.526, b = 1.19.
            m_factor = 2.35e8 * std::pow(rn, 0.526);
            break;
        case RadiativeModel::venus:
            m_factor = std::pow(rn, 0.49);
            break;
        case RadiativeModel::jupiter:
            // Eq. (4.24) (Ritter et al., 2006) with the constant 9.7632379e-40.
            m_factor = 9.7632379e-40 * std::pow(2.0 * rn, -0.17905);
            break;
        default:
            break;
    }
}

double RadiativeHeatFlux::operator()(double rho, double v) const {
    if (rho <= 0.0 || v <= 0.0) return 0.0;
    switch (m_model) {
        case RadiativeModel::none:
            return 0.0;
        case RadiativeModel::earth: {
            // Eq. (4.21), Earth constants: C = 4.736e8 W/m^2, a = 1.072e6 V^-1.88 rho^-0.325, capped at
            // 0.6 for 1 <= R_N <= 2 and 0.5 for 2 <= R_N <= 3; b = 1.22. (The seed's text prints the
            // density exponent of a as -0.328; Tauber and Sutton (1991) give -0.325.) The radius's
            // exponent depends on the flow, so nothing is cached.
            double a = 1.072e6 * std::pow(v, -1.88) * std::pow(rho, -0.325);
            if (m_rn <= 2.0)
                a = std::min(a, 0.6);
            else
                a = std::min(a, 0.5);
            return 4.736e8 * std::pow(m_rn, a) * std::pow(rho, 1.22) *
                   tauber_sutton_f(m_model, v, m_extrapolate);
        }
        case RadiativeModel::mars:
            return m_factor * std::pow(rho, 1.19) * tauber_sutton_f(m_model, v, m_extrapolate);
        case RadiativeModel::venus:
            // Eqs. (4.22)-(4.23) (Tauber et al., 2012). The constant of (4.23) is 2.195e-22: the seed's
            // text lost the minus sign; with it the two branches meet at 10,028 m/s. Above 12 km/s,
            // the upper branch is used beyond its validity.
            if (v < 10028.0) return 9.497e-63 * std::pow(v, 18.0) * std::pow(rho, 1.2) * m_factor;
            return 2.195e-22 * std::pow(v, 7.9) * std::pow(rho, 1.2) * m_factor;
        case RadiativeModel::jupiter:
            return m_factor * std::pow(rho, 1.763827469) * std::pow(v, 10.993852);
    }
    return 0.0;
}

double g_load(double lift_acc, double drag_acc) { return std::hypot(lift_acc, drag_acc) / constants::g0; }

}  // namespace aga
