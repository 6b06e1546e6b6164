// Percentiles and the Clopper-Pearson interval (aga/statistics.hpp), against values computed
// another way: the interval's defining binomial tail probabilities, its closed forms at k = 0 and
// k = n, and R's binom.test; percentiles against hand-computed numpy.percentile values.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "aga/statistics.hpp"

namespace {

// P(X >= k) for X ~ Binomial(n, p), summed term by term in logs (no incomplete beta involved).
double upper_tail(std::size_t k, std::size_t n, double p) {
    double s = 0.0;
    for (std::size_t j = k; j <= n; ++j) {
        const auto jd = static_cast<double>(j), nd = static_cast<double>(n);
        s += std::exp(std::lgamma(nd + 1) - std::lgamma(jd + 1) - std::lgamma(nd - jd + 1) +
                      jd * std::log(p) + (nd - jd) * std::log1p(-p));
    }
    return s;
}

double lower_tail(std::size_t k, std::size_t n, double p) {
    return k + 1 > n ? 1.0 : 1.0 - upper_tail(k + 1, n, p);
}

}  // namespace

TEST(Statistics, PercentileInterpolatesBetweenOrderStatistics) {
    // numpy.percentile([15, 20, 35, 40, 50], 40) = 29: position 1.6 between 20 and 35.
    EXPECT_DOUBLE_EQ(aga::percentile({50, 15, 40, 20, 35}, 40), 29.0);
    EXPECT_DOUBLE_EQ(aga::percentile({4, 1, 3, 2}, 99), 3.97);
    EXPECT_DOUBLE_EQ(aga::percentile({4, 1, 3, 2}, 0), 1.0);
    EXPECT_DOUBLE_EQ(aga::percentile({4, 1, 3, 2}, 100), 4.0);
    EXPECT_DOUBLE_EQ(aga::percentile({7}, 99), 7.0);
    EXPECT_THROW(aga::percentile({}, 50), std::invalid_argument);
    EXPECT_THROW(aga::percentile({1.0}, 101), std::invalid_argument);
}

TEST(Statistics, ClopperPearsonMatchesRBinomTest) {
    // binom.test(5, 10)$conf.int in R: 0.1870860 0.8129140.
    const auto ci = aga::clopper_pearson(5, 10);
    EXPECT_NEAR(ci[0], 0.1870860, 5e-8);
    EXPECT_NEAR(ci[1], 0.8129140, 5e-8);
}

TEST(Statistics, ClopperPearsonClosedFormsAtTheEnds) {
    // k = 0: P(X = 0) = (1 - p)^n = 0.025 at the upper bound; k = n: p^n = 0.025 at the lower.
    for (std::size_t n : {1u, 10u, 40u, 1000u}) {
        const auto none = aga::clopper_pearson(0, n);
        EXPECT_EQ(none[0], 0.0);
        EXPECT_NEAR(none[1], 1.0 - std::pow(0.025, 1.0 / static_cast<double>(n)), 1e-12) << n;
        const auto all = aga::clopper_pearson(n, n);
        EXPECT_NEAR(all[0], std::pow(0.025, 1.0 / static_cast<double>(n)), 1e-12) << n;
        EXPECT_EQ(all[1], 1.0);
    }
    // 1,000 of 1,000: the 95 % lower bound is 0.99632, so "at least 99 %" is shown by 1,000 successes.
    EXPECT_NEAR(aga::clopper_pearson(1000, 1000)[0], 0.996318, 1e-6);
}

TEST(Statistics, ClopperPearsonBoundsHaveTheirTailProbabilities) {
    // The defining property: P(X >= k; p_lo) = alpha/2 and P(X <= k; p_hi) = alpha/2.
    for (const auto& [k, n] : {std::pair<std::size_t, std::size_t>{1, 10},
                               {3, 7},
                               {990, 1000},
                               {998, 1000},
                               {500, 1000},
                               {12, 40}}) {
        for (double conf : {0.95, 0.99}) {
            const auto ci = aga::clopper_pearson(k, n, conf);
            const double a2 = (1.0 - conf) / 2.0;
            EXPECT_NEAR(upper_tail(k, n, ci[0]), a2, 1e-9) << k << "/" << n;
            EXPECT_NEAR(lower_tail(k, n, ci[1]), a2, 1e-9) << k << "/" << n;
            EXPECT_LT(ci[0], static_cast<double>(k) / static_cast<double>(n));
            EXPECT_GT(ci[1], static_cast<double>(k) / static_cast<double>(n));
        }
    }
    EXPECT_THROW(aga::clopper_pearson(0, 0), std::invalid_argument);
    EXPECT_THROW(aga::clopper_pearson(3, 2), std::invalid_argument);
    EXPECT_THROW(aga::clopper_pearson(1, 2, 1.0), std::invalid_argument);
}
