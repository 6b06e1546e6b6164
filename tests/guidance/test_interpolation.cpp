// Section 5.2 (Hermite spline) and 5.3 (backward differences), verified as Section 6.3.1 does.
#include <gtest/gtest.h>

#include <cmath>

#include "aga/guidance/interpolation.hpp"

using aga::guidance::BackwardDifference;
using aga::guidance::HermiteSpline;

TEST(Hermite, ExactAtNodesAndNoOvershoot) {
    // Data of Fig. 5.1's kind: equal neighbours, a peak, a step.
    const std::vector<double> x{1, 2, 3, 4, 5, 6, 7, 8};
    const std::vector<double> y{1, 1, 2, 6, 6, 3, 3.5, 0};
    const HermiteSpline p(x, y);
    for (std::size_t i = 0; i < x.size(); ++i) EXPECT_DOUBLE_EQ(p(x[i]), y[i]);
    for (std::size_t i = 0; i + 1 < x.size(); ++i) {
        const double lo = std::min(y[i], y[i + 1]), hi = std::max(y[i], y[i + 1]);
        for (int k = 1; k < 100; ++k) {
            const double v = p(x[i] + 0.01 * k * (x[i + 1] - x[i]));
            EXPECT_GE(v, lo - 1e-12) << "interval " << i;
            EXPECT_LE(v, hi + 1e-12) << "interval " << i;
        }
    }
    // Two equal values give a straight line (the point of Fig. 5.1).
    EXPECT_DOUBLE_EQ(p(1.5), 1.0);
    EXPECT_DOUBLE_EQ(p(4.5), 6.0);
    // Held outside the nodes.
    EXPECT_DOUBLE_EQ(p(0.0), 1.0);
    EXPECT_DOUBLE_EQ(p(9.0), 0.0);
}

TEST(Hermite, MonotoneDataStayMonotoneAndSlopesMatch) {
    const std::vector<double> x{0, 0.5, 2, 2.2, 5};
    const std::vector<double> y{0, 1, 1.5, 4, 4.1};
    const HermiteSpline p(x, y);
    double prev = p(0.0);
    for (int k = 1; k <= 500; ++k) {
        const double v = p(0.01 * k);
        EXPECT_GE(v, prev - 1e-12);
        prev = v;
    }
    // Derivative continuity at the interior nodes and agreement with a finite difference.
    for (std::size_t i = 1; i + 1 < x.size(); ++i) {
        EXPECT_NEAR(p.derivative(x[i] - 1e-9), p.derivative(x[i] + 1e-9), 1e-6);
        EXPECT_NEAR(p.derivative(x[i]), p.slopes()[i], 1e-12);
    }
    EXPECT_NEAR(p.derivative(1.0), (p(1.0 + 1e-6) - p(1.0 - 1e-6)) / 2e-6, 1e-6);
}

TEST(Hermite, ReproducesLinearDataAndRejectsBadInput) {
    const HermiteSpline p({0, 1, 3, 4}, {1, 3, 7, 9});
    for (double t = 0; t <= 4; t += 0.1) EXPECT_NEAR(p(t), 1 + 2 * t, 1e-12);
    EXPECT_THROW(HermiteSpline({0}, {1}), std::invalid_argument);
    EXPECT_THROW(HermiteSpline({0, 0}, {1, 2}), std::invalid_argument);
    EXPECT_THROW(HermiteSpline({0, 1}, {1}), std::invalid_argument);
    const HermiteSpline two({0, 2}, {0, 4});
    EXPECT_DOUBLE_EQ(two(1.0), 2.0);
}

namespace {
// Largest error of the backward first and second derivative of sin after the start-up samples.
std::pair<double, double> sin_errors(double h) {
    BackwardDifference bd(h);
    double e1 = 0, e2 = 0;
    for (int k = 0; k * h <= 6.0; ++k) {
        const double x = k * h;
        bd.push(std::sin(x));
        if (k >= 3) {
            e1 = std::max(e1, std::abs(bd.first() - std::cos(x)));
            e2 = std::max(e2, std::abs(bd.second() + std::sin(x)));
        }
    }
    return {e1, e2};
}
}  // namespace

TEST(BackwardDifference, SecondOrderOnSine) {
    const auto [a1, a2] = sin_errors(0.02);
    const auto [b1, b2] = sin_errors(0.01);
    EXPECT_LT(a1, 2e-4);
    EXPECT_LT(a2, 1e-3);
    // Halving h divides the error by ~4: O(h^2) (Fig. 6.4).
    EXPECT_NEAR(a1 / b1, 4.0, 0.3);
    EXPECT_NEAR(a2 / b2, 4.0, 0.4);
}

TEST(BackwardDifference, StartUpUsesLowerOrder) {
    BackwardDifference bd(0.5);
    EXPECT_EQ(bd.first(), 0.0);
    bd.push(1.0);
    EXPECT_EQ(bd.first(), 0.0);  // one sample: no derivative yet (the seed's error of 1.0 at the start)
    EXPECT_EQ(bd.second(), 0.0);
    bd.push(2.0);
    EXPECT_DOUBLE_EQ(bd.first(), 2.0);  // Eq. (5.6)
    bd.push(4.0);
    EXPECT_DOUBLE_EQ(bd.first(), (3 * 4.0 - 4 * 2.0 + 1.0) / 1.0);  // Eq. (5.7)
    EXPECT_DOUBLE_EQ(bd.second(), (4.0 - 4.0 + 1.0) / 0.25);        // Eq. (5.8)
    bd.push(8.0);
    EXPECT_DOUBLE_EQ(bd.second(), (16.0 - 20.0 + 8.0 - 1.0) / 0.25);  // Eq. (5.9)
}
