// Lambert's problem by Izzo's algorithm: D. Izzo, "Revisiting Lambert's problem", Celestial
// Mechanics and Dynamical Astronomy 121 (2015) 1-15. Equation numbers refer to that paper.
#include <cmath>
#include <stdexcept>

#include "aga/constants.hpp"
#include "aga/patch/patch.hpp"

namespace aga::patch {

namespace {
constexpr double pi = constants::pi;

// Gauss' hypergeometric function 2F1(3, 1; 5/2; z) by its series (Battin's form of T near x = 1).
double hypergeometric_f(double z, double tol) {
    double sj = 1.0, cj = 1.0, err = 1.0;
    for (int j = 0; err > tol && j < 1000; ++j) {
        const double cj1 = cj * (3.0 + j) * (1.0 + j) / (2.5 + j) * z / (j + 1.0);
        sj += cj1;
        err = std::abs(cj1);
        cj = cj1;
    }
    return sj;
}

struct Tof {
    double lambda;
    // Non-dimensional time of flight T(x) for N revolutions: Lagrange's form near x = 1 (where the
    // general one cancels), Battin's series very close to it, else Eq. (18) (Sec. 2.2).
    double operator()(double x, int n) const {
        const double battin = 0.01, lagrange = 0.2;
        const double dist = std::abs(x - 1.0);
        if (dist < lagrange && dist > battin) {
            const double a = 1.0 / (1.0 - x * x);
            if (a > 0.0) {
                const double alfa = 2.0 * std::acos(x);
                double beta = 2.0 * std::asin(std::sqrt(lambda * lambda / a));
                if (lambda < 0.0) beta = -beta;
                return a * std::sqrt(a) * ((alfa - std::sin(alfa)) - (beta - std::sin(beta)) + 2.0 * pi * n) /
                       2.0;
            }
            const double alfa = 2.0 * std::acosh(x);
            double beta = 2.0 * std::asinh(std::sqrt(-lambda * lambda / a));
            if (lambda < 0.0) beta = -beta;
            return -a * std::sqrt(-a) * ((beta - std::sinh(beta)) - (alfa - std::sinh(alfa))) / 2.0;
        }
        const double k = lambda * lambda;
        const double e = x * x - 1.0;
        const double rho = std::abs(e);
        const double z = std::sqrt(1.0 + k * e);
        if (dist < battin) {
            const double eta = z - lambda * x;
            const double s1 = 0.5 * (1.0 - lambda - x * eta);
            const double q = 4.0 / 3.0 * hypergeometric_f(s1, 1e-11);
            return (eta * eta * eta * q + 4.0 * lambda * eta) / 2.0 + n * pi / std::pow(rho, 1.5);
        }
        const double y = std::sqrt(rho);
        const double g = x * z - lambda * e;
        double d;
        if (e < 0.0) {
            d = n * pi + std::acos(g);
        } else {
            const double f = y * (z - lambda * x);
            d = std::log(f + g);
        }
        return (x - lambda * z - d / y) / e;
    }
    // Derivatives of T with respect to x, Eq. (22).
    void derivatives(double x, double t, double& d1, double& d2, double& d3) const {
        const double l2 = lambda * lambda, l3 = l2 * lambda;
        const double umx2 = 1.0 - x * x;
        const double y = std::sqrt(1.0 - l2 * umx2);
        const double y2 = y * y, y3 = y2 * y;
        d1 = 1.0 / umx2 * (3.0 * t * x - 2.0 + 2.0 * l3 * x / y);
        d2 = 1.0 / umx2 * (3.0 * t + 5.0 * x * d1 + 2.0 * (1.0 - l2) * l3 / y3);
        d3 = 1.0 / umx2 * (7.0 * x * d2 + 8.0 * d1 - 6.0 * (1.0 - l2) * l2 * l3 * x / (y3 * y2));
    }
};

// Householder's third-order iteration on T(x) = T* (Sec. 3).
double householder(const Tof& tof, double t_target, double x0, int n, double eps, int max_iter,
                   int& iterations) {
    double err = 1.0, xnew = x0;
    int it = 0;
    while (err > eps && it < max_iter) {
        const double t = tof(x0, n);
        double d1, d2, d3;
        tof.derivatives(x0, t, d1, d2, d3);
        const double delta = t - t_target;
        const double d12 = d1 * d1;
        xnew = x0 - delta * (d12 - delta * d2 / 2.0) / (d1 * (d12 - delta * d2) + d3 * delta * delta / 6.0);
        err = std::abs(x0 - xnew);
        x0 = xnew;
        ++it;
    }
    iterations = it;
    return xnew;
}
}  // namespace

std::vector<LambertSolution> solve_lambert(const Vec3& r1v, const Vec3& r2v, double tof_s, double mu,
                                           bool retrograde, int max_revolutions) {
    if (!(tof_s > 0.0)) throw std::invalid_argument("solve_lambert: the time of flight must be positive");
    if (!(mu > 0.0)) throw std::invalid_argument("solve_lambert: mu must be positive");
    const double c = (r2v - r1v).norm();
    const double r1 = r1v.norm(), r2 = r2v.norm();
    if (r1 == 0.0 || r2 == 0.0 || c == 0.0)
        throw std::invalid_argument("solve_lambert: degenerate positions");
    const double s = (c + r1 + r2) / 2.0;
    const Vec3 ir1 = r1v / r1, ir2 = r2v / r2;
    Vec3 ih = ir1.cross(ir2);
    if (ih.norm() < 1e-12)
        throw std::invalid_argument(
            "solve_lambert: the positions are collinear; the transfer plane is undefined");
    ih.normalize();
    // Eq. (5)-(6): lambda and the tangential unit vectors, with the sign chosen so that the
    // transfer is prograde (about +Z) unless retrograde is asked for.
    double lambda = std::sqrt(std::max(0.0, 1.0 - c / s));
    Vec3 it1, it2;
    if (ih.z() < 0.0) {
        lambda = -lambda;
        it1 = ir1.cross(ih);
        it2 = ir2.cross(ih);
    } else {
        it1 = ih.cross(ir1);
        it2 = ih.cross(ir2);
    }
    it1.normalize();
    it2.normalize();
    if (retrograde) {
        lambda = -lambda;
        it1 = -it1;
        it2 = -it2;
    }
    const double t = std::sqrt(2.0 * mu / (s * s * s)) * tof_s;  // Eq. (7)
    const Tof tof{lambda};

    // Maximum number of revolutions for this T (Sec. 2.3): T_min(N) by Halley's method.
    int n_max = static_cast<int>(t / pi);
    const double t00 = std::acos(lambda) + lambda * std::sqrt(1.0 - lambda * lambda);
    const double t0 = t00 + n_max * pi;
    const double t1 = 2.0 / 3.0 * (1.0 - lambda * lambda * lambda);
    if (n_max > 0 && t < t0) {
        double x_old = 0.0, t_min = t0, err = 1.0;
        for (int it = 0; err > 1e-13 && it < 12; ++it) {
            double d1, d2, d3;
            tof.derivatives(x_old, t_min, d1, d2, d3);
            if (d1 != 0.0) {
                const double x_new = x_old - d1 * d2 / (d2 * d2 - d1 * d3 / 2.0);
                err = std::abs(x_old - x_new);
                x_old = x_new;
            }
            t_min = tof(x_old, n_max);
        }
        if (t_min > t) --n_max;
    }
    n_max = std::min(n_max, std::max(0, max_revolutions));

    std::vector<double> xs;
    std::vector<int> ns, iters;
    // Single revolution: initial guess of Eq. (30).
    {
        double x0;
        if (t >= t00)
            x0 = -(t - t00) / (t - t00 + 4.0);
        else if (t <= t1)
            x0 = t1 * (t1 - t) / (2.0 / 5.0 * (1.0 - std::pow(lambda, 5)) * t) + 1.0;
        else
            x0 = std::pow(t / t00, 0.69314718055994529 / std::log(t1 / t00)) - 1.0;
        int it = 0;
        xs.push_back(householder(tof, t, x0, 0, 1e-5, 15, it));
        // One more pass at a tight tolerance: the first is the paper's, the second polishes.
        int it2 = 0;
        xs.back() = householder(tof, t, xs.back(), 0, 1e-13, 15, it2);
        ns.push_back(0);
        iters.push_back(it + it2);
    }
    // Multiple revolutions: the left and right branches, initial guesses of Eq. (31).
    for (int n = 1; n <= n_max; ++n) {
        for (int side = 0; side < 2; ++side) {
            double tmp = side == 0 ? std::pow((n * pi + pi) / (8.0 * t), 2.0 / 3.0)
                                   : std::pow((8.0 * t) / (n * pi), 2.0 / 3.0);
            double x0 = (tmp - 1.0) / (tmp + 1.0);
            int it = 0;
            xs.push_back(householder(tof, t, x0, n, 1e-13, 25, it));
            ns.push_back(n);
            iters.push_back(it);
        }
    }

    // Velocities, Algorithm 1 (Sec. 4).
    const double gamma = std::sqrt(mu * s / 2.0);
    const double rho = (r1 - r2) / c;
    const double sigma = std::sqrt(std::max(0.0, 1.0 - rho * rho));
    std::vector<LambertSolution> out;
    for (std::size_t i = 0; i < xs.size(); ++i) {
        const double x = xs[i];
        if (!std::isfinite(x)) continue;
        const double y = std::sqrt(1.0 - lambda * lambda + lambda * lambda * x * x);
        const double vr1 = gamma * ((lambda * y - x) - rho * (lambda * y + x)) / r1;
        const double vr2 = -gamma * ((lambda * y - x) + rho * (lambda * y + x)) / r2;
        const double vt = gamma * sigma * (y + lambda * x);
        LambertSolution sol;
        sol.revolutions = ns[i];
        sol.iterations = iters[i];
        sol.v1_mps = vr1 * ir1 + vt / r1 * it1;
        sol.v2_mps = vr2 * ir2 + vt / r2 * it2;
        out.push_back(sol);
    }
    return out;
}

}  // namespace aga::patch
