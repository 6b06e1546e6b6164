#include "aga/aero/panel_methods.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace aga::aero {

Eigen::Matrix3d body_to_aerodynamic(double alpha_rad, double beta_rad) {
    // Eq. (2.9): C^{A/B} = C_z(beta) C_y(-alpha).
    const double ca = std::cos(alpha_rad), sa = std::sin(alpha_rad);
    const double cb = std::cos(beta_rad), sb = std::sin(beta_rad);
    Eigen::Matrix3d m;
    m << ca * cb, sb, sa * cb, -ca * sb, cb, -sa * sb, -sa, 0.0, ca;
    return m;
}

double newtonian_cp_max(double mach, double gamma) {
    if (!std::isfinite(mach)) {
        // M -> inf limit of Eq. (4.9): [(g+1)^2 / (4 g)]^(g/(g-1)) * 4 / (g+1).
        return std::pow((gamma + 1.0) * (gamma + 1.0) / (4.0 * gamma), gamma / (gamma - 1.0)) * 4.0 /
               (gamma + 1.0);
    }
    const double m2 = mach * mach;
    const double t1 = std::pow((gamma + 1.0) * (gamma + 1.0) * m2 / (4.0 * gamma * m2 - 2.0 * (gamma - 1.0)),
                               gamma / (gamma - 1.0));
    const double t2 = (1.0 - gamma + 2.0 * gamma * m2) / (gamma + 1.0);
    return 2.0 / (gamma * m2) * (t1 * t2 - 1.0);  // Eq. (4.9)
}

double gabeaud_base_pressure(double mach, double gamma) {
    if (!std::isfinite(mach)) return 0.0;
    const double m2 = mach * mach;
    // Eq. (4.16).
    const double braces = std::pow(2.0 / (gamma + 1.0), 1.4) * std::pow(1.0 / mach, 2.8) *
                              ((2.0 * gamma * m2 - (gamma - 1.0)) / (gamma + 1.0)) -
                          1.0;
    return 2.0 / (gamma * m2) * braces;
}

AeroCoefficients newtonian_coefficients(const std::vector<Panel>& panels, double alpha_rad, double beta_rad,
                                        double mach, double reference_area_m2,
                                        const NewtonianSettings& settings) {
    const double cp_max = newtonian_cp_max(mach, settings.gamma);
    const double cp_base = settings.base_pressure ? gabeaud_base_pressure(mach, settings.gamma) : 0.0;
    const double cf = settings.skin_friction_coefficient;
    return integrate_panels(panels, alpha_rad, beta_rad, reference_area_m2,
                            [&](const Panel& p, double sin_theta) {
                                const double ct = p.part == SurfacePart::base ? 0.0 : cf;
                                if (sin_theta > 0.0)
                                    return PanelLoad{cp_max * sin_theta * sin_theta, ct};  // Eq. (4.9)
                                if (p.part == SurfacePart::base)
                                    return PanelLoad{cp_base, 0.0};  // Eq. (4.16)
                                return PanelLoad{0.0, ct};           // shadow
                            });
}

PanelLoad schaaf_chambre_load(double sin_theta, double s, const FreeMolecularSettings& st) {
    const double ss = s * sin_theta;
    const double cos_theta = std::sqrt(std::max(0.0, 1.0 - sin_theta * sin_theta));
    const double e = std::exp(-ss * ss);
    const double one_erf = 1.0 + std::erf(ss);
    const double sqrt_pi = std::sqrt(std::numbers::pi);
    const double tr = std::sqrt(st.wall_to_freestream_temperature);
    PanelLoad out;
    // Eq. (4.10).
    out.cp = ((((2.0 - st.sigma_n) / sqrt_pi) * ss + 0.5 * st.sigma_n * tr) * e +
              ((2.0 - st.sigma_n) * (ss * ss + 0.5) + 0.5 * st.sigma_n * sqrt_pi * tr * ss) * one_erf) /
             (s * s);
    // Eq. (4.11).
    out.ct = st.sigma_t * cos_theta / (s * sqrt_pi) * (e + sqrt_pi * ss * one_erf);
    return out;
}

AeroCoefficients free_molecular_coefficients(const std::vector<Panel>& panels, double alpha_rad,
                                             double beta_rad, double speed_ratio, double reference_area_m2,
                                             const FreeMolecularSettings& settings) {
    return integrate_panels(panels, alpha_rad, beta_rad, reference_area_m2,
                            [&](const Panel&, double sin_theta) {
                                if (settings.shadow_lee_panels && sin_theta <= 0.0) return PanelLoad{};
                                return schaaf_chambre_load(sin_theta, speed_ratio, settings);
                            });
}

double speed_ratio_from_mach(double mach, double gamma) { return mach * std::sqrt(gamma / 2.0); }

double knudsen_number(double mean_free_path_m, double length_m) { return mean_free_path_m / length_m; }

double bridging_function(double knudsen, double c) {
    if (std::isnan(knudsen) || knudsen <= 0.0) return 0.0;
    if (std::isinf(knudsen)) return 1.0;
    const double lg = std::log10(knudsen);
    if (lg <= -c) return 0.0;
    if (lg >= 4.0 - c) return 1.0;
    const double s = std::sin(std::numbers::pi * (c + lg) / 8.0);  // Eq. (4.13)
    return s * s;
}

AeroCoefficients bridge(const AeroCoefficients& c, const AeroCoefficients& f, double w) {
    // Eq. (4.14) solved for C_X.
    return AeroCoefficients{c.cl + w * (f.cl - c.cl), c.cd + w * (f.cd - c.cd), c.cs + w * (f.cs - c.cs)};
}

}  // namespace aga::aero
