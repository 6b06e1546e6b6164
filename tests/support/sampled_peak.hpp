#pragma once
// How far the largest of a pass's samples can fall below the maximum of the sampled quantity: the
// tests that compare a maximum taken from samples with one located on the steps' interpolants
// bound their difference by it.

#include <cstddef>
#include <vector>

namespace aga::test {

struct SampledPeak {
    double value = 0.0;       // the largest sample
    double miss_bound = 0.0;  // the most the maximum of f can stand above it (see sampled_peak)
};

// The largest of the samples y[i] = f(t0 + i h) of a smooth f with one maximum inside them, and
// the most f's maximum can stand above it. Near its maximum t* f is the parabola
// f(t*) - f''(t*) (t - t*)^2 / 2, whose curvature the second difference D = y0 - 2 y1 + y2 around
// the largest sample y1 gives as f'' = D / h^2. The largest sample is the one nearest t*: were t*
// more than h/2 from it, a neighbour would be nearer and larger. So the maximum stands above it
// by |f''| (t* - t1)^2 / 2 <= |f''| (h/2)^2 / 2 = |D| / 8, the equality for a maximum midway
// between two samples (the parabola's vertex through the three, (y2 - y0)^2 / (8 |D|), is where
// it actually is, which is at most this as |y2 - y0| <= |D| when y1 is the largest). What the
// parabola leaves out is f''' h^3, a factor h / T below this for a peak of width T. A largest
// sample at either end has no second difference: no bound (0).
inline SampledPeak sampled_peak(const std::vector<double>& y) {
    SampledPeak p;
    if (y.empty()) return p;
    std::size_t best = 0;
    for (std::size_t i = 1; i < y.size(); ++i)
        if (y[i] > y[best]) best = i;
    p.value = y[best];
    if (best == 0 || best + 1 >= y.size()) return p;
    const double d = y[best - 1] - 2.0 * y[best] + y[best + 1];
    p.miss_bound = d < 0.0 ? -d / 8.0 : 0.0;
    return p;
}

}  // namespace aga::test
