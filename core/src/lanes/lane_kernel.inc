// The lanes' step kernel for one instruction set: included by lanes_avx2.cpp (compiled with
// -mavx2) and lanes_baseline.cpp (the build's default, SSE2), each with AGA_LANE_ISA naming its
// namespace, so that no symbol of one can stand in for the other's. The lane type is GCC's vector
// extension of four doubles: one ymm register with AVX2, two xmm registers without. Every
// operation is elementwise IEEE arithmetic (no fused multiply-add: -ffp-contract=off), and `exp`
// is the same polynomial on both, so both give the same bits.
#include <immintrin.h>

#include <cstdint>
#include <cstring>

#include "lane_kernel.hpp"

namespace aga::lanes::AGA_LANE_ISA {

using raw = double __attribute__((vector_size(8 * width)));
using mask_raw = std::int64_t __attribute__((vector_size(8 * width)));

struct Mask {
    mask_raw m;
};
struct V {
    raw v;
    V() = default;
    V(raw r) : v(r) {}
    V(double x) : v(raw{} + x) {}  // broadcast (0 + x is x, but for x = -0, which no caller passes)
};
[[gnu::always_inline]] inline V bcast(double x) { return V(x); }
[[gnu::always_inline]] inline V operator+(V a, V b) { return a.v + b.v; }
[[gnu::always_inline]] inline V operator-(V a, V b) { return a.v - b.v; }
[[gnu::always_inline]] inline V operator*(V a, V b) { return a.v * b.v; }
[[gnu::always_inline]] inline V operator/(V a, V b) { return a.v / b.v; }
[[gnu::always_inline]] inline V operator-(V a) { return -a.v; }
[[gnu::always_inline]] inline V operator+(double a, V b) { return bcast(a) + b; }
[[gnu::always_inline]] inline V operator-(double a, V b) { return bcast(a) - b; }
[[gnu::always_inline]] inline V operator*(double a, V b) { return bcast(a) * b; }
[[gnu::always_inline]] inline V operator/(double a, V b) { return bcast(a) / b; }
[[gnu::always_inline]] inline V operator+(V a, double b) { return a + bcast(b); }
[[gnu::always_inline]] inline V operator-(V a, double b) { return a - bcast(b); }
[[gnu::always_inline]] inline V operator*(V a, double b) { return a * bcast(b); }
[[gnu::always_inline]] inline V operator/(V a, double b) { return a / bcast(b); }
[[gnu::always_inline]] inline Mask operator<(V a, V b) { return {a.v < b.v}; }
[[gnu::always_inline]] inline Mask operator>(V a, V b) { return {a.v > b.v}; }
[[gnu::always_inline]] inline Mask operator<(V a, double b) { return a < bcast(b); }
[[gnu::always_inline]] inline Mask operator>(V a, double b) { return a > bcast(b); }
[[gnu::always_inline]] inline bool lane_any(Mask m) {
    for (int i = 0; i < width; ++i)
        if (m.m[i]) return true;
    return false;
}
[[gnu::always_inline]] inline V lane_select(Mask m, V a, V b) {
    mask_raw ai, bi;
    std::memcpy(&ai, &a.v, sizeof ai);
    std::memcpy(&bi, &b.v, sizeof bi);
    const mask_raw r = (ai & m.m) | (bi & ~m.m);
    raw out;
    std::memcpy(&out, &r, sizeof out);
    return out;
}
[[gnu::always_inline]] inline double lane_get(V x, int l) { return x.v[l]; }
[[gnu::always_inline]] inline void lane_set(V& x, int l, double v) { x.v[l] = v; }
[[gnu::always_inline]] inline V lane_sqrt(V x) {
#ifdef __AVX__
    static_assert(width == 4);
    return _mm256_sqrt_pd(x.v);
#else
    static_assert(width == 4);
    __m128d lo = _mm_set_pd(x.v[1], x.v[0]), hi = _mm_set_pd(x.v[3], x.v[2]);
    lo = _mm_sqrt_pd(lo);
    hi = _mm_sqrt_pd(hi);
    raw r = {_mm_cvtsd_f64(lo), _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo)), _mm_cvtsd_f64(hi),
             _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi))};
    return r;
#endif
}
[[gnu::always_inline]] inline V lane_abs(V x) {
    const mask_raw sign = mask_raw{} + (std::int64_t(1) << 63);
    mask_raw xi;
    std::memcpy(&xi, &x.v, sizeof xi);
    xi &= ~sign;
    raw r;
    std::memcpy(&r, &xi, sizeof r);
    return r;
}
[[gnu::always_inline]] inline V lane_exp(V x);
// rho^b as exp(b ln rho), ln rho from the atmosphere's exponent (lane_density).
[[gnu::always_inline]] inline V lane_density_power(V, V log_rho, double b) { return lane_exp(b * log_rho); }
// sqrt(a^2 + b^2): without hypot's guard against overflow (lift and drag accelerations are far
// from it); its last bit may differ from std::hypot's.
[[gnu::always_inline]] inline V lane_hypot(V a, V b) { return lane_sqrt(a * a + b * b); }

// exp(x) for the lanes: x = n ln 2 + r, |r| <= ln 2 / 2 (n rounded by the 1.5 2^52 shift, ln 2 in
// two parts, Cody and Waite), e^r by its Taylor polynomial to degree 13 (truncation below 2e-17
// of e^r), times 2^n built in the exponent bits. Within about 2 ulp of the correctly rounded
// value (tests/batch/test_batch.cpp measures it against std::exp); 0 below -708 (no subnormals),
// +inf above 709.
[[gnu::always_inline]] inline V lane_exp(V x) {
    constexpr double log2e = 1.4426950408889634074;
    constexpr double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
    constexpr double shift = 6755399441055744.0;  // 1.5 2^52
    const V xc = lane_select(x < -708.0, bcast(-708.0), lane_select(x > 709.0, bcast(709.0), x));
    const V kd = xc * log2e + shift;
    const V n = kd - shift;
    const V r = (xc - n * ln2_hi) - n * ln2_lo;
    V p = bcast(1.0 / 6227020800.0);  // 1/13!
    constexpr double inv_fact[13] = {1.0 / 479001600.0,
                                     1.0 / 39916800.0,
                                     1.0 / 3628800.0,
                                     1.0 / 362880.0,
                                     1.0 / 40320.0,
                                     1.0 / 5040.0,
                                     1.0 / 720.0,
                                     1.0 / 120.0,
                                     1.0 / 24.0,
                                     1.0 / 6.0,
                                     0.5,
                                     1.0,
                                     1.0};
    for (double c : inv_fact) p = p * r + c;
    mask_raw ki;
    std::memcpy(&ki, &kd.v, sizeof ki);
    // The low bits of kd hold n (two's complement, |n| < 2^51): 2^n is (n + 1023) << 52.
    const mask_raw e = (ki + 1023) << 52;
    raw scale;
    std::memcpy(&scale, &e, sizeof scale);
    const V y = p * V(scale);
    return lane_select(x < -708.0, bcast(0.0), lane_select(x > 709.0, bcast(__builtin_inf()), y));
}

namespace {

struct S6 {
    V c[6];
};
[[gnu::always_inline]] inline V load(const double* p) {
    raw r;
    std::memcpy(&r, p, sizeof r);
    return r;
}
[[gnu::always_inline]] inline void store(double* p, V x) { std::memcpy(p, &x.v, sizeof x.v); }

[[gnu::always_inline]] inline void rhs(const LaneModel& m, const S6& y, V cb, V sb, S6& f, LaneAero<V>* out) {
    P3<V> acc;
    lane_derivative<V>(m, {y.c[0], y.c[1], y.c[2]}, {y.c[3], y.c[4], y.c[5]}, cb, sb, acc, out);
    f.c[0] = y.c[3];
    f.c[1] = y.c[4];
    f.c[2] = y.c[5];
    f.c[3] = acc.x;
    f.c[4] = acc.y;
    f.c[5] = acc.z;
}

void store_aero(LaneAeroBlock& o, const LaneAero<V>& a) {
    store(o.altitude, a.altitude);
    store(o.density, a.density);
    store(o.airspeed, a.airspeed);
    store(o.lift, a.lift);
    store(o.drag, a.drag);
    store(o.g_load, a.g_load);
    store(o.convective, a.convective);
    store(o.radiative, a.radiative);
    store(o.leading_edge, a.leading_edge);
}

// The quintic Hermite interpolant of a step (dense_state in simulator.cpp) at fraction s.
[[gnu::always_inline]] inline void hermite(V h, const S6& y0, const S6& f0, const S6& y1, const S6& f1,
                                           double s, S6& out, P3<V>* acc) {
    const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
    const double h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
    const double h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
    const double h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5;
    const double h3 = 0.5 * s3 - s4 + 0.5 * s5;
    const double h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;
    const double d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
    const double d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4;
    const double d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4;
    const double d3 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4;
    const double d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4;
    const V hh = h * h;
    const V d0h = d0 / h;
    for (int i = 0; i < 3; ++i) {
        const V r0 = y0.c[i], v0 = y0.c[i + 3], a0 = f0.c[i + 3];
        const V r1 = y1.c[i], v1 = y1.c[i + 3], a1 = f1.c[i + 3];
        out.c[i] = h0 * r0 + (1.0 - h0) * r1 + h * (h1 * v0 + h4 * v1) + hh * (h2 * a0 + h3 * a1);
        out.c[i + 3] = d0h * (r0 - r1) + d1 * v0 + d4 * v1 + h * (d2 * a0 + d3 * a1);
    }
    if (acc) {  // dense_acceleration
        const double e0 = -60.0 * s + 180.0 * s2 - 120.0 * s3;
        const double e1 = -36.0 * s + 96.0 * s2 - 60.0 * s3;
        const double e2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3;
        const double e3 = 3.0 * s - 12.0 * s2 + 10.0 * s3;
        const double e4 = -24.0 * s + 84.0 * s2 - 60.0 * s3;
        const V e0h = e0 / hh, ih = 1.0 / h;
        V* a[3] = {&acc->x, &acc->y, &acc->z};
        for (int i = 0; i < 3; ++i)
            *a[i] = e0h * (y0.c[i] - y1.c[i]) + ih * (e1 * y0.c[i + 3] + e4 * y1.c[i + 3]) +
                    e2 * f0.c[i + 3] + e3 * f1.c[i + 3];
    }
}

}  // namespace

// One attempted step of every lane (LaneBlock): the embedded pair's stages and error norm (the
// sums of detail::embedded_step_s in their order), the derivative and aerodynamic state at the
// end, the interpolant's defect at the midpoint (Pass::interpolation_defect) and the aerodynamic
// state at the summary rule's interior fractions.
void step(const LaneModel& m, LaneBlock& b) {
    constexpr int ns = LaneModel::stages;
    S6 y, k[ns];
    for (int i = 0; i < 6; ++i) {
        y.c[i] = load(b.y[i]);
        k[0].c[i] = load(b.k1[i]);
    }
    const V h = load(b.h), hd = load(b.h_dense), cb = load(b.cos_bank), sb = load(b.sin_bank);
    for (int s = 1; s < ns; ++s) {
        S6 ys = y;
        for (int j = 0; j < s; ++j)
            if (m.a[s][j] != 0.0) {
                const V c = h * m.a[s][j];
                for (int i = 0; i < 6; ++i) ys.c[i] = ys.c[i] + c * k[j].c[i];
            }
        rhs(m, ys, cb, sb, k[s], nullptr);
    }
    S6 y1 = y, delta;
    for (int i = 0; i < 6; ++i) delta.c[i] = bcast(0.0);
    for (int s = 0; s < ns; ++s) {
        if (m.b[s] != 0.0) {
            const V c = h * m.b[s];
            for (int i = 0; i < 6; ++i) y1.c[i] = y1.c[i] + c * k[s].c[i];
        }
        if (m.db[s] != 0.0) {
            const V c = h * m.db[s];
            for (int i = 0; i < 6; ++i) delta.c[i] = delta.c[i] + c * k[s].c[i];
        }
    }
    V err = bcast(0.0);
    for (int i = 0; i < 6; ++i) {
        const V scale = m.atol + m.rtol * lane_max(lane_abs(y.c[i]), lane_abs(y1.c[i]));
        err = lane_max(err, lane_abs(delta.c[i]) / scale);
    }
    store(b.err, err);
    S6 k1e;
    LaneAero<V> a;
    rhs(m, y1, cb, sb, k1e, &a);
    store_aero(b.end, a);
    for (int i = 0; i < 6; ++i) {
        store(b.y_new[i], y1.c[i]);
        store(b.k_end[i], k1e.c[i]);
    }
    // The defect at the midpoint, in units of the tolerance.
    S6 ym, fm;
    P3<V> am;
    hermite(hd, y, k[0], y1, k1e, 0.5, ym, &am);
    rhs(m, ym, cb, sb, fm, nullptr);
    const V dft[3] = {fm.c[3] - am.x, fm.c[4] - am.y, fm.c[5] - am.z};
    V est = bcast(0.0);
    for (int i = 0; i < 3; ++i) {
        const V sr = m.atol + m.rtol * lane_abs(ym.c[i]);
        const V sv = m.atol + m.rtol * lane_abs(ym.c[i + 3]);
        est = lane_max(lane_max(est, hd * hd * lane_abs(dft[i]) / sr), hd * lane_abs(dft[i]) / sv);
    }
    store(b.defect, est);
    for (int j = 0; j < 2; ++j) {
        S6 yj, fj;
        hermite(hd, y, k[0], y1, k1e, m.rule_s[j], yj, nullptr);
        LaneAero<V> aj;
        rhs(m, yj, cb, sb, fj, &aj);
        store_aero(b.interior[j], aj);
    }
}

}  // namespace aga::lanes::AGA_LANE_ISA
