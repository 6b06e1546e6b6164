// The seed's Section 6.3.2 check: the simulated Cartesian trajectory, turned into flight
// parameters, against the spherical equations of motion in the rotating frame (Eqs. 6.1-6.6,
// Mooij 1997) by fourth-order central differences. The seed prints 6.6 with cos(chi) in the tan(delta) term;
// with the heading measured from north (Eq. 2.23) the great-circle term is sin(chi). The
// centrifugal omega^2 terms, which the seed's equations drop, are kept so the check is exact.
#include <gtest/gtest.h>

#include <cmath>

#include "aga/constants.hpp"
#include "aga/simulator.hpp"

using namespace aga;
constexpr double deg = constants::deg;

namespace {
double unwrap(double a, double ref) {
    while (a - ref > constants::pi) a -= 2 * constants::pi;
    while (a - ref < -constants::pi) a += 2 * constants::pi;
    return a;
}
}  // namespace

TEST(EquationsOfMotion, SphericalEquationsMatchCentralDifferencesOfTheTrajectory) {
    SimulationSettings s;
    s.body = *builtin_body("Mars");
    AtmosphereSettings as;
    as.model = AtmosphereSettings::Model::exponential;
    as.exponential = s.body.atmosphere;
    as.gas = gas_properties(s.body.composition, s.body.ratio_of_specific_heats);
    s.atmosphere = as;
    s.vehicle.mass_kg = 800.0;
    s.vehicle.reference_area_m2 = 66.67;
    s.vehicle.aerodynamics = ConstantAerodynamicsSettings{0.2215, 0.63};
    s.perturbations.j2 = false;  // Eqs. 6.4-6.6 carry central gravity only
    FlightParameters fp;
    fp.altitude_m = 162.545e3;
    fp.latitude_rad = 12.0 * deg;
    fp.longitude_rad = 20.0 * deg;
    fp.speed_mps = 9000.0;
    fp.flight_path_angle_rad = -11.0 * deg;
    fp.heading_rad = 45.0 * deg;
    s.initial_state = inertial_state(fp, 0.0, s.body.rotation_rate_rad_s, s.body.radius_m);
    s.integrator.output_interval_s = 0.25;
    s.integrator.tolerance = {1e-12, 1e-12};
    const double bank = 60.0 * deg;
    ConstantController ctl({bank, 0.0, 0.0});
    const SimulationResult r = simulate(s, ctl);
    ASSERT_EQ(r.summary.exit_reason, ExitReason::exited_atmosphere);
    ASSERT_GT(r.samples.size(), 100u);

    const double w = s.body.rotation_rate_rad_s, mu = s.body.mu_m3_s2;
    const double h = s.integrator.output_interval_s;
    double max_rel[6] = {0, 0, 0, 0, 0, 0};
    int checked = 0;
    for (std::size_t i = 2; i + 3 < r.samples.size(); ++i) {
        const auto& a2 = r.samples[i - 2].flight;
        const auto& a = r.samples[i - 1].flight;
        const auto& m = r.samples[i].flight;
        const auto& b = r.samples[i + 1].flight;
        const auto& b2 = r.samples[i + 2].flight;
        if (r.samples[i + 2].time_s - r.samples[i - 2].time_s != 4 * h) continue;
        const double R = m.radius_m, V = m.speed_mps, g_ = m.flight_path_angle_rad, chi = m.heading_rad,
                     del = m.latitude_rad;
        const double L = r.samples[i].aero.lift_acc_mps2, D = r.samples[i].aero.drag_acc_mps2;
        const double g = mu / (R * R);
        const double cg = std::cos(g_), sg = std::sin(g_), cc = std::cos(chi), sc = std::sin(chi);
        const double cd = std::cos(del), sd = std::sin(del);
        const double model[6] = {
            V * cg * sc / (R * cd),                                   // (6.1) longitude rate
            V * cg * cc / R,                                          // (6.2) latitude rate
            V * sg,                                                   // (6.3) radius rate
            -D - g * sg + w * w * R * cd * (sg * cd - cg * sd * cc),  // (6.4)
            (L * std::cos(bank) - (g - V * V / R) * cg) / V + 2 * w * cd * sc +
                w * w * R * cd * (cd * cg + sd * sg * cc) / V,  // (6.5)
            (V * V / R * cg * sc * std::tan(del) + L * std::sin(bank) / cg -
             2 * w * V * (std::tan(g_) * cd * cc - sd) + w * w * R * sd * cd * sc / cg) /
                V,  // (6.6)
        };
        // Fourth-order central differences: (-f(+2) + 8 f(+1) - 8 f(-1) + f(-2)) / (12 h).
        auto cdiff = [&](double fa2, double fa, double fb, double fb2) {
            return (-fb2 + 8 * fb - 8 * fa + fa2) / (12 * h);
        };
        auto lon = [&](const FlightParameters& x) { return unwrap(x.longitude_rad, m.longitude_rad); };
        auto hdg = [&](const FlightParameters& x) { return unwrap(x.heading_rad, m.heading_rad); };
        const double numeric[6] = {
            cdiff(lon(a2), lon(a), lon(b), lon(b2)),
            cdiff(a2.latitude_rad, a.latitude_rad, b.latitude_rad, b2.latitude_rad),
            cdiff(a2.radius_m, a.radius_m, b.radius_m, b2.radius_m),
            cdiff(a2.speed_mps, a.speed_mps, b.speed_mps, b2.speed_mps),
            cdiff(a2.flight_path_angle_rad, a.flight_path_angle_rad, b.flight_path_angle_rad,
                  b2.flight_path_angle_rad),
            cdiff(hdg(a2), hdg(a), hdg(b), hdg(b2)),
        };
        // Scales: typical magnitudes of each rate over the pass.
        const double scale[6] = {
            V / R, V / R, V, std::max(1.0, D + g), std::max(1e-3, L / V + g / V), std::max(1e-3, L / V)};
        for (int k = 0; k < 6; ++k)
            max_rel[k] = std::max(max_rel[k], std::abs(model[k] - numeric[k]) / scale[k]);
        ++checked;
    }
    EXPECT_GT(checked, 100);
    const char* names[6] = {"tau", "delta", "r", "V", "gamma", "chi"};
    for (int k = 0; k < 6; ++k) EXPECT_LT(max_rel[k], 1e-5) << names[k];
}
