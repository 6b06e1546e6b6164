#include "aga/ephemeris/body_frames.hpp"

#include <cmath>
#include <numbers>

#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/frames.hpp"
#include "aga/ephemeris/text_kernel.hpp"
#include "builtin_constants.hpp"

namespace aga::ephemeris {

namespace {

constexpr double deg = std::numbers::pi / 180.0;
constexpr double day_s = 86400.0;
constexpr double century_s = 36525.0 * 86400.0;

Eigen::Matrix3d axis_rotation_derivative(int axis, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    Eigen::Matrix3d r;
    if (axis == 1)
        r << 0, 0, 0, 0, -s, c, 0, -c, -s;
    else
        r << -s, c, 0, -c, -s, 0, 0, 0, 0;
    return r;
}

std::string var(int body, const char* item) { return "BODY" + std::to_string(body) + "_" + item; }

}  // namespace

std::optional<RotationModel> RotationModel::from_pool(const KernelPool& pool, int body) {
    const auto ra = pool.numbers(var(body, "POLE_RA"));
    const auto dec = pool.numbers(var(body, "POLE_DEC"));
    const auto pm = pool.numbers(var(body, "PM"));
    if (ra.empty() || dec.empty() || pm.empty()) return std::nullopt;
    RotationModel m;
    m.body = body;
    for (int i = 0; i < 3; ++i) {
        m.ra[i] = i < static_cast<int>(ra.size()) ? ra[i] : 0.0;
        m.dec[i] = i < static_cast<int>(dec.size()) ? dec[i] : 0.0;
        m.pm[i] = i < static_cast<int>(pm.size()) ? pm[i] : 0.0;
    }
    m.nut_ra = pool.numbers(var(body, "NUT_PREC_RA"));
    m.nut_dec = pool.numbers(var(body, "NUT_PREC_DEC"));
    m.nut_pm = pool.numbers(var(body, "NUT_PREC_PM"));
    if (!m.nut_ra.empty() || !m.nut_dec.empty() || !m.nut_pm.empty()) {
        // PCK RR: the angles belong to the system barycentre (id / 100 for natural bodies);
        // BODYbc_MAX_PHASE_DEGREE (default 1) sets how many polynomial terms each angle has.
        const int bc = body > 100 ? body / 100 : body;
        auto ang = pool.numbers(var(bc, "NUT_PREC_ANGLES"));
        if (ang.empty()) ang = pool.numbers(var(body, "NUT_PREC_ANGLES"));
        const int degree = static_cast<int>(pool.number(var(bc, "MAX_PHASE_DEGREE")).value_or(1.0));
        const std::size_t per = static_cast<std::size_t>(degree + 1);
        for (std::size_t i = 0; i + per <= ang.size(); i += per)
            m.angles.emplace_back(ang.begin() + static_cast<long>(i),
                                  ang.begin() + static_cast<long>(i + per));
        const std::size_t need = std::max({m.nut_ra.size(), m.nut_dec.size(), m.nut_pm.size()});
        if (m.angles.size() < need)
            throw KernelFormatError("PCK: body " + std::to_string(body) + " has " + std::to_string(need) +
                                    " nutation-precession coefficients but BODY" + std::to_string(bc) +
                                    "_NUT_PREC_ANGLES gives only " + std::to_string(m.angles.size()) +
                                    " angles");
    }
    return m;
}

void RotationModel::angles_at(double et, double& ra_rad, double& dec_rad, double& w_rad, double& dra,
                              double& ddec, double& dw) const {
    const double t = et / century_s, d = et / day_s;
    double a = ra[0] + t * (ra[1] + t * ra[2]);
    double da = (ra[1] + 2.0 * t * ra[2]) / century_s;
    double de = dec[0] + t * (dec[1] + t * dec[2]);
    double dde = (dec[1] + 2.0 * t * dec[2]) / century_s;
    double w = pm[0] + d * (pm[1] + d * pm[2]);
    double dww = (pm[1] + 2.0 * d * pm[2]) / day_s;
    for (std::size_t i = 0; i < angles.size(); ++i) {
        double th = 0.0, dth = 0.0, tk = 1.0;
        for (std::size_t k = 0; k < angles[i].size(); ++k) {
            th += angles[i][k] * tk;
            if (k + 1 < angles[i].size()) dth += static_cast<double>(k + 1) * angles[i][k + 1] * tk;
            tk *= t;
        }
        dth /= century_s;  // deg/s
        const double s = std::sin(th * deg), c = std::cos(th * deg);
        if (i < nut_ra.size()) {
            a += nut_ra[i] * s;
            da += nut_ra[i] * c * dth * deg;
        }
        if (i < nut_dec.size()) {
            de += nut_dec[i] * c;
            dde -= nut_dec[i] * s * dth * deg;
        }
        if (i < nut_pm.size()) {
            w += nut_pm[i] * s;
            dww += nut_pm[i] * c * dth * deg;
        }
    }
    ra_rad = a * deg;
    dec_rad = de * deg;
    w_rad = std::fmod(w, 360.0) * deg;
    dra = da * deg;
    ddec = dde * deg;
    dw = dww * deg;
}

FrameTransform body_fixed_transform(const RotationModel& model, double et) {
    double ra, dec, w, dra, ddec, dw;
    model.angles_at(et, ra, dec, w, dra, ddec, dw);
    const double a1 = std::numbers::pi / 2 + ra, a2 = std::numbers::pi / 2 - dec;
    const Eigen::Matrix3d r3w = axis_rotation(3, w), r1 = axis_rotation(1, a2), r3a = axis_rotation(3, a1);
    FrameTransform out;
    out.rotation = r3w * r1 * r3a;
    out.rate = dw * axis_rotation_derivative(3, w) * r1 * r3a +
               r3w * (-ddec * axis_rotation_derivative(1, a2)) * r3a +
               r3w * r1 * (dra * axis_rotation_derivative(3, a1));
    return out;
}

Eigen::Matrix3d body_equator_inertial_rotation(const RotationModel& model, double epoch_tdb_s) {
    return body_fixed_transform(model, epoch_tdb_s).rotation;
}

Eigen::Vector3d spin_axis_j2000(const RotationModel& model, double et) {
    return body_fixed_transform(model, et).rotation.row(2).transpose();
}

double rotation_rate_rad_s(const RotationModel& model, double et) {
    double ra, dec, w, dra, ddec, dw;
    model.angles_at(et, ra, dec, w, dra, ddec, dw);
    return dw;
}

BodyConstants body_constants_from_pool(const KernelPool& pool, int body) {
    BodyConstants c;
    c.id = body;
    const auto radii = pool.numbers(var(body, "RADII"));
    if (radii.size() == 3) c.radii_m = Eigen::Vector3d(radii[0], radii[1], radii[2]) * 1000.0;
    if (auto gm = pool.number(var(body, "GM"))) c.gm_m3_s2 = *gm * 1e9;  // km^3/s^2 -> m^3/s^2
    c.rotation = RotationModel::from_pool(pool, body);
    return c;
}

const KernelPool& builtin_constants_pool() {
    static const KernelPool pool = [] {
        KernelPool p;
        p.load_text(detail::builtin_constants_kernel(), "builtin IAU 2009 constants");
        return p;
    }();
    return pool;
}

}  // namespace aga::ephemeris
