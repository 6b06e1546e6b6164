#include "aga/guidance/interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace aga::guidance {

namespace {

double sign(double v) { return (v > 0.0) - (v < 0.0); }

// Eq. (5.4) with the shape-preserving limits of Section 5.2 for an end point: h1, d1 the first
// interval next to the end, h2, d2 the one after it.
double end_slope(double h1, double h2, double del1, double del2) {
    const double d = ((2.0 * h1 + h2) * del1 - h1 * del2) / (h1 + h2);
    if (sign(d) != sign(del1)) return 0.0;
    if (sign(del1) != sign(del2) && std::abs(d) > std::abs(3.0 * del1)) return 3.0 * del1;
    return d;
}

}  // namespace

HermiteSpline::HermiteSpline(std::vector<double> x, std::vector<double> y)
    : m_x(std::move(x)), m_y(std::move(y)) {
    const std::size_t n = m_x.size();
    if (n != m_y.size()) throw std::invalid_argument("HermiteSpline: x and y differ in length");
    if (n < 2) throw std::invalid_argument("HermiteSpline: needs at least 2 points");
    for (std::size_t i = 0; i + 1 < n; ++i)
        if (!(m_x[i + 1] > m_x[i]))
            throw std::invalid_argument("HermiteSpline: x must be strictly increasing");
    std::vector<double> h(n - 1), del(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i) {
        h[i] = m_x[i + 1] - m_x[i];
        del[i] = (m_y[i + 1] - m_y[i]) / h[i];  // divided difference, Section 5.2
    }
    m_d.assign(n, 0.0);
    if (n == 2) {
        m_d[0] = m_d[1] = del[0];  // a straight line
        return;
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
        // A change of sign (or a flat interval) marks a local extremum: zero slope keeps the
        // interpolant within the data. Otherwise the weighted harmonic mean of Eq. (5.3).
        if (del[i - 1] * del[i] <= 0.0) continue;
        const double w1 = 2.0 * h[i] + h[i - 1], w2 = h[i] + 2.0 * h[i - 1];
        m_d[i] = (w1 + w2) / (w1 / del[i - 1] + w2 / del[i]);
    }
    m_d[0] = end_slope(h[0], h[1], del[0], del[1]);
    m_d[n - 1] = end_slope(h[n - 2], h[n - 3], del[n - 2], del[n - 3]);
}

std::size_t HermiteSpline::interval(double x) const {
    const auto it = std::upper_bound(m_x.begin(), m_x.end(), x);
    const std::size_t k = static_cast<std::size_t>(it - m_x.begin());
    return std::clamp<std::size_t>(k == 0 ? 0 : k - 1, 0, m_x.size() - 2);
}

double HermiteSpline::operator()(double x) const {
    if (m_x.empty()) return 0.0;
    if (x <= m_x.front()) return m_y.front();
    if (x >= m_x.back()) return m_y.back();
    const std::size_t i = interval(x);
    const double h = m_x[i + 1] - m_x[i], s = x - m_x[i];
    // Eq. (5.2) in the local variable s = x - x_i (the extracted text lost the s in 3 h s^2).
    const double h2 = h * h, h3 = h2 * h;
    return (3.0 * h * s * s - 2.0 * s * s * s) / h3 * m_y[i + 1] +
           (h3 - 3.0 * h * s * s + 2.0 * s * s * s) / h3 * m_y[i] + s * s * (s - h) / h2 * m_d[i + 1] +
           s * (s - h) * (s - h) / h2 * m_d[i];
}

double HermiteSpline::derivative(double x) const {
    if (m_x.empty() || x < m_x.front() || x > m_x.back()) return 0.0;
    const std::size_t i = interval(x);
    const double h = m_x[i + 1] - m_x[i], s = x - m_x[i];
    const double h2 = h * h, h3 = h2 * h;
    return (6.0 * h * s - 6.0 * s * s) / h3 * (m_y[i + 1] - m_y[i]) +
           (3.0 * s * s - 2.0 * s * h) / h2 * m_d[i + 1] + (3.0 * s * s - 4.0 * s * h + h2) / h2 * m_d[i];
}

void BackwardDifference::push(double value) {
    for (std::size_t k = 3; k > 0; --k) m_f[k] = m_f[k - 1];
    m_f[0] = value;
    ++m_count;
}

double BackwardDifference::first() const {
    const std::size_t n = size();
    if (n < 2) return 0.0;
    if (n == 2) return (m_f[0] - m_f[1]) / m_h;                   // Eq. (5.6)
    return (3.0 * m_f[0] - 4.0 * m_f[1] + m_f[2]) / (2.0 * m_h);  // Eq. (5.7)
}

double BackwardDifference::second() const {
    const std::size_t n = size();
    if (n < 3) return 0.0;
    if (n == 3) return (m_f[0] - 2.0 * m_f[1] + m_f[2]) / (m_h * m_h);  // Eq. (5.8)
    // Eq. (5.9); the extracted text shows a leading 1, but the weights of a difference must sum to
    // zero and only 2 gives f'' to O(h^2).
    return (2.0 * m_f[0] - 5.0 * m_f[1] + 4.0 * m_f[2] - m_f[3]) / (m_h * m_h);
}

}  // namespace aga::guidance
