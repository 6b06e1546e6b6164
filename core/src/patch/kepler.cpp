// Heliocentric and planetocentric two-body tools for leg patching: frame rotation to the
// ecliptic, classical elements and universal-variable propagation.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "aga/computation_error.hpp"
#include "aga/constants.hpp"
#include "aga/patch/patch.hpp"

namespace aga::patch {

namespace {
constexpr double two_pi = 2.0 * constants::pi;

double wrap_2pi(double a) {
    a = std::fmod(a, two_pi);
    return a < 0.0 ? a + two_pi : a;
}

// Stumpff functions C(z), S(z) (Battin 1999, Sec. 4.5); series near 0 where the closed forms
// lose all digits to cancellation.
void stumpff(double z, double& c, double& s) {
    if (std::abs(z) < 1e-3) {
        c = 0.5 - z / 24.0 + z * z / 720.0 - z * z * z / 40320.0;
        s = 1.0 / 6.0 - z / 120.0 + z * z / 5040.0 - z * z * z / 362880.0;
    } else if (z > 0.0) {
        const double q = std::sqrt(z);
        c = (1.0 - std::cos(q)) / z;
        s = (q - std::sin(q)) / (q * q * q);
    } else {
        const double q = std::sqrt(-z);
        c = (std::cosh(q) - 1.0) / (-z);
        s = (std::sinh(q) - q) / (q * q * q);
    }
}
}  // namespace

Mat3 ecliptic_from_j2000() { return rot_x(obliquity_j2000_rad); }

State rotate_state(const Mat3& c, const State& s) {
    State o;
    o.head<3>() = c * s.head<3>();
    o.tail<3>() = c * s.tail<3>();
    return o;
}

Elements elements_from_state(const State& s, double mu) {
    const Vec3 r = s.head<3>(), v = s.tail<3>();
    const double rn = r.norm();
    const Vec3 h = r.cross(v);
    const Vec3 ev = v.cross(h) / mu - r / rn;
    Elements el;
    const double energy = 0.5 * v.squaredNorm() - mu / rn;
    el.sma_m = -mu / (2.0 * energy);
    el.eccentricity = ev.norm();
    el.inclination_rad = std::atan2(std::hypot(h.x(), h.y()), h.z());
    const Vec3 n(-h.y(), h.x(), 0.0);  // node vector z x h
    const bool equatorial = n.norm() < 1e-12 * h.norm();
    el.raan_rad = equatorial ? 0.0 : wrap_2pi(std::atan2(n.y(), n.x()));
    // Angles measured in the orbit plane with atan2 (robust near 0 and pi).
    const Vec3 nh = equatorial ? Vec3(1.0, 0.0, 0.0) : Vec3(n.normalized());
    const Vec3 hh = h.normalized();
    const Vec3 m = hh.cross(nh);
    if (el.eccentricity > 1e-12) el.arg_periapsis_rad = wrap_2pi(std::atan2(ev.dot(m), ev.dot(nh)));
    const double u = std::atan2(r.dot(m), r.dot(nh));  // argument of latitude
    el.true_anomaly_rad = wrap_2pi(u - el.arg_periapsis_rad);
    return el;
}

State propagate_kepler(const State& s, double mu, double dt) {
    if (dt == 0.0) return s;
    const Vec3 r0 = s.head<3>(), v0 = s.tail<3>();
    const double rn0 = r0.norm();
    const double sqmu = std::sqrt(mu);
    const double rv = r0.dot(v0) / sqmu;                     // r0 . v0 / sqrt(mu)
    const double alpha = 2.0 / rn0 - v0.squaredNorm() / mu;  // 1 / a
    // Initial guesses of Vallado (2013), Alg. 8.
    double chi;
    if (alpha > 1e-12) {
        chi = sqmu * dt * alpha;
    } else if (alpha < -1e-12) {
        const double a = 1.0 / alpha;
        const double sg = dt > 0 ? 1.0 : -1.0;
        const double arg =
            -2.0 * mu * alpha * dt / (r0.dot(v0) + sg * std::sqrt(-mu * a) * (1.0 - rn0 * alpha));
        chi = arg > 0.0 ? sg * std::sqrt(-a) * std::log(arg) : sqmu * dt / rn0;
    } else {
        chi = sqmu * dt / rn0;
    }
    double c = 0.5, st = 1.0 / 6.0, rn = rn0;
    bool converged = false;
    // F(chi) = sqrt(mu) t(chi) - sqrt(mu) dt increases with chi (dF/dchi = r > 0), so every point
    // evaluated narrows a bracket of the root: F(0) = -sqrt(mu) dt. Newton alone can be thrown
    // far off where r changes fast along the arc (an eccentric ellipse over much of its period:
    // an iterate of 1e14 from a root of 1e6); a Newton step that leaves the bracket is replaced
    // by its midpoint, so the iteration always converges and is unchanged where Newton stays in.
    double lo = dt > 0 ? 0.0 : -std::numeric_limits<double>::infinity();
    double hi = dt > 0 ? std::numeric_limits<double>::infinity() : 0.0;
    for (int it = 0; it < 200; ++it) {
        const double z = alpha * chi * chi;
        stumpff(z, c, st);
        const double chi2 = chi * chi;
        rn = chi2 * c + rv * chi * (1.0 - z * st) + rn0 * (1.0 - z * c);
        const double f = rv * chi2 * c + (1.0 - alpha * rn0) * chi2 * chi * st + rn0 * chi - sqmu * dt;
        const double step = f / rn;
        const double next = chi - step;
        // Converged when the step is at rounding level of chi or the residual at that of sqrt(mu) dt
        // (tested before the bracket, so that a converging Newton sequence is left as it is).
        if (std::abs(step) <= 1e-12 * std::max(1.0, std::abs(next)) ||
            std::abs(f) <= 1e-14 * sqmu * std::abs(dt)) {
            chi = next;
            converged = true;
            break;
        }
        (f < 0.0 ? lo : hi) = chi;
        if ((next <= lo || next >= hi) && std::isfinite(lo) && std::isfinite(hi)) {
            const double mid = 0.5 * (lo + hi);
            if (std::abs(hi - lo) <= 1e-12 * std::max(1.0, std::abs(mid))) {
                chi = mid;
                converged = true;
                break;
            }
            chi = mid;
        } else {
            chi = next;
        }
    }
    if (!converged) throw ComputationError("propagate_kepler: universal-variable iteration did not converge");
    const double z = alpha * chi * chi;
    stumpff(z, c, st);
    const double chi2 = chi * chi;
    const double f = 1.0 - chi2 / rn0 * c;
    const double g = dt - chi2 * chi * st / sqmu;
    const Vec3 r = f * r0 + g * v0;
    const double r1 = r.norm();
    const double fd = sqmu / (r1 * rn0) * chi * (z * st - 1.0);
    const double gd = 1.0 - chi2 / r1 * c;
    State o;
    o.head<3>() = r;
    o.tail<3>() = fd * r0 + gd * v0;
    return o;
}

double hyperbolic_time_from_periapsis(double mu, double v_inf, double rp, double r, bool incoming) {
    if (r < rp) throw std::invalid_argument("hyperbolic_time_from_periapsis: radius below periapsis");
    const double a = -mu / (v_inf * v_inf);
    const double e = 1.0 + rp * v_inf * v_inf / mu;
    // r = a (1 - e cosh H); Kepler's hyperbolic equation M = e sinh H - H (Battin 1999, Sec. 4.4).
    const double ch = std::max(1.0, (1.0 - r / a) / e);
    const double hh = std::acosh(ch);
    const double t = (e * std::sinh(hh) - hh) * std::sqrt(-a * a * a / mu);
    return incoming ? -t : t;
}

}  // namespace aga::patch

namespace aga::patch {

OnwardResult onward_closest_approach(const State& s0, double mu_sun, const std::function<State(double)>& body,
                                     double t_max_s, double soi_m, std::size_t samples) {
    if (!(t_max_s > 0.0) || samples < 3)
        throw std::invalid_argument("onward: need t_max > 0 and at least 3 samples");
    auto rel = [&](double t) -> State { return propagate_kepler(s0, mu_sun, t) - body(t); };
    auto dist = [&](double t) { return rel(t).head<3>().norm(); };
    const double h = t_max_s / static_cast<double>(samples - 1);
    std::vector<double> d(samples);
    for (std::size_t k = 0; k < samples; ++k) d[k] = dist(h * static_cast<double>(k));
    std::size_t kmin = 0;
    for (std::size_t k = 1; k < samples; ++k)
        if (d[k] < d[kmin]) kmin = k;
    // Golden-section refinement on [t_(k-1), t_(k+1)] (the distance is unimodal there for a grid
    // much finer than the synodic period).
    double a = h * static_cast<double>(kmin == 0 ? 0 : kmin - 1);
    double b = h * static_cast<double>(std::min(kmin + 1, samples - 1));
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - g * (b - a), e = a + g * (b - a), fc = dist(c), fe = dist(e);
    for (int it = 0; it < 200 && b - a > 1e-3; ++it) {
        if (fc < fe) {
            b = e, e = c, fe = fc;
            c = b - g * (b - a), fc = dist(c);
        } else {
            a = c, c = e, fc = fe;
            e = a + g * (b - a), fe = dist(e);
        }
    }
    OnwardResult out;
    out.closest_time_s = 0.5 * (a + b);
    const State rc = rel(out.closest_time_s);
    out.closest_distance_m = rc.head<3>().norm();
    out.relative_speed_mps = rc.tail<3>().norm();
    if (out.closest_distance_m <= soi_m) {
        out.enters_soi = true;
        double lo = 0.0, hi = out.closest_time_s;
        if (d[0] > soi_m) {
            // The first grid interval that crosses the sphere, then bisection in it.
            for (std::size_t k = 1; k < samples && h * static_cast<double>(k) <= out.closest_time_s; ++k)
                if (d[k] <= soi_m) {
                    lo = h * static_cast<double>(k - 1), hi = h * static_cast<double>(k);
                    break;
                }
            for (int it = 0; it < 100 && hi - lo > 1e-3; ++it) {
                const double m = 0.5 * (lo + hi);
                (dist(m) > soi_m ? lo : hi) = m;
            }
            out.soi_entry_time_s = hi;
        } else {
            out.soi_entry_time_s = 0.0;  // already inside at t = 0
        }
        out.relative_state_at_soi = rel(out.soi_entry_time_s);
    }
    return out;
}

}  // namespace aga::patch
