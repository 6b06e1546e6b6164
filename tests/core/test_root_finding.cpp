// The simulator's one root finder (aga/root_finding.hpp, Illinois regula falsi) against analytic
// roots: a cubic with a known root, the periapsis time of a Kepler orbit (r . v = 0) from Kepler's
// equation, and its stop rules (bracket width, value, exact zero, iteration limit).
#include <gtest/gtest.h>

#include <cmath>

#include "aga/frames.hpp"
#include "aga/root_finding.hpp"
#include "kepler_orbit.hpp"

using namespace aga;

namespace {

struct None {};

// Wallis' cubic x^3 - 2x - 5 (the equation on which Newton's method was first published, Wallis
// 1685), real root 2.09455148154232659148... (to 20 digits, computed independently of this code).
double wallis(double x, None&) { return (x * x - 2.0) * x - 5.0; }
constexpr double wallis_root = 2.09455148154232659148;

TEST(RootFinding, WallisCubicToTheBracketWidth) {
    const auto br = illinois<None>(wallis, {2.0, -1.0, {}}, {3.0, 16.0, {}}, {.width_abs = 1e-12});
    EXPECT_LE(std::abs(br.b.x - br.a.x), 1e-12 + 1e-15);
    EXPECT_LE(br.a.x, wallis_root);
    EXPECT_GE(br.b.x, wallis_root);
    EXPECT_NEAR(br.b.x, wallis_root, 1e-12);
    EXPECT_GT(br.b.f, 0.0);  // b stays on the side it started on
    EXPECT_LT(br.a.f, 0.0);
    // Bisection needs 40 halvings of [2, 3] to 1e-12.
    EXPECT_LT(br.evaluations, 40);
    // The last estimate is one of the ends, with the function's own value (not a halved one).
    EXPECT_TRUE(br.last.x == br.a.x || br.last.x == br.b.x);
    None none;
    EXPECT_EQ(br.last.f, wallis(br.last.x, none));
    EXPECT_NEAR(br.last.x, wallis_root, 1e-12);
}

TEST(RootFinding, StopsOnTheValueTolerance) {
    const auto br = illinois<None>(wallis, {2.0, -1.0, {}}, {3.0, 16.0, {}}, {.value = 1e-3});
    EXPECT_LE(std::abs(br.b.f), 1e-3);
    // |f'| > 10 near the root: |f| <= 1e-3 puts b within 1e-4 of it.
    EXPECT_NEAR(br.b.x, wallis_root, 1e-4);
}

TEST(RootFinding, ExactZeroEndsTheSearch) {
    // The first secant of x - 0.5 on [0, 1] lands on the root exactly.
    const auto br =
        illinois<None>([](double x, None&) { return x - 0.5; }, {0.0, -0.5, {}}, {1.0, 0.5, {}}, {});
    EXPECT_EQ(br.evaluations, 1);
    EXPECT_EQ(br.b.x, 0.5);
    EXPECT_EQ(br.b.f, 0.0);
    EXPECT_EQ(br.last.x, 0.5);
}

TEST(RootFinding, NoEvaluationWhenTheBracketIsAlreadyNarrow) {
    const auto br = illinois<None>(wallis, {2.0, -1.0, {}}, {3.0, 16.0, {}}, {.width_abs = 2.0});
    EXPECT_EQ(br.evaluations, 0);
    EXPECT_EQ(br.last.x, 3.0);  // the initial b
}

TEST(RootFinding, IterationLimit) {
    const auto br = illinois<None>(wallis, {2.0, -1.0, {}}, {3.0, 16.0, {}}, {.max_iterations = 3});
    EXPECT_EQ(br.evaluations, 3);
}

// An orbit with mu = 1, a = 1, e = 0.6; the state at time t after periapsis from Kepler's equation
// M = E - e sin E (mean motion 1), solved by Newton's method to machine precision.
constexpr double ecc = 0.6;
State kepler_state(double t) { return aga::testing::kepler_state(ecc, t); }

TEST(RootFinding, KeplerPeriapsisTime) {
    // From 1.3 time units before periapsis (r . v < 0) to 0.9 after (r . v > 0): the root, at
    // offset 1.3, and the state the bracket's far end carries there is the periapsis (r = a(1 - e)).
    const double t0 = -1.3;
    auto rv = [t0](double dt, State& y) {
        y = kepler_state(t0 + dt);
        return y.head<3>().dot(y.tail<3>());
    };
    State y0, y1;
    const double f0 = rv(0.0, y0), f1 = rv(2.2, y1);
    ASSERT_LT(f0, 0.0);
    ASSERT_GT(f1, 0.0);
    const auto br =
        illinois<State>(rv, {0.0, f0, y0}, {2.2, f1, y1}, {.width_abs = 1e-12, .width_rel = 1e-12});
    EXPECT_NEAR(br.b.x, 1.3, 1e-11);
    EXPECT_NEAR(br.b.at.head<3>().norm(), 1.0 - ecc, 1e-12);
    EXPECT_TRUE(br.b.at == kepler_state(t0 + br.b.x));  // the payload is the state at b
    EXPECT_TRUE(br.last.at == kepler_state(t0 + br.last.x));
    EXPECT_NEAR(br.last.at.head<3>().norm(), 1.0 - ecc, 1e-12);
    EXPECT_LT(br.evaluations, 60);
}

}  // namespace
