#pragma once
// The exact two-body state for the integrator and root-finding tests: mu = 1, a = 1, eccentricity
// e, from periapsis on the x axis, at time t (mean motion 1), from Kepler's equation
// M = E - e sin E solved by Newton's method to machine precision.

#include <Eigen/Dense>
#include <cmath>

namespace aga::testing {

inline Eigen::Matrix<double, 6, 1> kepler_state(double e, double t) {
    double E = t;
    for (int i = 0; i < 60; ++i) E -= (E - e * std::sin(E) - t) / (1.0 - e * std::cos(E));
    const double b = std::sqrt(1.0 - e * e), edot = 1.0 / (1.0 - e * std::cos(E));
    Eigen::Matrix<double, 6, 1> y;
    y << std::cos(E) - e, b * std::sin(E), 0.0, -std::sin(E) * edot, b * std::cos(E) * edot, 0.0;
    return y;
}

}  // namespace aga::testing
