// The Butcher tableaus (consistency conditions) and the order of each embedded pair on a Kepler
// problem, against the exact solution from Kepler's equation.
#include <gtest/gtest.h>

#include <cmath>

#include "aga/constants.hpp"
#include "aga/integrator.hpp"
#include "kepler_orbit.hpp"

using namespace aga;
using Vec6 = Eigen::Matrix<double, 6, 1>;

namespace {
const IntegratorMethod all_methods[] = {IntegratorMethod::rkf45, IntegratorMethod::rkf56,
                                        IntegratorMethod::rkf78, IntegratorMethod::rk87dp,
                                        IntegratorMethod::rk4};

Vec6 kepler(double, const Vec6& y) {
    const double r3 = std::pow(y.head<3>().squaredNorm(), 1.5);
    Vec6 d;
    d.head<3>() = y.tail<3>();
    d.tail<3>() = -y.head<3>() / r3;
    return d;
}

constexpr double ecc = 0.3, t_end = 2.0;  // mu = 1, a = 1, from periapsis; t_end away from symmetry points

Vec6 kepler_initial() {
    Vec6 y0;
    y0 << 1.0 - ecc, 0.0, 0.0, 0.0, std::sqrt((1.0 + ecc) / (1.0 - ecc)), 0.0;
    return y0;
}

// The exact state at time t (mean motion 1) from Kepler's equation M = E - e sin E.
Vec6 kepler_exact(double t) { return aga::testing::kepler_state(ecc, t); }

// Fixed steps with the given tableau from periapsis to t_end: the error against Kepler's equation.
double kepler_error(const ButcherTableau& tab, int steps) {
    const double h = t_end / steps;
    Vec6 y = kepler_initial(), y1;
    for (int i = 0; i < steps; ++i) {
        embedded_step<6>(tab, kepler, i * h, y, kepler(i * h, y), h, StepTolerance{1.0, 1.0}, y1);
        y = y1;
    }
    return (y - kepler_exact(t_end)).norm();
}

// Observed order from successive halvings: the last pair whose finer error is still well above
// rounding (1e-11 here), so the estimate is taken in the asymptotic range.
double observed_order(const ButcherTableau& tab) {
    double order = 0.0;
    for (int n = 8; n <= 4096; n *= 2) {
        const double e1 = kepler_error(tab, n), e2 = kepler_error(tab, 2 * n);
        if (e2 < 1e-11) break;
        order = std::log2(e1 / e2);
    }
    return order;
}
}  // namespace

TEST(Tableau, ConsistencyConditions) {
    for (auto m : all_methods) {
        const auto& t = butcher_tableau(m);
        double sb = 0.0, sbh = 0.0;
        for (int i = 0; i < t.stages; ++i) {
            double row = 0.0;
            for (int j = 0; j < i; ++j) row += t.a[i][j];
            EXPECT_NEAR(row, t.c[i], 1e-14) << integrator_method_name(m) << " row " << i;
            for (int j = i; j < ButcherTableau::max_stages; ++j) EXPECT_EQ(t.a[i][j], 0.0);  // explicit
            sb += t.b[i];
            sbh += t.b_hat[i];
        }
        EXPECT_NEAR(sb, 1.0, 1e-14) << integrator_method_name(m);
        EXPECT_NEAR(sbh, 1.0, 1e-14) << integrator_method_name(m);
        EXPECT_EQ(t.c[0], 0.0);
    }
}

TEST(Tableau, ErrorFallsAtTheOrderOfThePropagatedSolution) {
    for (auto m : all_methods) {
        const auto& t = butcher_tableau(m);
        EXPECT_NEAR(observed_order(t), t.order_propagated, 0.5) << integrator_method_name(m);
    }
}

TEST(Tableau, LocalErrorEstimateFallsAtTheEmbeddedOrderPlusOne) {
    // |y - yhat| over one step is the local error of the embedded formula: O(h^(q+1)).
    Vec6 y0;
    y0 << 0.7, 0.0, 0.0, 0.1, std::sqrt(1.3 / 0.7), 0.2;
    for (auto m : all_methods) {
        const auto& t = butcher_tableau(m);
        auto estimate = [&](double h) {
            Vec6 y1;
            return embedded_step<6>(t, kepler, 0.0, y0, kepler(0.0, y0), h, StepTolerance{0.0, 1.0}, y1);
        };
        const double observed = std::log2(estimate(0.05) / estimate(0.025));
        EXPECT_NEAR(observed, t.order_embedded + 1, 0.25) << integrator_method_name(m);
    }
}

TEST(Tableau, NamesRoundTrip) {
    for (auto m : all_methods) EXPECT_EQ(integrator_method_from_name(integrator_method_name(m)), m);
    EXPECT_FALSE(integrator_method_from_name("euler").has_value());
}
