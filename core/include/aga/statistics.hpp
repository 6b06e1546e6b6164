#pragma once
// Sample statistics of Monte Carlo results: empirical percentiles and the exact binomial
// (Clopper-Pearson) confidence interval of a success fraction.

#include <array>
#include <cstddef>
#include <vector>

namespace aga {

// The p-th percentile (p in [0, 100]) of `values` by linear interpolation between the order
// statistics: position (n - 1) p / 100 of the sorted values (Hyndman and Fan 1996, definition 7;
// numpy.percentile's default). Throws std::invalid_argument for no values or p outside [0, 100].
double percentile(std::vector<double> values, double p);

// The Clopper-Pearson ("exact") two-sided interval for the probability of success given `k`
// successes in `n` trials at `confidence` (0.95: the 2.5 % and 97.5 % bounds): the lower bound is
// the alpha/2 quantile of Beta(k, n - k + 1) (0 when k = 0), the upper the 1 - alpha/2 quantile of
// Beta(k + 1, n - k) (1 when k = n), alpha = 1 - confidence (Clopper and Pearson, Biometrika
// 26(4), 1934). Throws std::invalid_argument for n = 0, k > n or a confidence outside (0, 1).
std::array<double, 2> clopper_pearson(std::size_t k, std::size_t n, double confidence = 0.95);

}  // namespace aga
