// Frames (Eqs. 2.1-2.9) and flight parameters (Eqs. 2.16-2.25).
#include <gtest/gtest.h>

#include <random>

#include "aga/body.hpp"
#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/frames.hpp"

using namespace aga;
constexpr double deg = constants::deg;

TEST(Frames, ElementaryRotationsAreOrthonormalWithUnitDeterminant) {
    for (double a : {-2.0, -0.3, 0.0, 0.7, 3.0}) {
        for (const Mat3& m : {rot_x(a), rot_y(a), rot_z(a)}) {
            EXPECT_LT((m * m.transpose() - Mat3::Identity()).norm(), 1e-15);
            EXPECT_NEAR(m.determinant(), 1.0, 1e-15);
        }
    }
    // The corrected last row of Eq. (2.3).
    const Mat3 cz = rot_z(0.4);
    EXPECT_EQ(cz(2, 0), 0.0);
    EXPECT_EQ(cz(2, 1), 0.0);
    EXPECT_EQ(cz(2, 2), 1.0);
}

TEST(Frames, VerticalFromRotatingMatchesTheClosedFormOfEq2_6) {
    const double d = 0.3, t = -1.1;  // latitude delta, longitude tau
    Mat3 expected;
    expected << -std::sin(d) * std::cos(t), -std::sin(d) * std::sin(t), std::cos(d), -std::sin(t),
        std::cos(t), 0.0, -std::cos(d) * std::cos(t), -std::cos(d) * std::sin(t), -std::sin(d);
    EXPECT_LT((c_vertical_from_rotating(d, t) - expected).norm(), 1e-15);
}

TEST(Frames, TrajectoryAndAerodynamicMatchEqs2_7And2_9) {
    const double g = -0.2, c = 0.9, a = 0.15, b = -0.05;
    Mat3 e7;
    e7 << std::cos(g) * std::cos(c), std::cos(g) * std::sin(c), -std::sin(g), -std::sin(c), std::cos(c), 0.0,
        std::sin(g) * std::cos(c), std::sin(g) * std::sin(c), std::cos(g);
    EXPECT_LT((c_trajectory_from_vertical(g, c) - e7).norm(), 1e-15);
    Mat3 e9;
    e9 << std::cos(a) * std::cos(b), std::sin(b), std::sin(a) * std::cos(b), -std::cos(a) * std::sin(b),
        std::cos(b), -std::sin(a) * std::sin(b), -std::sin(a), 0.0, std::cos(a);
    EXPECT_LT((c_aerodynamic_from_body(a, b) - e9).norm(), 1e-15);
}

TEST(FlightParameters, RoundTripIsExactToRounding) {
    const auto mars = *builtin_body("Mars");
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 500; ++i) {
        FlightParameters fp;
        fp.altitude_m = 1e3 + 1e6 * u(rng);
        fp.latitude_rad = (-89.0 + 178.0 * u(rng)) * deg;
        fp.longitude_rad = (-179.0 + 358.0 * u(rng)) * deg;
        fp.speed_mps = 1e3 + 2e4 * u(rng);
        fp.flight_path_angle_rad = (-80.0 + 160.0 * u(rng)) * deg;
        fp.heading_rad = (-179.0 + 358.0 * u(rng)) * deg;
        const double angle = 10.0 * u(rng);
        for (auto frame : {VelocityFrame::rotating, VelocityFrame::inertial}) {
            const State s = inertial_state(fp, angle, mars.rotation_rate_rad_s, mars.radius_m, frame);
            const FlightParameters back =
                flight_parameters(s, angle, mars.rotation_rate_rad_s, mars.radius_m, frame);
            EXPECT_NEAR(back.altitude_m, fp.altitude_m, 1e-8 * mars.radius_m);
            EXPECT_NEAR(back.latitude_rad, fp.latitude_rad, 1e-12);
            EXPECT_NEAR(back.longitude_rad, fp.longitude_rad, 1e-12);
            EXPECT_NEAR(back.speed_mps, fp.speed_mps, 1e-11 * fp.speed_mps);
            EXPECT_NEAR(back.flight_path_angle_rad, fp.flight_path_angle_rad, 1e-11);
            EXPECT_NEAR(back.heading_rad, fp.heading_rad, 1e-11);
        }
    }
}

TEST(FlightParameters, SignConventionsOfTheContract) {
    // Heading 90 at the equator and longitude 0 (X axis) is due east (+Y); a positive
    // flight-path angle points away from the planet; the rotating-frame velocity adds w x r.
    const double r = 3.5e6, w = 7e-5;
    FlightParameters fp;
    fp.altitude_m = 0.5e6;
    fp.speed_mps = 1000.0;
    fp.heading_rad = 90.0 * deg;
    fp.flight_path_angle_rad = 10.0 * deg;
    const State s = inertial_state(fp, 0.0, w, r, VelocityFrame::rotating);
    EXPECT_GT(s[4], 0.0);  // eastward
    EXPECT_GT(s[3], 0.0);  // outward (radial = +X here)
    EXPECT_NEAR(s[5], 0.0, 1e-9);
    const double radius = s.head<3>().norm();
    EXPECT_NEAR(s[4], 1000.0 * std::cos(10 * deg) + w * radius, 1e-9);
    fp.heading_rad = -90.0 * deg;  // due west
    const State west = inertial_state(fp, 0.0, 0.0, r, VelocityFrame::rotating);
    EXPECT_LT(west[4], 0.0);
    fp.heading_rad = 0.0;  // north
    const State north = inertial_state(fp, 0.0, 0.0, r, VelocityFrame::rotating);
    EXPECT_GT(north[5], 0.0);
}
