#pragma once
// A peer of a constant-bank `simulate` pass written plainly with Boost.odeint, so that the
// project's speed and accuracy can be stated against a C++ code on the same equations: point mass
// and J2 (docs/models.md, Eqs. 3.2 and 3.4), an exponential atmosphere rotating with the body
// (Eq. 3.13, airspeed Eq. 2.19), lift and drag with constant coefficients along the frame of
// Eq. 2.13 turned by the bank angle (Eqs. 2.8, 2.11, 2.12). Nothing here calls the project: the
// model is plain doubles filled by the caller, the state a std::array.
//
// Two integrators, at the tolerance the caller gives:
//  - Dormand-Prince 5(4) with dense output (odeint's runge_kutta_dopri5 through make_dense_output),
//    the atmosphere exit located on the dense output;
//  - Runge-Kutta-Fehlberg 7(8) (runge_kutta_fehlberg78 through make_controlled), the exit located
//    by re-stepping from the start of the step that crossed it (it has no dense output).
// Both stop as a pass does (Section 6.2): below zero altitude (impact) or, once below the starting
// altitude, back above it (exit). odeint's error norm is max_i |err_i| / (atol + rtol (|x_i| +
// dt |dxdt_i|)) (default_error_checker with a_x = a_dxdt = 1), a little looser than the
// project's max(|y0_i|, |y1_i|) scale.

#include <array>
#include <boost/math/tools/toms748_solve.hpp>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <cstdint>

// GCC 12 warns that odeint's steppers copy their scratch buffers (m_x_tmp, m_F) uninitialised
// when a controlled or dense-output stepper is made from one (make_controlled,
// make_dense_output): the buffers are written before they are read, so the copy is harmless.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace aga_peer {

using State = std::array<double, 6>;

struct Model {
    double mu = 0.0;                                  // m^3/s^2
    double j2 = 0.0;                                  // 0 turns J2 off
    double j2_radius = 0.0;                           // equatorial radius J2 is referred to, m
    double radius = 0.0;                              // altitude = |r| - radius, m
    double omega = 0.0;                               // rotation rate about +z, rad/s
    double rho0 = 0.0, h0 = 0.0, scale_height = 0.0;  // rho = rho0 exp(-(h - h0) / H)
    double area_over_mass = 0.0;                      // S / m, m^2/kg
    double cl = 0.0, cd = 0.0;                        // constant coefficients (already scaled)
    double bank = 0.0;                                // rad; 0 = lift up, pi = lift down
};

// The right-hand side, counting its calls.
struct System {
    Model m;
    double cos_bank = 1.0, sin_bank = 0.0;
    std::int64_t* evaluations = nullptr;

    explicit System(const Model& model, std::int64_t* counter)
        : m(model), cos_bank(std::cos(model.bank)), sin_bank(std::sin(model.bank)), evaluations(counter) {}

    void operator()(const State& y, State& dy, double /*t*/) const {
        if (evaluations) ++*evaluations;
        const double x = y[0], yy = y[1], z = y[2];
        const double r2 = x * x + yy * yy + z * z;
        const double r = std::sqrt(r2);
        // Central gravity.
        const double g = -m.mu / (r2 * r);
        double ax = g * x, ay = g * yy, az = g * z;
        // J2: -3/2 mu J2 R^2 / r^5 (x (1 - 5 z^2/r^2), y (1 - 5 z^2/r^2), z (3 - 5 z^2/r^2)).
        if (m.j2 != 0.0) {
            const double s = 5.0 * z * z / r2;
            const double k = -1.5 * m.mu * m.j2 * m.j2_radius * m.j2_radius / (r2 * r2 * r);
            ax += k * x * (1.0 - s);
            ay += k * yy * (1.0 - s);
            az += k * z * (3.0 - s);
        }
        const double rho = m.rho0 * std::exp(-((r - m.radius) - m.h0) / m.scale_height);
        if (rho > 0.0) {
            // Airspeed: v - omega e_z x r.
            const double wx = y[3] + m.omega * yy, wy = y[4] - m.omega * x, wz = y[5];
            const double speed = std::sqrt(wx * wx + wy * wy + wz * wz);
            const double q = 0.5 * rho * speed * speed * m.area_over_mass;
            // Unit airspeed u, the local down d made normal to it (n), and e = n x u.
            const double ux = wx / speed, uy = wy / speed, uz = wz / speed;
            const double dx = -x / r, dyy = -yy / r, dz = -z / r;
            const double du = dx * ux + dyy * uy + dz * uz;
            double nx = dx - du * ux, ny = dyy - du * uy, nz = dz - du * uz;
            const double nn = std::sqrt(nx * nx + ny * ny + nz * nz);
            nx /= nn;
            ny /= nn;
            nz /= nn;
            const double ex = ny * uz - nz * uy, ey = nz * ux - nx * uz, ez = nx * uy - ny * ux;
            // Lift acts along -(cos(bank) n - sin(bank) e): straight up at bank 0.
            const double lx = -(cos_bank * nx - sin_bank * ex);
            const double ly = -(cos_bank * ny - sin_bank * ey);
            const double lz = -(cos_bank * nz - sin_bank * ez);
            const double drag = q * m.cd, lift = q * m.cl;
            ax += -drag * ux + lift * lx;
            ay += -drag * uy + lift * ly;
            az += -drag * uz + lift * lz;
        }
        dy[0] = y[3];
        dy[1] = y[4];
        dy[2] = y[5];
        dy[3] = ax;
        dy[4] = ay;
        dy[5] = az;
    }
};

struct Result {
    bool exited = false;  // left the atmosphere (else: impact or time limit)
    double t = 0.0;       // at the exit (or where it stopped)
    State y{};
    std::int64_t evaluations = 0;
    std::int64_t steps = 0;
};

inline double altitude(const Model& m, const State& y) {
    return std::sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]) - m.radius;
}

namespace detail {
// The crossing of `target` by g on [a, b] (g(a) < 0 <= g(b)), to 1e-12 s.
template <class G>
double crossing(G&& g, double a, double ga, double b, double gb) {
    std::uintmax_t iterations = 100;
    const auto tol = [](double lo, double hi) { return hi - lo <= 1e-12; };
    const auto br = boost::math::tools::toms748_solve(g, a, b, ga, gb, tol, iterations);
    return br.second;  // the side past the crossing
}
}  // namespace detail

// Dormand-Prince 5(4), dense output; the exit located on the dense output.
inline Result fly_dopri5(const Model& m, const State& y0, double tol, double max_time, double dt0 = 0.25) {
    namespace odeint = boost::numeric::odeint;
    Result res;
    System sys(m, &res.evaluations);
    auto stepper = odeint::make_dense_output(tol, tol, odeint::runge_kutta_dopri5<State>());
    stepper.initialize(y0, 0.0, dt0);
    const double h_start = altitude(m, y0);
    bool descended = false;
    while (stepper.current_time() < max_time) {
        stepper.do_step(sys);
        ++res.steps;
        const double alt = altitude(m, stepper.current_state());
        if (alt < 0.0 || (descended && alt > h_start)) {
            const double target = alt < 0.0 ? 0.0 : h_start;
            const double sign = alt < 0.0 ? -1.0 : 1.0;  // g < 0 before the crossing
            State tmp;
            auto g = [&](double t) {
                stepper.calc_state(t, tmp);
                return sign * (altitude(m, tmp) - target);
            };
            const double a = stepper.previous_time(), b = stepper.current_time();
            const double tc = detail::crossing(g, a, sign * (altitude(m, stepper.previous_state()) - target),
                                               b, sign * (alt - target));
            stepper.calc_state(tc, res.y);
            res.t = tc;
            res.exited = alt >= 0.0;
            return res;
        }
        if (alt < h_start) descended = true;
    }
    res.t = stepper.current_time();
    res.y = stepper.current_state();
    return res;
}

// Runge-Kutta-Fehlberg 7(8), error-controlled steps; the exit located by re-stepping.
inline Result fly_rkf78(const Model& m, const State& y0, double tol, double max_time, double dt0 = 0.25) {
    namespace odeint = boost::numeric::odeint;
    Result res;
    System sys(m, &res.evaluations);
    auto controlled = odeint::make_controlled(tol, tol, odeint::runge_kutta_fehlberg78<State>());
    State y = y0;
    double t = 0.0, dt = dt0;
    const double h_start = altitude(m, y0);
    bool descended = false;
    while (t < max_time) {
        const State y_prev = y;
        const double t_prev = t;
        if (controlled.try_step(sys, y, t, dt) != odeint::success) continue;  // dt shrunk, retry
        ++res.steps;
        const double alt = altitude(m, y);
        if (alt < 0.0 || (descended && alt > h_start)) {
            const double target = alt < 0.0 ? 0.0 : h_start;
            const double sign = alt < 0.0 ? -1.0 : 1.0;
            odeint::runge_kutta_fehlberg78<State> plain;
            State tmp;
            auto g = [&](double tc) {
                tmp = y_prev;
                plain.do_step(sys, tmp, t_prev, tc - t_prev);
                return sign * (altitude(m, tmp) - target);
            };
            const double tc =
                detail::crossing(g, t_prev, sign * (altitude(m, y_prev) - target), t, sign * (alt - target));
            res.y = y_prev;
            plain.do_step(sys, res.y, t_prev, tc - t_prev);
            res.t = tc;
            res.exited = alt >= 0.0;
            return res;
        }
        if (alt < h_start) descended = true;
    }
    res.t = t;
    res.y = y;
    return res;
}

// Point-mass hyperbolic excess speed and the unit vectors of the incoming and outgoing asymptotes
// (perifocal frame: at true anomaly +-acos(-1/e) the velocity is parallel to the position).
struct Asymptotes {
    double v_inf = 0.0;
    std::array<double, 3> in{}, out{};
};

inline Asymptotes asymptotes(double mu, const State& s) {
    const std::array<double, 3> r{s[0], s[1], s[2]}, v{s[3], s[4], s[5]};
    auto cross = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
        return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                                     a[0] * b[1] - a[1] * b[0]};
    };
    auto dot = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    };
    const double rn = std::sqrt(dot(r, r));
    const auto h = cross(r, v);
    const auto vh = cross(v, h);
    std::array<double, 3> e{};
    for (int i = 0; i < 3; ++i) e[i] = vh[i] / mu - r[i] / rn;
    const double en = std::sqrt(dot(e, e));
    const double hn = std::sqrt(dot(h, h));
    std::array<double, 3> p{}, hu{};
    for (int i = 0; i < 3; ++i) {
        p[i] = e[i] / en;
        hu[i] = h[i] / hn;
    }
    const auto q = cross(hu, p);
    const double c = 1.0 / en, sn = std::sqrt(1.0 - c * c);
    Asymptotes a;
    a.v_inf = std::sqrt(dot(v, v) - 2.0 * mu / rn);
    for (int i = 0; i < 3; ++i) {
        a.in[i] = c * p[i] + sn * q[i];
        a.out[i] = -c * p[i] + sn * q[i];
    }
    return a;
}

// The angle between the incoming asymptote of `first` and the outgoing one of `last`, rad.
inline double bending(double mu, const State& first, const State& last) {
    const auto a = asymptotes(mu, first), b = asymptotes(mu, last);
    const double d = a.in[0] * b.out[0] + a.in[1] * b.out[1] + a.in[2] * b.out[2];
    const double cx = a.in[1] * b.out[2] - a.in[2] * b.out[1], cy = a.in[2] * b.out[0] - a.in[0] * b.out[2],
                 cz = a.in[0] * b.out[1] - a.in[1] * b.out[0];
    return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), d);
}

}  // namespace aga_peer

#pragma GCC diagnostic pop
