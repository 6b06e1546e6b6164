// The Boost.odeint peer of bench/bench_peer.cpp (bench/odeint_peer.hpp) is a benchmark of the same
// equations only if its right-hand side is the project's: at states across the atmospheres of
// Mars, Earth and Venus, J2 on and off, several bank angles, the peer's derivative (written apart
// from core/src/simulator.cpp) equals Dynamics::derivative to 1e-12 relative, in total and in its
// aerodynamic part alone (which is small against gravity high up, so it is checked on its own).
// And the two codes fly one pass to the same exit at tight tolerances.
#include <gtest/gtest.h>

#include <cmath>

#include "aga/constants.hpp"
#include "aga/control.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/simulator.hpp"
#include "odeint_peer.hpp"

using namespace aga;

namespace {

struct PeerSetup {
    SimulationSettings s;
    aga_peer::Model peer;
};

PeerSetup make(const char* body, bool j2, double bank_rad) {
    PeerSetup u;
    u.s.body = *builtin_body(body);
    AtmosphereSettings as;
    as.model = AtmosphereSettings::Model::exponential;
    as.exponential = u.s.body.atmosphere;
    as.gas = gas_properties(u.s.body.composition, u.s.body.ratio_of_specific_heats);
    u.s.atmosphere = as;
    u.s.vehicle.mass_kg = 800.0;
    u.s.vehicle.reference_area_m2 = 66.67;
    u.s.vehicle.aerodynamics = ConstantAerodynamicsSettings{0.2215, 0.63};
    u.s.perturbations.j2 = j2;
    aga_peer::Model& m = u.peer;
    m.mu = u.s.body.mu_m3_s2;
    m.j2 = j2 ? u.s.body.j2 : 0.0;
    m.j2_radius = u.s.body.equatorial_radius_m;
    m.radius = u.s.body.radius_m;
    m.omega = u.s.body.rotation_rate_rad_s;
    m.rho0 = u.s.body.atmosphere.rho0_kg_m3;
    m.h0 = u.s.body.atmosphere.h0_m;
    m.scale_height = u.s.body.atmosphere.scale_height_m;
    m.area_over_mass = 66.67 / 800.0;
    m.cl = 0.2215;
    m.cd = 0.63;
    m.bank = bank_rad;
    return u;
}

State state_at(const BodyConstants& b, double altitude, double lat_deg, double lon_deg, double speed,
               double fpa_deg, double heading_deg) {
    FlightParameters fp;
    fp.altitude_m = altitude;
    fp.latitude_rad = lat_deg * constants::deg;
    fp.longitude_rad = lon_deg * constants::deg;
    fp.speed_mps = speed;
    fp.flight_path_angle_rad = fpa_deg * constants::deg;
    fp.heading_rad = heading_deg * constants::deg;
    return inertial_state(fp, 0.0, b.rotation_rate_rad_s, b.radius_m);
}

aga_peer::State to_peer(const State& s) { return {s[0], s[1], s[2], s[3], s[4], s[5]}; }

double norm3(const double* a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

}  // namespace

TEST(OdeintPeer, DerivativeEqualsTheProjectsEquationsOfMotion) {
    struct Body {
        const char* name;
        double altitudes[3];  // high, mid, deep in the atmosphere
        double speed;
    };
    const Body bodies[] = {{"Mars", {150e3, 60e3, 35e3}, 9000.0},
                           {"Earth", {110e3, 70e3, 55e3}, 11000.0},
                           {"Venus", {230e3, 130e3, 100e3}, 11000.0}};
    const double banks_deg[] = {0.0, 78.0, 180.0, -135.0};
    int checked = 0;
    for (const Body& b : bodies)
        for (bool j2 : {true, false})
            for (double bank : banks_deg)
                for (double alt : b.altitudes)
                    for (const auto& [lat, lon, fpa, heading] :
                         {std::array<double, 4>{0.0, 0.0, -11.0, 45.0},
                          std::array<double, 4>{37.0, -120.0, 4.0, 190.0},
                          std::array<double, 4>{-64.0, 75.0, -2.0, 300.0}}) {
                        PeerSetup u = make(b.name, j2, bank * constants::deg);
                        const Dynamics dyn(u.s, build_models(u.s));
                        const State y = state_at(u.s.body, alt, lat, lon, b.speed, fpa, heading);
                        const ControlCommand cmd{bank * constants::deg, 0.0, 0.0};
                        const State d = dyn.derivative(0.0, y, cmd);
                        const Vec3 aero = d.tail<3>() - dyn.point(0.0, y, false).gravity_mps2;

                        aga_peer::State dp{}, dg{};
                        aga_peer::System(u.peer, nullptr)(to_peer(y), dp, 0.0);
                        aga_peer::Model vacuum = u.peer;
                        vacuum.rho0 = 0.0;
                        aga_peer::System(vacuum, nullptr)(to_peer(y), dg, 0.0);
                        const double aero_peer[3] = {dp[3] - dg[3], dp[4] - dg[4], dp[5] - dg[5]};

                        SCOPED_TRACE(std::string(b.name) + " alt " + std::to_string(alt) + " bank " +
                                     std::to_string(bank) + (j2 ? " J2" : ""));
                        for (int i = 0; i < 3; ++i) EXPECT_EQ(dp[i], d[i]);  // the velocity
                        const double acc_diff[3] = {dp[3] - d[3], dp[4] - d[4], dp[5] - d[5]};
                        EXPECT_LE(norm3(acc_diff), 1e-12 * d.tail<3>().norm());
                        // The aerodynamic part alone: its difference against its own size (the
                        // subtraction of the gravity costs ~|g|/|aero| ulps, allowed for).
                        const double aero_diff[3] = {aero_peer[0] - aero[0], aero_peer[1] - aero[1],
                                                     aero_peer[2] - aero[2]};
                        ASSERT_GT(aero.norm(), 0.0);
                        EXPECT_LE(norm3(aero_diff), 1e-12 * aero.norm() + 4e-16 * d.tail<3>().norm());
                        ++checked;
                    }
    EXPECT_EQ(checked, 3 * 2 * 4 * 3 * 3);
}

// The lift really turns with the bank in both codes: lift up at bank 0 raises the radial
// acceleration above the lift-down one (a sign error in either frame would show here too).
TEST(OdeintPeer, LiftUpAtBankZero) {
    PeerSetup up = make("Mars", false, 0.0), down = make("Mars", false, constants::pi);
    const State y = state_at(up.s.body, 40e3, 0.0, 0.0, 8000.0, 0.0, 90.0);
    aga_peer::State a{}, b{};
    aga_peer::System(up.peer, nullptr)(to_peer(y), a, 0.0);
    aga_peer::System(down.peer, nullptr)(to_peer(y), b, 0.0);
    const Vec3 r = y.head<3>().normalized();
    const double radial_up = a[3] * r[0] + a[4] * r[1] + a[5] * r[2];
    const double radial_down = b[3] * r[0] + b[4] * r[1] + b[5] * r[2];
    // 2 L: twice q C_L S / m.
    const double rho = 0.020 * std::exp(-40e3 / 11.1e3);
    const double v_air = (y.tail<3>() - Vec3(0, 0, up.s.body.rotation_rate_rad_s).cross(y.head<3>())).norm();
    const double lift = 0.5 * rho * v_air * v_air * (66.67 / 800.0) * 0.2215;
    EXPECT_NEAR(radial_up - radial_down, 2.0 * lift, 1e-9 * lift);
}

// A skip-out pass (examples/mars_9kms.json's entry) flown by both codes at 1e-12 (the project's
// RKF7(8) with its exit location, the peer's RKF7(8) and Dormand-Prince 5(4) with theirs) ends at
// the same exit: the equations agree, and so do the stop conditions.
TEST(OdeintPeer, SamePassSameExit) {
    PeerSetup u = make("Mars", true, constants::pi);
    u.s.initial_state = state_at(u.s.body, 162545.0, 0.0, 0.0, 9000.0, -11.0, 45.0);
    u.s.integrator.method = IntegratorMethod::rkf78;
    u.s.integrator.tolerance = {1e-12, 1e-12};
    u.s.record_trajectory = false;
    ConstantController controller({constants::pi, 0.0, 0.0});
    const SimulationResult r = simulate(u.s, controller);
    ASSERT_EQ(r.summary.exit_reason, ExitReason::exited_atmosphere);
    const aga_peer::State y0 = to_peer(u.s.initial_state);
    for (const auto& p :
         {aga_peer::fly_rkf78(u.peer, y0, 1e-12, 5000.0), aga_peer::fly_dopri5(u.peer, y0, 1e-12, 5000.0)}) {
        ASSERT_TRUE(p.exited);
        EXPECT_NEAR(p.t, r.summary.duration_s, 1e-6);
        const double dr =
            std::hypot(p.y[0] - r.final_state[0], p.y[1] - r.final_state[1], p.y[2] - r.final_state[2]);
        const double dv =
            std::hypot(p.y[3] - r.final_state[3], p.y[4] - r.final_state[4], p.y[5] - r.final_state[5]);
        EXPECT_LT(dr, 1e-3);
        EXPECT_LT(dv, 1e-6);
        EXPECT_NEAR(aga_peer::asymptotes(u.s.body.mu_m3_s2, p.y).v_inf, r.summary.conic_out.v_inf_mps, 1e-7);
        EXPECT_NEAR(aga_peer::bending(u.s.body.mu_m3_s2, y0, p.y), r.summary.velocity_bending_rad, 1e-10);
    }
}
