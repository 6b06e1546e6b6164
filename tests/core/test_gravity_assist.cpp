// Without atmosphere: the invariants of the two-body problem and the GA columns of Table 7.2.
#include <gtest/gtest.h>

#include <cmath>

#include "aga/constants.hpp"
#include "aga/simulator.hpp"

using namespace aga;
constexpr double deg = constants::deg;

namespace {

SimulationSettings mars_settings(double speed, double fpa_deg, bool j2) {
    SimulationSettings s;
    s.body = *builtin_body("Mars");
    AtmosphereSettings none;
    none.model = AtmosphereSettings::Model::none;
    s.atmosphere = none;
    s.vehicle.mass_kg = 800.0;
    s.vehicle.reference_area_m2 = 66.67;
    s.vehicle.aerodynamics = ConstantAerodynamicsSettings{0.2215, 0.63};
    s.perturbations.j2 = j2;
    FlightParameters fp;  // Table 7.1, Mars column
    fp.altitude_m = 162.545e3;
    fp.speed_mps = speed;
    fp.flight_path_angle_rad = fpa_deg * deg;
    fp.heading_rad = 45.0 * deg;
    s.initial_state = inertial_state(fp, 0.0, s.body.rotation_rate_rad_s, s.body.radius_m);
    s.integrator.max_time_s = 20000.0;
    return s;
}

}  // namespace

TEST(GravityAssist, EnergyAndAngularMomentumAreConservedWithoutDragAndJ2) {
    // The seed's fixed instants (0.25 s steps, far below what the tolerance needs), and free steps
    // (docs/api.md, `integrator` `steps`) at a tolerance 100 times tighter: free steps at 1e-10
    // take some ten steps of up to a minute, each allowed 1e-10 relative, and conserve E and h to
    // 5e-10.
    for (const auto& [mode, tol] :
         {std::pair{StepMode::guidance_instants, 1e-10}, std::pair{StepMode::free, 1e-12}}) {
        SimulationSettings s = mars_settings(9000.0, -14.0, false);
        s.integrator.steps = mode;
        s.integrator.tolerance = {tol, tol};
        ConstantController c({});
        const SimulationResult r = simulate(s, c);
        ASSERT_EQ(r.summary.exit_reason, ExitReason::exited_atmosphere);
        const double mu = s.body.mu_m3_s2;
        const Conic c0 = conic_from_state(s.initial_state, mu);
        double max_de = 0.0, max_dh = 0.0;
        for (const auto& smp : r.samples) {
            const Conic ci = conic_from_state(smp.state, mu);
            max_de = std::max(max_de, std::abs(ci.energy_j_kg / c0.energy_j_kg - 1.0));
            max_dh = std::max(
                max_dh, (ci.angular_momentum - c0.angular_momentum).norm() / c0.angular_momentum.norm());
        }
        EXPECT_LT(max_de, 1e-10);
        EXPECT_LT(max_dh, 1e-10);
        // The pass ends where it started in altitude, located to the crossing.
        EXPECT_NEAR(r.samples.back().flight.altitude_m, 162.545e3, 1e-3);
    }
}

TEST(GravityAssist, VelocityBendingEqualsTwoArcsinOfOneOverE) {
    for (double fpa : {-8.0, -11.0, -14.0}) {
        SimulationSettings s = mars_settings(9000.0, fpa, false);
        ConstantController c({});
        const SimulationResult r = simulate(s, c);
        const double e = r.summary.conic_in.eccentricity;
        EXPECT_NEAR(r.summary.velocity_bending_rad, 2.0 * std::asin(1.0 / e), 1e-9) << "fpa " << fpa;
    }
}

TEST(GravityAssist, Table7_2GravityAssistColumns) {
    // Table 7.2 GA: V_inf+ (km/s) and inclination (deg) for the Table 7.1 states.
    struct Row {
        double speed, v_inf_kms, incl_deg;
    };
    const Row rows[] = {
        {8000.0, 6.54, 43.71}, {9000.0, 7.75, 43.85}, {10000.0, 8.91, 43.96}, {11000.0, 10.04, 44.05}};
    for (const auto& row : rows) {
        SimulationSettings s = mars_settings(row.speed, -14.0, true);
        ConstantController c({});
        const SimulationResult r = simulate(s, c);
        EXPECT_NEAR(r.summary.conic_out.v_inf_mps / 1e3, row.v_inf_kms, 0.01) << row.speed;
        EXPECT_NEAR(r.summary.conic_out.inclination_rad / deg, row.incl_deg, 0.01) << row.speed;
    }
}

TEST(GravityAssist, BoundOrbitIsReportedCaptured) {
    SimulationSettings s = mars_settings(4000.0, -5.0, false);  // below escape speed (~4.9 km/s here)
    s.integrator.max_time_s = 3000.0;
    ConstantController c({});
    const SimulationResult r = simulate(s, c);
    EXPECT_EQ(r.summary.exit_reason, ExitReason::captured);
    EXPECT_TRUE(std::isnan(r.summary.velocity_bending_rad));
}

TEST(GravityAssist, ImpactIsLocatedAtZeroAltitude) {
    SimulationSettings s = mars_settings(6000.0, -60.0, false);
    ConstantController c({});
    const SimulationResult r = simulate(s, c);
    EXPECT_EQ(r.summary.exit_reason, ExitReason::impact);
    EXPECT_NEAR(r.samples.back().flight.altitude_m, 0.0, 1e-3);
}
