#pragma once
// Shape-preserving piecewise-cubic Hermite interpolation (Section 5.2, Eqs. 5.2-5.4) and the
// backward-difference derivatives of Section 5.3 (Eqs. 5.6-5.9) that the guidance uses on the
// history of a signal sampled once per guidance interval.

#include <array>
#include <cstddef>
#include <vector>

namespace aga::guidance {

// Interpolant through (x_i, y_i), x strictly increasing, at least 2 points. Slopes: zero at a
// local extremum, the weighted harmonic mean of Eq. (5.3) between same-signed divided differences,
// and the one-sided three-point formula of Eq. (5.4) with its shape-preserving limits at the ends.
// Outside [x_0, x_{n-1}] the end values are held (a node profile does not extrapolate).
class HermiteSpline {
public:
    HermiteSpline() = default;
    // Throws std::invalid_argument when sizes differ, n < 2, or x is not strictly increasing.
    HermiteSpline(std::vector<double> x, std::vector<double> y);

    double operator()(double x) const;
    double derivative(double x) const;
    const std::vector<double>& x() const { return m_x; }
    const std::vector<double>& y() const { return m_y; }
    const std::vector<double>& slopes() const { return m_d; }
    bool empty() const { return m_x.empty(); }

private:
    std::size_t interval(double x) const;
    std::vector<double> m_x, m_y, m_d;
};

// Derivatives of a uniformly sampled signal from its newest values (step h). Until enough
// samples exist the lower-order formulas are used (Eq. 5.6 for f', Eq. 5.8 for f''); with a
// single sample both derivatives are zero, as in the seed's Fig. 6.4.
class BackwardDifference {
public:
    explicit BackwardDifference(double step = 1.0) : m_h(step) {}
    void push(double value);
    void reset() { m_count = 0; }
    std::size_t size() const { return m_count < 4 ? m_count : 4; }
    double value() const { return m_f[0]; }
    double first() const;   // Eq. (5.7), O(h^2); Eq. (5.6) with two samples
    double second() const;  // Eq. (5.9), O(h^2); Eq. (5.8) with three samples

private:
    double m_h;
    std::array<double, 4> m_f{};  // m_f[k] = f(x - k h)
    std::size_t m_count = 0;
};

}  // namespace aga::guidance
