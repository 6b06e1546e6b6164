// Core leg-patching tools: Lambert (Izzo 2015) against textbook cases and propagated conics,
// Kepler propagation, elements, the B-plane and entry targeting.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/patch/patch.hpp"

using namespace aga;
using namespace aga::patch;

namespace {
constexpr double deg = constants::deg;
constexpr double km = 1e3;
constexpr double mu_earth = 398600.4418e9;
constexpr double mu_mars = 4.282837362e13;
constexpr double mu_sun = 1.32712440042e20;
State make_state(const Vec3& r, const Vec3& v) {
    State s;
    s << r, v;
    return s;
}
}  // namespace

// Curtis, Orbital Mechanics for Engineering Students (3rd ed.), Example 5.2: r1, r2 one hour apart.
TEST(Lambert, CurtisExample5_2) {
    const Vec3 r1(5000 * km, 10000 * km, 2100 * km), r2(-14600 * km, 2500 * km, 7000 * km);
    const auto sols = solve_lambert(r1, r2, 3600.0, 398600e9);
    ASSERT_EQ(sols.size(), 1u);
    EXPECT_NEAR(sols[0].v1_mps.x(), -5992.5, 0.6);
    EXPECT_NEAR(sols[0].v1_mps.y(), 1925.4, 0.6);
    EXPECT_NEAR(sols[0].v1_mps.z(), 3245.6, 0.6);
    EXPECT_NEAR(sols[0].v2_mps.x(), -3312.5, 0.6);
    EXPECT_NEAR(sols[0].v2_mps.y(), -4196.6, 0.6);
    EXPECT_NEAR(sols[0].v2_mps.z(), -385.29, 0.06);
}

// Vallado, Fundamentals of Astrodynamics and Applications (4th ed.), Example 7-5 (short way, 76 min).
TEST(Lambert, ValladoExample7_5) {
    const Vec3 r1(15945.34 * km, 0, 0), r2(12214.83899 * km, 10249.46731 * km, 0);
    const auto sols = solve_lambert(r1, r2, 76.0 * 60.0, mu_earth);
    ASSERT_GE(sols.size(), 1u);
    EXPECT_NEAR(sols[0].v1_mps.x(), 2058.913, 0.01);
    EXPECT_NEAR(sols[0].v1_mps.y(), 2915.965, 0.01);
    EXPECT_NEAR(sols[0].v2_mps.x(), -3451.565, 0.01);
    EXPECT_NEAR(sols[0].v2_mps.y(), 910.315, 0.01);
}

// Every solution, single and multi-revolution, prograde and retrograde, must carry r1 to r2 in
// the time of flight when propagated as a two-body conic.
TEST(Lambert, PropagatedConicReproducesEndpoints) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double au = 1.495978707e11;
    int multi = 0, checked = 0;
    for (int k = 0; k < 60; ++k) {
        const Vec3 r1 = au * Vec3(1.0 + 0.3 * u(rng), 0.5 * u(rng), 0.1 * u(rng));
        const Vec3 r2 = au * Vec3(-0.8 + 0.5 * u(rng), 1.2 + 0.5 * u(rng), 0.2 * u(rng));
        const double tof = (200.0 + 1500.0 * (0.5 + 0.5 * u(rng))) * 86400.0;
        for (bool retro : {false, true}) {
            const auto sols = solve_lambert(r1, r2, tof, mu_sun, retro, 3);
            ASSERT_FALSE(sols.empty());
            for (const auto& s : sols) {
                const State end = propagate_kepler(make_state(r1, s.v1_mps), mu_sun, tof);
                EXPECT_LT((end.head<3>() - r2).norm(), 1e-6 * r2.norm())
                    << "k=" << k << " N=" << s.revolutions;
                EXPECT_LT((end.tail<3>() - s.v2_mps).norm(), 1e-6 * s.v2_mps.norm());
                // The transfer direction is the one asked for.
                EXPECT_EQ(r1.cross(s.v1_mps).z() < 0.0, retro);
                multi += s.revolutions > 0;
                ++checked;
            }
        }
    }
    EXPECT_GT(multi, 20);  // the multi-revolution branches were exercised
    EXPECT_GT(checked, 150);
}

TEST(Lambert, RejectsBadInput) {
    EXPECT_THROW(solve_lambert(Vec3(1e7, 0, 0), Vec3(2e7, 0, 0), 1000.0, mu_earth), std::invalid_argument);
    EXPECT_THROW(solve_lambert(Vec3(1e7, 0, 0), Vec3(0, 2e7, 0), -1.0, mu_earth), std::invalid_argument);
}

// Curtis Example 4.3 (Algorithm 4.2): elements of r = (-6045, -3490, 2500) km, v = (-3.457, 6.618, 2.533)
// km/s.
TEST(Elements, CurtisExample4_3) {
    const Elements e = elements_from_state(
        make_state(Vec3(-6045, -3490, 2500) * km, Vec3(-3.457, 6.618, 2.533) * km), mu_earth);
    EXPECT_NEAR(e.inclination_rad / deg, 153.2, 0.05);
    EXPECT_NEAR(e.raan_rad / deg, 255.3, 0.05);
    EXPECT_NEAR(e.eccentricity, 0.1712, 1e-4);
    EXPECT_NEAR(e.arg_periapsis_rad / deg, 20.07, 0.05);
    EXPECT_NEAR(e.true_anomaly_rad / deg, 28.45, 0.05);
    EXPECT_NEAR(e.sma_m / km, 8788, 1.0);
}

TEST(Kepler, CircularQuarterPeriodAndHyperbolaRoundTrip) {
    const double r = 7000 * km, v = std::sqrt(mu_earth / r);
    const double period = 2 * constants::pi * std::sqrt(r * r * r / mu_earth);
    const State s = propagate_kepler(make_state(Vec3(r, 0, 0), Vec3(0, v, 0)), mu_earth, period / 4);
    EXPECT_NEAR(s[0], 0.0, 1e-3);
    EXPECT_NEAR(s[1], r, 1e-3);
    EXPECT_NEAR(s[3], -v, 1e-6);
    // A Mars hyperbola forward 3 days and back.
    const State h0 = make_state(Vec3(4000 * km, 1000 * km, 300 * km), Vec3(-2000, 9000, 1500));
    const State h1 = propagate_kepler(h0, mu_mars, 3 * 86400.0);
    const State h2 = propagate_kepler(h1, mu_mars, -3 * 86400.0);
    EXPECT_LT((h2.head<3>() - h0.head<3>()).norm(), 1e-3);
    EXPECT_NEAR(conic_from_state(h1, mu_mars).energy_j_kg, conic_from_state(h0, mu_mars).energy_j_kg, 1e-6);
}

// The state on an ellipse of (a, e) at mean anomaly M, in its perifocal frame: Kepler's equation
// M = E - e sin E solved by bisection (M - E + e sin E decreases in E; no shared code with the
// universal-variable propagator).
State ellipse_state(double a, double e, double M, double mu) {
    double lo = M - 1.0, hi = M + 1.0;  // |E - M| <= e < 1
    for (int i = 0; i < 200; ++i) {
        const double mid = 0.5 * (lo + hi);
        (mid - e * std::sin(mid) < M ? lo : hi) = mid;
    }
    const double E = 0.5 * (lo + hi), b = a * std::sqrt(1 - e * e);
    const double n = std::sqrt(mu / (a * a * a)), edot = n / (1 - e * std::cos(E));
    return make_state(Vec3(a * (std::cos(E) - e), b * std::sin(E), 0.0),
                      Vec3(-a * std::sin(E) * edot, b * std::cos(E) * edot, 0.0));
}

TEST(Kepler, EccentricEllipsesOverMostOfAPeriodAgreeWithKeplersEquation) {
    // A heliocentric Jupiter-Saturn tour leg (a = 5.56 AU, e = 0.9944, from M = -0.556 over 0.21 of
    // its period) sent plain Newton on the universal anomaly to 1e14 (a root near 1e6), as does
    // e = 0.99 from M = 0.75 over 0.61 periods; the bracketed iteration converges for every start
    // and span here, forward and back.
    const double au = 1.495978707e11;  // IAU 2012 Resolution B2
    for (const double e : {0.1, 0.5, 0.9, 0.97, 0.99, 0.9944}) {
        const double a = 5.56 * au, period = 2 * constants::pi * std::sqrt(a * a * a / mu_sun);
        for (const double m0 : {-3.0, -1.0, -0.5559, 0.0, 0.5, 0.75, 2.5}) {
            const State s0 = ellipse_state(a, e, m0, mu_sun);
            for (const double frac : {0.05, 0.2105, 0.35, 0.61, 0.93, 1.4, 1.75, -0.21, -0.61, -0.93}) {
                const double dt = frac * period;
                const State got = propagate_kepler(s0, mu_sun, dt);
                const State want = ellipse_state(a, e, m0 + 2 * constants::pi * frac, mu_sun);
                EXPECT_LT((got.head<3>() - want.head<3>()).norm(), 1e-7 * a)
                    << "e " << e << " M0 " << m0 << " frac " << frac;
                EXPECT_LT((got.tail<3>() - want.tail<3>()).norm(), 1e-7 * want.tail<3>().norm());
            }
        }
    }
}

TEST(Frames, EclipticPoleInJ2000) {
    // The ecliptic pole in J2000 components is (0, -sin eps, cos eps) with eps = 84381.448".
    const Vec3 pole = ecliptic_from_j2000().transpose() * Vec3::UnitZ();
    EXPECT_NEAR(pole.y(), -std::sin(23.4392911 * deg), 1e-9);
    EXPECT_NEAR(pole.z(), std::cos(23.4392911 * deg), 1e-9);
}

TEST(BPlane, StateRoundTripAndTiming) {
    const Vec3 pole(0.1, -0.2, 1.0);
    const State s0 = make_state(Vec3(-200000 * km, 50000 * km, 20000 * km), Vec3(8000, -1500, 300));
    const auto bp = b_plane_from_state(s0, mu_mars, pole.normalized());
    ASSERT_TRUE(bp);
    EXPECT_NEAR(std::hypot(bp->b_dot_t_m, bp->b_dot_r_m), bp->b_m, 1e-6);
    EXPECT_NEAR(bp->s_hat.dot(bp->t_hat), 0.0, 1e-12);
    EXPECT_NEAR(bp->t_hat.dot(pole), 0.0, 1e-12);
    // The hyperbola rebuilt from V_inf, |B| and the B-plane angle passes through the same state.
    const BPlane rebuilt =
        b_plane_from_v_inf(bp->v_inf_mps, bp->b_m, bp->angle_rad, mu_mars, pole.normalized());
    const State s1 = state_at_radius(rebuilt, mu_mars, s0.head<3>().norm(), true);
    EXPECT_LT((s1 - s0).head<3>().norm(), 1e-3 * s0.head<3>().norm() * 1e-3);
    EXPECT_LT((s1 - s0).tail<3>().norm(), 1e-6 * s0.tail<3>().norm());
    EXPECT_NEAR(rebuilt.periapsis_radius_m, conic_from_state(s0, mu_mars).periapsis_radius_m, 1e-3);
    // The time to periapsis lands on the periapsis.
    const double t = -hyperbolic_time_from_periapsis(mu_mars, bp->v_inf, bp->periapsis_radius_m,
                                                     s0.head<3>().norm(), true);
    const State sp = propagate_kepler(s0, mu_mars, t);
    EXPECT_NEAR(sp.head<3>().norm(), bp->periapsis_radius_m, 1e-3);
    EXPECT_NEAR(sp.head<3>().dot(sp.tail<3>()), 0.0, 1e-3 * sp.head<3>().norm());
    // The outgoing asymptote agrees with conics.hpp.
    const Vec3 out = outgoing_v_inf(rebuilt, mu_mars);
    EXPECT_LT((out.normalized() - outgoing_asymptote(conic_from_state(s0, mu_mars))).norm(), 1e-9);
}

TEST(Targeting, PeriapsisAndFlightPathAngles) {
    const Vec3 pole = Vec3::UnitZ();
    const Vec3 v_inf(8829.0 * std::cos(0.3), 8829.0 * std::sin(0.3), 1200.0);
    const double ri = 3389.527 * km + 162.6 * km;
    EntryTarget t;
    t.interface_radius_m = ri;
    t.mode = EntryTarget::Mode::periapsis_altitude;
    t.value = 3389.527 * km + 40 * km;
    const EntryResult e1 = target_entry(v_inf, 0.7, mu_mars, pole, t);
    const Conic c1 = conic_from_state(e1.entry_state, mu_mars);
    EXPECT_NEAR(c1.periapsis_radius_m, t.value, 1e-3);
    EXPECT_NEAR(c1.v_inf_mps, v_inf.norm(), 1e-6);
    EXPECT_NEAR(e1.entry_state.head<3>().norm(), ri, 1e-3);
    EXPECT_LT(e1.entry_state.head<3>().dot(e1.entry_state.tail<3>()), 0.0);  // descending
    EXPECT_NEAR(e1.b_plane.angle_rad, 0.7, 1e-12);
    // The incoming asymptote is the given V_inf direction.
    EXPECT_LT((incoming_asymptote(c1) - v_inf.normalized()).norm(), 1e-9);

    t.mode = EntryTarget::Mode::flight_path_angle_inertial;
    t.value = -12.0 * deg;
    const EntryResult e2 = target_entry(v_inf, 0.7, mu_mars, pole, t);
    const FlightParameters fp2 =
        flight_parameters(e2.entry_state, 0.0, 0.0, 3389.527 * km, VelocityFrame::inertial);
    EXPECT_NEAR(fp2.flight_path_angle_rad / deg, -12.0, 1e-9);

    t.mode = EntryTarget::Mode::flight_path_angle_rotating;
    t.value = -15.8 * deg;
    t.rotation_rate_rad_s = 7.088e-5;
    const EntryResult e3 = target_entry(v_inf, 0.7, mu_mars, pole, t);
    const FlightParameters fp3 = flight_parameters(e3.entry_state, 0.0, 7.088e-5, 3389.527 * km);
    EXPECT_NEAR(fp3.flight_path_angle_rad / deg, -15.8, 1e-6);

    // Unreachable targets are refused with a reason.
    t.mode = EntryTarget::Mode::periapsis_altitude;
    t.value = ri + 1000.0;
    EXPECT_THROW(target_entry(v_inf, 0.7, mu_mars, pole, t), std::invalid_argument);
    t.mode = EntryTarget::Mode::flight_path_angle_inertial;
    t.value = 5 * deg;
    EXPECT_THROW(target_entry(v_inf, 0.7, mu_mars, pole, t), std::invalid_argument);
}

// Onward leg: a Lambert arc from a Mars-like orbit to where a Jupiter-like body (circular orbit,
// 5.2 AU) is after 800 days must meet the body there; shifting the body's phase by 30° makes it
// miss its sphere of influence (by more than twice its radius).
TEST(Onward, ClosestApproachOnALambertArc) {
    const double au = 1.495978707e11, r_body = 5.2 * au, n = std::sqrt(mu_sun / (r_body * r_body * r_body));
    auto body = [&](double phase) {
        return [=](double t) {
            const double u = phase + n * t;
            return make_state(Vec3(r_body * std::cos(u), r_body * std::sin(u), 0.0),
                              Vec3(-r_body * n * std::sin(u), r_body * n * std::cos(u), 0.0));
        };
    };
    const double t1 = 800.0 * 86400.0;
    const Vec3 r0(1.52 * au, 0.0, 0.0);
    const State target = body(0.3)(t1);
    const auto sols = solve_lambert(r0, target.head<3>(), t1, mu_sun, false, 0);
    ASSERT_FALSE(sols.empty());
    const State s0 = make_state(r0, sols.front().v1_mps);
    const double soi = sphere_of_influence_m(r_body, 1.26686534e17, mu_sun);
    const OnwardResult hit = onward_closest_approach(s0, mu_sun, body(0.3), 1500.0 * 86400.0, soi);
    // The Lambert solutions reach r2 within 1e-6 relative (Lambert.PropagatedConicReproducesEndpoints).
    EXPECT_LT(hit.closest_distance_m, 1e-6 * r_body);
    EXPECT_NEAR(hit.closest_time_s, t1, 1e-6 * r_body / hit.relative_speed_mps + 1.0);
    EXPECT_NEAR(hit.relative_speed_mps, (sols.front().v2_mps - target.tail<3>()).norm(), 1.0);
    ASSERT_TRUE(hit.enters_soi);
    EXPECT_LT(hit.soi_entry_time_s, t1);
    EXPECT_NEAR(hit.relative_state_at_soi.head<3>().norm(), soi, 1e-6 * soi);
    const OnwardResult miss =
        onward_closest_approach(s0, mu_sun, body(0.3 + 30.0 * constants::deg), 1500.0 * 86400.0, soi);
    EXPECT_GT(miss.closest_distance_m, 2.0 * soi);
    EXPECT_FALSE(miss.enters_soi);
}

// The geometric bound of a swing-by (patch summary delta_speed_*_bound_mps): by hand, and no
// direction sampled inside the cone does better.
TEST(PatchCore, SpeedChangeBoundByHandAndBySampling) {
    const aga::Vec3 vp(24000.0, 0.0, 0.0), vin(0.0, 8000.0, 0.0);
    const double vout = 7558.0, before = std::hypot(24000.0, 8000.0);
    const double deg = std::numbers::pi / 180.0;
    // The target (-V_p) is 90 deg off the axis; a 65 deg cone reaches to 25 deg from it.
    const double by_hand =
        std::sqrt(24000.0 * 24000.0 + vout * vout - 2.0 * 24000.0 * vout * std::cos(25.0 * deg)) - before;
    EXPECT_NEAR(aga::patch::speed_change_bound_mps(vp, vin, vout, 65.0 * deg, true), by_hand, 1e-6);
    // A cone that contains -V_p: straight against the planet's velocity.
    EXPECT_NEAR(aga::patch::speed_change_bound_mps(vp, vin, vout, 100.0 * deg, true), 24000.0 - vout - before,
                1e-6);
    // Largest increase: +V_p is 90 deg off as well.
    const double up =
        std::sqrt(24000.0 * 24000.0 + vout * vout + 2.0 * 24000.0 * vout * std::cos(25.0 * deg)) - before;
    EXPECT_NEAR(aga::patch::speed_change_bound_mps(vp, vin, vout, 65.0 * deg, false), up, 1e-6);
    // Sampling: a skewed geometry, directions at angles <= 40 deg from the axis.
    const aga::Vec3 vp2(20000.0, 9000.0, -3000.0), vin2(-2000.0, 6000.0, 4000.0);
    const double b2 = aga::patch::speed_change_bound_mps(vp2, vin2, 6000.0, 40.0 * deg, true);
    const aga::Vec3 ax = vin2.normalized();
    const aga::Vec3 e1 = ax.cross(aga::Vec3::UnitZ()).normalized(), e2 = ax.cross(e1);
    double best = 1e300;
    for (int i = 0; i <= 80; ++i)
        for (int k = 0; k < 360; ++k) {
            const double a = 40.0 * deg * i / 80.0, ph = k * deg;
            const aga::Vec3 u = std::cos(a) * ax + std::sin(a) * (std::cos(ph) * e1 + std::sin(ph) * e2);
            best = std::min(best, (vp2 + 6000.0 * u).norm() - (vp2 + vin2).norm());
        }
    EXPECT_LE(b2, best + 1e-6);
    EXPECT_NEAR(b2, best, 2.0);  // the 0.5 deg x 1 deg grid gets within a few m/s of it
}
