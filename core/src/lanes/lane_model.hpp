#pragma once
// The model of a batch of constant-law passes as plain numbers, and the equations of motion over
// them written once for a scalar type T: `double` (the lanes' scalar form, checked against
// Dynamics::derivative) or a fixed-width lane of doubles (lane_kernel.inc, one pass per lane).
// The subset of the scalar equations (simulator.cpp, Dynamics::fill_point and apply_command) the
// lanes fly: central gravity (Eq. 3.2) and J2 (3.4), the exponential (3.13) or tabulated
// atmosphere rotating with the body (2.19), constant C_L, C_D, C_S turned by a constant bank
// (2.8, 2.11-2.13), the convective heat flux (4.20) at the nose and a leading edge. The same
// operations in the same order as the scalar code, so that with T = double and the C library's
// `exp` the derivative is the scalar one to the bit; the branches (rho > 0, flight along the
// vertical) are masks. No Eigen here: the header is compiled for several instruction sets
// (lane_kernel.inc), and nothing it defines may be emitted out of line.

#include <cmath>
#include <cstddef>

namespace aga::lanes {

// Lanes of one batch (four doubles: one AVX2 register).
constexpr int width = 4;

struct LaneModel {
    double mu = 0.0;
    double j2_factor = 0.0;  // -1.5 mu J2 R_e^2 (Eq. 3.4), evaluated as the scalar code does; 0: J2 off
    double radius = 0.0;     // the altitude's sphere
    double omega = 0.0;      // the body's (and the atmosphere's) rotation rate
    // Exponential: density_scale * rho0 and the exponent -(h - h0) / H; tabulated: log-linear
    // in the table's rows (the first and last interval extended), times table_scale.
    bool tabulated = false;
    double rho_factor = 0.0, h0 = 0.0, scale_height = 1.0;
    const double* table_altitude = nullptr;
    const double* table_log_rho = nullptr;
    std::size_t table_rows = 0;
    double table_scale = 1.0;
    double reference_area = 0.0, mass = 1.0;
    double cl = 0.0, cd = 0.0,
           cs = 0.0;  // cl, cd with their dispersion factors (cs as the scalar code: unscaled)
    double k_c = 0.0, nose_radius = 1.0, leading_edge_radius = 0.0;
    // Mars's radiative heat flux (Eq. 4.21 with Table 4.3): factor rho^1.19 f_M(V), the factor
    // (2.35e8 R^0.526) at the nose and the leading edge, f_M by `velocity_function` (heating.cpp's
    // tauber_sutton_f). In the lanes rho^1.19 is exp(1.19 ln rho) with ln rho from the
    // atmosphere's own exponent (ln of the density's factor plus the exponent): a few ulp from pow.
    bool radiative_mars = false;
    double radiative_factor_nose = 0.0, radiative_factor_leading_edge = 0.0;
    double (*velocity_function)(double speed, bool extrapolate) = nullptr;
    bool extrapolate_table = false;
    double log_rho_factor = 0.0;   // ln(rho_factor)
    double log_table_scale = 0.0;  // ln(table_scale)
    double g0 = 9.80665;
    // The integrator: an explicit, non-FSAL tableau of `stages` stages (RKF4(5): 6), its error
    // weights b - b_hat, the tolerance, and the summary rule's interior fractions.
    static constexpr int stages = 6;
    double a[stages][stages]{};
    double b[stages]{}, db[stages]{};
    double atol = 1e-10, rtol = 1e-10;
    double rule_s[2]{};
};

// The aerodynamic state the summary reads (AeroState's fields of Dynamics::outputs).
template <class T>
struct LaneAero {
    T altitude, density, airspeed, lift, drag, g_load, convective, radiative, leading_edge;
};

template <class T>
struct P3 {
    T x, y, z;
};

// The operations the equations need beyond + - * / and comparisons, for T = double; a lane type
// gives its own (lane_kernel.inc), found by argument-dependent lookup.
[[gnu::always_inline]] inline double lane_sqrt(double x) { return std::sqrt(x); }
[[gnu::always_inline]] inline double lane_exp(double x) { return std::exp(x); }
[[gnu::always_inline]] inline double lane_abs(double x) { return std::abs(x); }
[[gnu::always_inline]] inline double lane_hypot(double a, double b) { return std::hypot(a, b); }
[[gnu::always_inline]] inline double lane_select(bool m, double a, double b) { return m ? a : b; }
[[gnu::always_inline]] inline bool lane_any(bool m) { return m; }
[[gnu::always_inline]] inline double lane_get(double x, int) { return x; }
[[gnu::always_inline]] inline void lane_set(double& x, int, double v) { x = v; }
// std::max's and std::min's choice ((a < b) ? b : a), NaNs included.
template <class T>
[[gnu::always_inline]] inline T lane_max(T a, T b) {
    return lane_select(a < b, b, a);
}
// rho^b: pow for T = double (the scalar code's), exp(b ln rho) for lanes (lane_kernel.inc).
[[gnu::always_inline]] inline double lane_density_power(double rho, double, double b) {
    return std::pow(rho, b);
}

// The atmosphere's density at altitude h, and (when `log_rho`) its logarithm from the exponent.
template <class T>
[[gnu::always_inline]] inline T lane_density(const LaneModel& m, T h, T* log_rho = nullptr) {
    if (!m.tabulated) {
        const T x = -(h - m.h0) / m.scale_height;
        if (log_rho) *log_rho = m.log_rho_factor + x;
        return m.rho_factor * lane_exp(x);
    }
    T arg = h;
    constexpr int n_lanes = static_cast<int>(sizeof(T) / sizeof(double));
    for (int l = 0; l < n_lanes; ++l) {
        // The table's interval, per lane (TableAtmosphere::locate).
        const double hl = lane_get(h, l);
        const double* a = m.table_altitude;
        const std::size_t n = m.table_rows;
        std::size_t i;
        if (hl <= a[0])
            i = 0;
        else if (hl >= a[n - 1])
            i = n - 2;
        else {
            // The last row at or below hl (std::upper_bound's less one), by bisection: written
            // here so that no library template is instantiated for another instruction set.
            std::size_t lo = 0, hi = n - 1;  // a[lo] <= hl < a[hi]
            while (hi - lo > 1) {
                const std::size_t mid = lo + (hi - lo) / 2;
                (a[mid] <= hl ? lo : hi) = mid;
            }
            i = lo;
        }
        const double f = (hl - a[i]) / (a[i + 1] - a[i]);
        const double* lr = m.table_log_rho;
        lane_set(arg, l, lr[i] + f * (lr[i + 1] - lr[i]));
    }
    if (log_rho) *log_rho = m.log_table_scale + arg;
    return m.table_scale * lane_exp(arg);
}
// The derivative at (r, v) with the bank's cosine and sine, and (when `out`) the aerodynamic
// state. Dynamics::fill_point<true> then apply_command<true>, term by term.
template <class T>
[[gnu::always_inline]] inline void lane_derivative(const LaneModel& m, const P3<T>& r, const P3<T>& v,
                                                   T cos_bank, T sin_bank, P3<T>& acc, LaneAero<T>* out) {
    const T r2 = r.x * r.x + r.y * r.y + r.z * r.z;
    const T rn = lane_sqrt(r2);
    // Eq. (3.2) and (3.4).
    const T g = (-m.mu) / (r2 * rn);
    acc = {g * r.x, g * r.y, g * r.z};
    if (m.j2_factor != 0.0) {
        const T z2r2 = r.z * r.z / r2;
        const T k = m.j2_factor / (r2 * r2 * rn);
        acc.x = acc.x + k * (r.x * (1.0 - 5.0 * z2r2));
        acc.y = acc.y + k * (r.y * (1.0 - 5.0 * z2r2));
        acc.z = acc.z + k * (r.z * (3.0 - 5.0 * z2r2));
    }
    const T altitude = rn - m.radius;
    T log_rho = 0.0 * r2;
    const T rho = lane_density(m, altitude, out && m.radiative_mars ? &log_rho : nullptr);
    // Airspeed relative to the rotating atmosphere, Eq. (2.19): v - (0, 0, omega) x r.
    const P3<T> va = {v.x - (0.0 * r.z - m.omega * r.y), v.y - (m.omega * r.x - 0.0 * r.z),
                      v.z - (0.0 * r.y - 0.0 * r.x)};
    const auto flow = rho > 0.0;
    const T speed = lane_sqrt(va.x * va.x + va.y * va.y + va.z * va.z);
    const T q = 0.5 * rho * speed * speed * m.reference_area / m.mass;
    // Eq. (2.13): X_T along the airspeed, Z_T the local down made normal to it (the inertial Z
    // axis when the flight is vertical), Y_T = Z_T x X_T.
    const P3<T> xt = {va.x / speed, va.y / speed, va.z / speed};
    const P3<T> down = {(-r.x) / rn, (-r.y) / rn, (-r.z) / rn};
    const T dd = down.x * xt.x + down.y * xt.y + down.z * xt.z;
    P3<T> zp = {down.x - dd * xt.x, down.y - dd * xt.y, down.z - dd * xt.z};
    const auto vertical = zp.x * zp.x + zp.y * zp.y + zp.z * zp.z < 1e-20;
    if (lane_any(vertical)) {
        const T uz = 0.0 * xt.x + 0.0 * xt.y + xt.z;
        zp.x = lane_select(vertical, 0.0 - uz * xt.x, zp.x);
        zp.y = lane_select(vertical, 0.0 - uz * xt.y, zp.y);
        zp.z = lane_select(vertical, 1.0 - uz * xt.z, zp.z);
    }
    const T zn2 = zp.x * zp.x + zp.y * zp.y + zp.z * zp.z;
    const T zn = lane_sqrt(zn2);
    // Eigen's normalized(): a zero vector stays zero (a radial fall on the axis: drag alone).
    const auto nonzero = zn2 > 0.0;
    const P3<T> zt = {lane_select(nonzero, zp.x / zn, zp.x), lane_select(nonzero, zp.y / zn, zp.y),
                      lane_select(nonzero, zp.z / zn, zp.z)};
    const P3<T> yt = {zt.y * xt.z - zt.z * xt.y, zt.z * xt.x - zt.x * xt.z, zt.x * xt.y - zt.y * xt.x};
    const T lift = q * m.cl, drag = q * m.cd, side = q * m.cs;
    // The force [-D, S, -L] in the aerodynamic frame: Y_T, Z_T turned by the bank (Eq. 2.8).
    const P3<T> ya = {cos_bank * yt.x + sin_bank * zt.x, cos_bank * yt.y + sin_bank * zt.y,
                      cos_bank * yt.z + sin_bank * zt.z};
    const T msn = -sin_bank;
    const P3<T> za = {msn * yt.x + cos_bank * zt.x, msn * yt.y + cos_bank * zt.y,
                      msn * yt.z + cos_bank * zt.z};
    const T mdrag = -drag;
    acc.x = lane_select(flow, acc.x + ((mdrag * xt.x + side * ya.x) - lift * za.x), acc.x);
    acc.y = lane_select(flow, acc.y + ((mdrag * xt.y + side * ya.y) - lift * za.y), acc.y);
    acc.z = lane_select(flow, acc.z + ((mdrag * xt.z + side * ya.z) - lift * za.z), acc.z);
    if (out) {
        const T zero = 0.0 * rho;
        out->altitude = altitude;
        out->density = rho;
        out->airspeed = speed;
        out->lift = lane_select(flow, lift, zero);
        out->drag = lane_select(flow, drag, zero);
        out->g_load = lane_select(flow, lane_hypot(lift, drag) / m.g0, zero);
        // Eq. (4.20) at the nose and at the leading edge (0 when not asked).
        out->convective =
            lane_select(flow, m.k_c * lane_sqrt(rho / m.nose_radius) * speed * speed * speed, zero);
        T rad_nose = zero, rad_le = zero;
        if (m.radiative_mars) {
            const T power = lane_density_power(rho, log_rho, 1.19);
            T f = zero;
            constexpr int n_lanes = static_cast<int>(sizeof(T) / sizeof(double));
            for (int l = 0; l < n_lanes; ++l) {
                const double v = lane_get(speed, l);
                lane_set(f, l, v > 0.0 ? m.velocity_function(v, m.extrapolate_table) : 0.0);
            }
            rad_nose = lane_select(flow, m.radiative_factor_nose * power * f, zero);
            rad_le = lane_select(flow, m.radiative_factor_leading_edge * power * f, zero);
        }
        out->radiative = rad_nose;
        out->leading_edge =
            m.leading_edge_radius > 0.0
                ? lane_select(flow,
                              m.k_c * lane_sqrt(rho / m.leading_edge_radius) * speed * speed * speed + rad_le,
                              zero)
                : zero;
    }
}

}  // namespace aga::lanes
