// Hyperbolic B-plane and entry targeting. The B-plane follows Kizner (1961) as in Vallado (2013,
// Sec. 12.7); the entry geometry is the two-body hyperbola, whose V-infinity and B vector fix it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/patch/patch.hpp"

namespace aga::patch {

namespace {
void b_plane_axes(const Vec3& s_hat, const Vec3& pole, Vec3& t_hat, Vec3& r_hat) {
    Vec3 t = s_hat.cross(pole);
    // An approach along the pole has no T axis in the equator: fall back to the frame's X axis.
    if (t.norm() < 1e-10) t = s_hat.cross(Vec3(1.0, 0.0, 0.0));
    t_hat = t.normalized();
    r_hat = s_hat.cross(t_hat);
}

std::string fmt(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", v);
    return b;
}
}  // namespace

double impact_parameter_for_periapsis(double rp, double v_inf, double mu) {
    return rp * std::sqrt(1.0 + 2.0 * mu / (rp * v_inf * v_inf));
}

double periapsis_for_impact_parameter(double b, double v_inf, double mu) {
    // rp = |a| (e - 1) with |a| = mu / v^2 and e = sqrt(1 + b^2 v^4 / mu^2).
    const double a = mu / (v_inf * v_inf);
    const double e = std::sqrt(1.0 + (b / a) * (b / a));
    return a * (e - 1.0);
}

std::optional<BPlane> b_plane_from_state(const State& s, double mu, const Vec3& pole) {
    const Conic c = conic_from_state(s, mu);
    if (!c.hyperbolic()) return std::nullopt;
    BPlane bp;
    bp.v_inf = c.v_inf_mps;
    bp.s_hat = incoming_asymptote(c);
    bp.v_inf_mps = bp.v_inf * bp.s_hat;
    b_plane_axes(bp.s_hat, pole, bp.t_hat, bp.r_hat);
    // h = B x V_inf for the asymptote line, so B = S x h / v_inf.
    const Vec3 b = bp.s_hat.cross(c.angular_momentum) / bp.v_inf;
    bp.b_m = b.norm();
    bp.b_dot_t_m = b.dot(bp.t_hat);
    bp.b_dot_r_m = b.dot(bp.r_hat);
    bp.angle_rad = std::atan2(bp.b_dot_r_m, bp.b_dot_t_m);
    bp.periapsis_radius_m = c.periapsis_radius_m;
    bp.eccentricity = c.eccentricity;
    return bp;
}

BPlane b_plane_from_v_inf(const Vec3& v_inf_mps, double b_m, double angle_rad, double mu, const Vec3& pole) {
    BPlane bp;
    bp.v_inf_mps = v_inf_mps;
    bp.v_inf = v_inf_mps.norm();
    bp.s_hat = v_inf_mps / bp.v_inf;
    b_plane_axes(bp.s_hat, pole, bp.t_hat, bp.r_hat);
    bp.b_m = b_m;
    bp.angle_rad = angle_rad;
    bp.b_dot_t_m = b_m * std::cos(angle_rad);
    bp.b_dot_r_m = b_m * std::sin(angle_rad);
    bp.periapsis_radius_m = periapsis_for_impact_parameter(b_m, bp.v_inf, mu);
    bp.eccentricity = 1.0 + bp.periapsis_radius_m * bp.v_inf * bp.v_inf / mu;
    return bp;
}

namespace {
// Perifocal axes of the hyperbola a B-plane defines: h along B x S, periapsis
// p = (S + sqrt(e^2 - 1) B_hat) / e (the inverse of the asymptote formula of conics.hpp).
void perifocal(const BPlane& bp, Vec3& p_hat, Vec3& q_hat) {
    const Vec3 b_hat = bp.b_dot_t_m * bp.t_hat + bp.b_dot_r_m * bp.r_hat;
    if (b_hat.norm() <= 0.0) throw std::invalid_argument("a head-on approach (B = 0) has no orbit plane");
    const Vec3 bh = b_hat.normalized();
    const Vec3 h_hat = bh.cross(bp.s_hat).normalized();
    const double e = bp.eccentricity;
    p_hat = ((bp.s_hat + std::sqrt(e * e - 1.0) * bh) / e).normalized();
    q_hat = h_hat.cross(p_hat);
}
}  // namespace

State state_at_radius(const BPlane& bp, double mu, double r, bool incoming) {
    Vec3 p_hat, q_hat;
    perifocal(bp, p_hat, q_hat);
    const double e = bp.eccentricity;
    const double p = bp.periapsis_radius_m * (1.0 + e);
    if (r < bp.periapsis_radius_m * (1.0 - 1e-12))
        throw std::invalid_argument("radius " + fmt(r) + " m is below the periapsis radius " +
                                    fmt(bp.periapsis_radius_m) + " m");
    const double cf = std::clamp((p / r - 1.0) / e, -1.0, 1.0);
    const double f = (incoming ? -1.0 : 1.0) * std::acos(cf);
    const double vk = std::sqrt(mu / p);
    State s;
    s.head<3>() = r * (std::cos(f) * p_hat + std::sin(f) * q_hat);
    s.tail<3>() = vk * (-std::sin(f) * p_hat + (e + std::cos(f)) * q_hat);
    return s;
}

Vec3 outgoing_v_inf(const BPlane& bp, double /*mu*/) {
    Vec3 p_hat, q_hat;
    perifocal(bp, p_hat, q_hat);
    const double e = bp.eccentricity;
    return bp.v_inf * (-p_hat + std::sqrt(e * e - 1.0) * q_hat) / e;
}

EntryResult target_entry(const Vec3& v_inf_mps, double angle, double mu, const Vec3& pole,
                         const EntryTarget& tg) {
    const double v_inf = v_inf_mps.norm();
    const double ri = tg.interface_radius_m;
    if (!(v_inf > 0.0)) throw std::invalid_argument("V-infinity is zero: no hyperbola");
    const double b_graze = impact_parameter_for_periapsis(ri, v_inf, mu);
    const double vi = std::sqrt(v_inf * v_inf + 2.0 * mu / ri);
    double b = 0.0;
    auto gamma_inertial = [&](double bb) { return -std::acos(std::clamp(bb * v_inf / (ri * vi), 0.0, 1.0)); };
    switch (tg.mode) {
        case EntryTarget::Mode::periapsis_altitude:
            if (tg.value > ri)
                throw std::invalid_argument("the periapsis radius " + fmt(tg.value) +
                                            " m is above the interface radius " + fmt(ri) +
                                            " m: the pass would not enter the atmosphere");
            if (!(tg.value > 0.0)) throw std::invalid_argument("the periapsis radius must be positive");
            b = impact_parameter_for_periapsis(tg.value, v_inf, mu);
            break;
        case EntryTarget::Mode::flight_path_angle_inertial:
            if (!(tg.value < 0.0 && tg.value > -constants::pi / 2))
                throw std::invalid_argument("the entry flight-path angle must lie in (-90, 0) deg, got " +
                                            fmt(tg.value / constants::deg));
            // h = r v cos(gamma) at the interface; b = h / v_inf.
            b = ri * vi * std::cos(tg.value) / v_inf;
            break;
        case EntryTarget::Mode::flight_path_angle_rotating: {
            if (!(tg.value < 0.0 && tg.value > -constants::pi / 2))
                throw std::invalid_argument("the entry flight-path angle must lie in (-90, 0) deg, got " +
                                            fmt(tg.value / constants::deg));
            // The flight-path angle relative to the rotating atmosphere depends on where the entry
            // point lies: bisection on b between a radial approach and grazing the interface.
            const Vec3 w = tg.rotation_rate_rad_s * pole.normalized();
            auto gamma_rel = [&](double bb) {
                const BPlane bp = b_plane_from_v_inf(v_inf_mps, bb, angle, mu, pole);
                const State s = state_at_radius(bp, mu, ri, true);
                const Vec3 vr = s.tail<3>() - w.cross(s.head<3>());
                return std::asin(std::clamp(s.head<3>().normalized().dot(vr) / vr.norm(), -1.0, 1.0));
            };
            double lo = 1e-6 * b_graze, hi = b_graze * (1.0 - 1e-12);
            double glo = gamma_rel(lo) - tg.value, ghi = gamma_rel(hi) - tg.value;
            if (glo * ghi > 0.0)
                throw std::invalid_argument(
                    "the flight-path angle " + fmt(tg.value / constants::deg) +
                    " deg relative to the atmosphere is not reachable at this interface (range " +
                    fmt((glo + tg.value) / constants::deg) + " .. " + fmt((ghi + tg.value) / constants::deg) +
                    " deg)");
            for (int i = 0; i < 200 && hi - lo > 1e-9 * b_graze; ++i) {
                const double mid = 0.5 * (lo + hi);
                const double gm = gamma_rel(mid) - tg.value;
                if ((gm < 0.0) == (glo < 0.0)) {
                    lo = mid;
                    glo = gm;
                } else {
                    hi = mid;
                }
            }
            b = 0.5 * (lo + hi);
            break;
        }
    }
    EntryResult out;
    out.b_plane = b_plane_from_v_inf(v_inf_mps, b, angle, mu, pole);
    out.entry_state = state_at_radius(out.b_plane, mu, ri, true);
    out.time_to_periapsis_s =
        -hyperbolic_time_from_periapsis(mu, v_inf, out.b_plane.periapsis_radius_m, ri, true);
    out.flight_path_angle_inertial_rad = gamma_inertial(b);
    return out;
}

}  // namespace aga::patch
