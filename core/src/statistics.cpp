#include "aga/statistics.hpp"

#include <algorithm>
#include <boost/math/special_functions/beta.hpp>
#include <cmath>
#include <stdexcept>

namespace aga {

double percentile(std::vector<double> values, double p) {
    if (values.empty()) throw std::invalid_argument("percentile of no values");
    if (!(p >= 0.0 && p <= 100.0)) throw std::invalid_argument("percentile outside [0, 100]");
    std::sort(values.begin(), values.end());
    const double pos = static_cast<double>(values.size() - 1) * p / 100.0;
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, values.size() - 1);
    const double f = pos - static_cast<double>(lo);
    return values[lo] + f * (values[hi] - values[lo]);
}

std::array<double, 2> clopper_pearson(std::size_t k, std::size_t n, double confidence) {
    if (n == 0) throw std::invalid_argument("clopper_pearson: no trials");
    if (k > n) throw std::invalid_argument("clopper_pearson: more successes than trials");
    if (!(confidence > 0.0 && confidence < 1.0))
        throw std::invalid_argument("clopper_pearson: confidence outside (0, 1)");
    const double alpha = 1.0 - confidence;
    const auto kd = static_cast<double>(k), nd = static_cast<double>(n);
    // ibeta_inv(a, b, p): the x with I_x(a, b) = p, the quantile of Beta(a, b).
    const double lo = k == 0 ? 0.0 : boost::math::ibeta_inv(kd, nd - kd + 1.0, alpha / 2.0);
    const double hi = k == n ? 1.0 : boost::math::ibeta_inv(kd + 1.0, nd - kd, 1.0 - alpha / 2.0);
    return {lo, hi};
}

}  // namespace aga
