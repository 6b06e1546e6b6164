#include "aga/conics.hpp"

#include <cmath>
#include <limits>

#include "aga/constants.hpp"

namespace aga {

Conic conic_from_state(const State& s, double mu) {
    const Vec3 r = s.head<3>();
    const Vec3 v = s.tail<3>();
    Conic c;
    const double rn = r.norm();
    c.energy_j_kg = 0.5 * v.squaredNorm() - mu / rn;
    c.v_inf_mps =
        c.energy_j_kg > 0.0 ? std::sqrt(2.0 * c.energy_j_kg) : std::numeric_limits<double>::quiet_NaN();
    c.angular_momentum = r.cross(v);
    c.eccentricity_vector = v.cross(c.angular_momentum) / mu - r / rn;
    c.eccentricity = c.eccentricity_vector.norm();
    c.sma_m = -mu / (2.0 * c.energy_j_kg);
    c.periapsis_radius_m = c.angular_momentum.squaredNorm() / mu / (1.0 + c.eccentricity);
    const Vec3& h = c.angular_momentum;
    c.inclination_rad = std::atan2(std::hypot(h.x(), h.y()), h.z());
    // Node vector N = z x h = (-h_y, h_x, 0).
    double raan = std::atan2(h.x(), -h.y());
    if (raan < 0.0) raan += 2.0 * constants::pi;
    c.raan_rad = raan;
    return c;
}

namespace {
Vec3 asymptote(const Conic& c, double sign) {
    if (!c.hyperbolic()) return Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
    const double e = c.eccentricity;
    const Vec3 p = c.eccentricity_vector / e;
    const Vec3 q = c.angular_momentum.normalized().cross(p);
    return (sign * p + std::sqrt(e * e - 1.0) * q) / e;
}
}  // namespace

Vec3 incoming_asymptote(const Conic& c) { return asymptote(c, 1.0); }
Vec3 outgoing_asymptote(const Conic& c) { return asymptote(c, -1.0); }

double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

double v_inf_at_infinity_mps(const State& s, double mu, double j2, double j2_radius_m) {
    const Vec3 r = s.head<3>();
    const double r2 = r.squaredNorm(), rn = std::sqrt(r2);
    const double phi =
        -mu / rn + mu * j2 * j2_radius_m * j2_radius_m * (3.0 * r.z() * r.z() / r2 - 1.0) / (2.0 * r2 * rn);
    const double e = 0.5 * s.tail<3>().squaredNorm() + phi;
    return e > 0.0 ? std::sqrt(2.0 * e) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace aga
