#pragma once
// Embedded Runge-Kutta pairs of Section 5.1 (the seed's Table 5.1 trade-off): RKF4(5), RKF5(6),
// RKF7(8) (Fehlberg, 1968/1969) and RK8(7) Dormand-Prince (Prince and Dormand, 1981), from their
// Butcher tableaus, and the classical fourth-order Runge-Kutta method (Kutta, 1901) with a
// third-order estimate from its end derivative (RK4(3), first same as last). The step is
// fixed-size Eigen, so a step allocates nothing.

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace aga {

enum class IntegratorMethod { rkf45, rkf56, rkf78, rk87dp, rk4 };

std::optional<IntegratorMethod> integrator_method_from_name(std::string_view name);
std::string integrator_method_name(IntegratorMethod m);

struct ButcherTableau {
    static constexpr int max_stages = 13;
    int stages = 0;
    int order_propagated = 0;  // order of the solution carried forward (local extrapolation)
    int order_embedded = 0;    // order of the error-estimating solution
    // First same as last: the last stage is at c = 1 with a-row = b, i.e. the derivative at the
    // step's end (t + h, y_out), which the caller may take as the next point's (embedded_step's
    // `f_last`).
    bool fsal = false;
    std::array<double, max_stages> c{};
    std::array<std::array<double, max_stages>, max_stages> a{};
    std::array<double, max_stages> b{};      // propagated solution
    std::array<double, max_stages> b_hat{};  // embedded solution
};

const ButcherTableau& butcher_tableau(IntegratorMethod m);

struct StepTolerance {
    double relative = 1e-10;
    double absolute = 1e-10;
};

// One embedded step of size h from (t, y) with k1 = f(t, y) given (c_1 = 0 in every tableau, so the
// first stage is shared by retries of a rejected step): returns the propagated solution and the
// scaled error norm max_i |y_i - yhat_i| / (atol + rtol max(|y0_i|, |y1_i|)) (accept when <= 1).
// With an FSAL tableau the last stage is evaluated by `f_last` (at t + h and a state equal to
// y_out bit for bit, the same sums in the same order), so that the caller can keep what it
// computes there.
namespace detail {
// embedded_step with the stage count S known at compile time: the loops over the stages unroll
// (the same terms in the same order as a loop over tab.stages, so the same numbers).
template <int S, int N, class F, class FLast>
double embedded_step_s(const ButcherTableau& tab, F&& f, FLast&& f_last, double t,
                       const Eigen::Matrix<double, N, 1>& y, const Eigen::Matrix<double, N, 1>& k1, double h,
                       const StepTolerance& tol, Eigen::Matrix<double, N, 1>& y_out) {
    using Vec = Eigen::Matrix<double, N, 1>;
    std::array<Vec, S> k;
    k[0] = k1;
    for (int s = 1; s < S; ++s) {
        Vec ys = y;
        for (int j = 0; j < s; ++j)
            if (tab.a[s][j] != 0.0) ys.noalias() += (h * tab.a[s][j]) * k[j];
        if (tab.fsal && s == S - 1)
            k[s] = f_last(t + tab.c[s] * h, ys);
        else
            k[s] = f(t + tab.c[s] * h, ys);
    }
    Vec delta = Vec::Zero();
    y_out = y;
    for (int s = 0; s < S; ++s) {
        if (tab.b[s] != 0.0) y_out.noalias() += (h * tab.b[s]) * k[s];
        const double db = tab.b[s] - tab.b_hat[s];
        if (db != 0.0) delta.noalias() += (h * db) * k[s];
    }
    double err = 0.0;
    for (int i = 0; i < N; ++i) {
        const double scale = tol.absolute + tol.relative * std::max(std::abs(y[i]), std::abs(y_out[i]));
        err = std::max(err, std::abs(delta[i]) / scale);
    }
    return err;
}
}  // namespace detail

template <int N, class F, class FLast>
double embedded_step(const ButcherTableau& tab, F&& f, FLast&& f_last, double t,
                     const Eigen::Matrix<double, N, 1>& y, const Eigen::Matrix<double, N, 1>& k1, double h,
                     const StepTolerance& tol, Eigen::Matrix<double, N, 1>& y_out) {
    switch (tab.stages) {
        case 5:
            return detail::embedded_step_s<5>(tab, f, f_last, t, y, k1, h, tol, y_out);
        case 6:
            return detail::embedded_step_s<6>(tab, f, f_last, t, y, k1, h, tol, y_out);
        case 8:
            return detail::embedded_step_s<8>(tab, f, f_last, t, y, k1, h, tol, y_out);
        case 13:
            return detail::embedded_step_s<13>(tab, f, f_last, t, y, k1, h, tol, y_out);
        default:
            throw std::logic_error("embedded_step: no tableau has " + std::to_string(tab.stages) + " stages");
    }
}

template <int N, class F>
double embedded_step(const ButcherTableau& tab, F&& f, double t, const Eigen::Matrix<double, N, 1>& y,
                     const Eigen::Matrix<double, N, 1>& k1, double h, const StepTolerance& tol,
                     Eigen::Matrix<double, N, 1>& y_out) {
    return embedded_step<N>(tab, f, f, t, y, k1, h, tol, y_out);
}

// Step-size factor after a step with error norm err (elementary controller, safety 0.9).
inline double step_factor(const ButcherTableau& tab, double err) {
    if (err <= 0.0) return 4.0;
    const double f = 0.9 * std::pow(err, -1.0 / (std::min(tab.order_propagated, tab.order_embedded) + 1.0));
    return std::clamp(f, 0.2, 4.0);
}

}  // namespace aga
