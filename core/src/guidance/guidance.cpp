#include "aga/guidance/guidance.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace aga::guidance {

namespace {

constexpr double pi = std::numbers::pi;

int sgn(double v) { return (v > 0.0) - (v < 0.0); }

double wrap_pi(double a) {
    a = std::remainder(a, 2.0 * pi);
    return a <= -pi ? a + 2.0 * pi : a;
}

double inclination(const Vec3& h) { return std::acos(std::clamp(h.z() / h.norm(), -1.0, 1.0)); }

}  // namespace

// ---------------------------------------------------------------- reversals

void ReversalLogic::initialise(const State& y) {
    m_h0 = y.head<3>().cross(y.tail<3>()).normalized();
    m_target_inclination = m_s.target_inclination_rad ? *m_s.target_inclination_rad : inclination(m_h0);
    m_initialised = true;
}

double ReversalLogic::inclination_error_rad(const State& y) const {
    return inclination(y.head<3>().cross(y.tail<3>())) - m_target_inclination;
}

double ReversalLogic::plane_error_rad(const State& y) const {
    const Vec3 h = y.head<3>().cross(y.tail<3>()).normalized();
    return std::atan2(h.cross(m_h0).norm(), h.dot(m_h0));
}

int ReversalLogic::sign_reducing_inclination_error(const State& y) const {
    // A positive bank puts the lateral lift along -h (to the right of the velocity), and
    // di/dt = (r cos u / h) F_h (Gauss' equation), u the argument of latitude: a bank of sign
    // sign(delta_i cos u) lowers |delta_i|.
    const Vec3 r = y.head<3>();
    const Vec3 h = r.cross(y.tail<3>());
    const Vec3 node = Vec3::UnitZ().cross(h);
    if (node.norm() < 1e-12 * h.norm()) return 0;  // equatorial: the node is undefined
    const double cos_u = r.normalized().dot(node.normalized());
    return sgn(inclination_error_rad(y) * cos_u);
}

int ReversalLogic::update(const State& y) {
    if (!m_initialised) initialise(y);
    int wanted = 0;
    switch (m_s.mode) {
        case ReversalSettings::Mode::none:
            return m_sign;
        case ReversalSettings::Mode::inclination:
            if (std::abs(inclination_error_rad(y)) > m_s.threshold_rad)
                wanted = sign_reducing_inclination_error(y);
            break;
        case ReversalSettings::Mode::plane:
            if (plane_error_rad(y) > m_s.threshold_rad) {
                // dh/dt = r x (F_h h^) with F_h = -L sin(sigma): the plane turns back toward h0
                // when sin(sigma) ((r^ x h^) . h0) < 0.
                const Vec3 r = y.head<3>().normalized();
                const Vec3 h = y.head<3>().cross(y.tail<3>()).normalized();
                wanted = -sgn(r.cross(h).dot(m_h0));
            }
            break;
    }
    if (wanted != 0 && wanted != m_sign) {
        m_sign = wanted;
        ++m_reversals;
    }
    return m_sign;
}

// ---------------------------------------------------------------- node control

std::vector<double> NodeProfile::default_theta_rad(std::size_t n) {
    std::vector<double> t(n);
    for (std::size_t i = 0; i < n; ++i)
        t[i] = n > 1 ? pi * static_cast<double>(i) / static_cast<double>(n - 1) : 0.0;
    return t;
}

NodeController::NodeController(const NodeProfile& p, ReversalSettings reversal)
    : m_alpha_constant(p.alpha_constant_rad), m_reversal(reversal) {
    if (p.theta_rad.size() < 2) throw std::invalid_argument("node control needs at least 2 nodes");
    if (p.bank_rad.size() != p.theta_rad.size())
        throw std::invalid_argument("node control: one bank angle per node is needed");
    m_bank = HermiteSpline(p.theta_rad, p.bank_rad);
    if (!p.alpha_rad.empty()) {
        if (p.alpha_rad.size() != p.theta_rad.size())
            throw std::invalid_argument("node control: one angle of attack per node is needed");
        m_alpha = HermiteSpline(p.theta_rad, p.alpha_rad);
    }
}

double NodeController::bank_magnitude_rad(double theta) const { return std::clamp(m_bank(theta), 0.0, pi); }

double NodeController::alpha_rad(double theta) const {
    return m_alpha.empty() ? m_alpha_constant : m_alpha(theta);
}

ControlCommand NodeController::command(const GuidanceInput& in) {
    const int s = m_reversal.update(in.state);
    const double theta = in.atmospheric_bending_rad;
    return {s * bank_magnitude_rad(theta), alpha_rad(theta), 0.0};
}

// ---------------------------------------------------------------- altitude hold

AltitudeHoldController::AltitudeHoldController(AltitudeHoldSettings s, double mu, double w,
                                               AerodynamicModelPtr aero)
    : m_s(s), m_mu(mu), m_w(w), m_aero(std::move(aero)), m_reversal(s.reversal) {
    if (!(s.natural_frequency_rad_s > 0.0) || !(s.damping >= 0.0))
        throw std::invalid_argument("altitude hold: the natural frequency must be > 0 and the damping >= 0");
    if (s.modulate_alpha && (!m_aero || !(s.alpha_min_rad < s.alpha_max_rad)))
        throw std::invalid_argument(
            "altitude hold: angle-of-attack modulation needs the aerodynamic model and alpha_min < "
            "alpha_max");
}

ControlCommand AltitudeHoldController::command(const GuidanceInput& in) {
    const int sign = m_reversal.update(in.state);
    // The exit keeps the cruise's angle of attack when α is modulated: jumping to a larger α in the
    // dense layer would spike the g-load.
    if (in.atmospheric_bending_rad >= m_s.exit_theta_rad)
        return {sign * m_s.exit_bank_rad, m_s.modulate_alpha ? m_last_alpha : m_s.alpha_rad, 0.0};
    const FlightParameters& f = in.flight;
    const double v = f.speed_mps, r = f.radius_m, g = m_mu / (r * r);
    const double cg = std::cos(f.flight_path_angle_rad), sg = std::sin(f.flight_path_angle_rad);
    const double cd = std::cos(f.latitude_rad), sd = std::sin(f.latitude_rad);
    // V dγ/dt without the lift (Eq. 6.5 with the centrifugal term, heading χ from north):
    // (V²/r - g) cos γ + 2ωV cos δ sin χ + ω² r cos δ (cos δ cos γ + sin δ sin γ cos χ).
    const double rest = (v * v / r - g) * cg + 2.0 * m_w * v * cd * std::sin(f.heading_rad) +
                        m_w * m_w * r * cd * (cd * cg + sd * sg * std::cos(f.heading_rad));
    const double wn = m_s.natural_frequency_rad_s;
    double error = f.altitude_m - m_s.altitude_m;
    if (m_s.max_altitude_error_m > 0.0)
        error = std::clamp(error, -m_s.max_altitude_error_m, m_s.max_altitude_error_m);
    const double wanted = -2.0 * m_s.damping * wn * v * sg - wn * wn * error;
    const double needed = wanted - rest;  // vertical lift acceleration, + up
    double alpha = m_s.alpha_rad, lift = in.lift_acc_mps2;
    if (m_s.modulate_alpha) {
        alpha = needed == 0.0 ? m_s.alpha_min_rad : m_s.alpha_max_rad;
        const double cl_prev =
            in.flow.airspeed_mps > 0.0 ? m_aero->coefficients(in.previous.alpha_rad, 0.0, in.flow).cl : 0.0;
        if (lift > 0.0 && cl_prev > 0.0) {
            // L is q S C_L / m: the previous step's lift fixes q S / m (with any C_L scale), and the
            // model gives C_L(α) in the same flow. C_L rises with α over the range (bisection).
            const double qs = lift / cl_prev;
            auto lift_at = [&](double a) { return qs * m_aero->coefficients(a, 0.0, in.flow).cl; };
            double lo = m_s.alpha_min_rad, hi = m_s.alpha_max_rad;
            if (lift_at(hi) <= std::abs(needed)) {
                alpha = hi;
            } else if (lift_at(lo) >= std::abs(needed)) {
                alpha = lo;
            } else {
                for (int it = 0; it < 40; ++it) {
                    const double mid = 0.5 * (lo + hi);
                    (lift_at(mid) < std::abs(needed) ? lo : hi) = mid;
                }
                alpha = 0.5 * (lo + hi);
                // The lift matches the need: all of it vertical (not 1e-6 of it sideways from
                // the bisection's last digit).
                m_last_alpha = alpha;
                return {needed >= 0.0 ? 0.0 : sign * pi, alpha, 0.0};
            }
            lift = lift_at(alpha);
        } else {
            lift = 0.0;  // above the atmosphere, or a model without lift there: the bank alone below
        }
    }
    double c = 0.0;
    if (lift > 0.0)
        c = needed / lift;
    else  // no lift yet (above the atmosphere): point it where it will be needed
        c = f.altitude_m > m_s.altitude_m ? -1.0 : 1.0;
    c = std::clamp(c, -1.0, 1.0);
    m_last_alpha = alpha;
    return {sign * std::acos(c), alpha, 0.0};
}

// ---------------------------------------------------------------- drag derivatives (Appendix B)

DragEstimator::Values DragEstimator::update(const GuidanceInput& in) {
    Values v;
    const double w = m_m.rotation_rate_rad_s;
    const Vec3 r_vec = in.state.head<3>();
    const double r = r_vec.norm();
    const double speed = in.flight.speed_mps;
    v.speed = speed;
    // The Jacobi energy of the rotating frame: its rate is -D V exactly (lift and Coriolis do no
    // work there), which is what Eq. (B.2) assumes; the inertial energy of Eq. (9.3) would also
    // change with the lift through the rotation of the atmosphere.
    v.energy = 0.5 * speed * speed - m_m.mu_m3_s2 / r -
               0.5 * w * w * (r_vec.x() * r_vec.x() + r_vec.y() * r_vec.y());
    const double d = in.drag_acc_mps2;
    if (!(d > 0.0) || !(in.density_kg_m3 > 0.0)) return v;
    v.drag = d;
    v.lift_over_drag = in.lift_acc_mps2 / d;
    // C_D is proportional to D / (rho V^2); its energy derivatives by backward differences in
    // time (Eqs. 5.7, 5.9) and d/dE = -1/(D V) d/dt (B.2).
    const double k = d / (in.density_kg_m3 * speed * speed);
    m_k.push(k);
    const double dv = d * speed;
    const double cdp = -m_k.first() / (k * dv);
    const double cdpp = m_k.second() / (k * dv * dv);
    const double v2 = speed * speed;
    const double g = m_m.mu_m3_s2 / (r * r);
    const double gam = in.flight.flight_path_angle_rad;
    const double chi = in.flight.heading_rad;
    const double lat = in.flight.latitude_rad;
    const double big_a = 1.0 / m_m.scale_height_m + 2.0 * g / v2;  // -(1/rho) drho/dR + 2g/V^2
    v.drag_rate = d * (2.0 / v2 + cdp) + std::sin(gam) * big_a;    // Eq. (B.19)
    // Coriolis term of gamma' (B.9), sin(chi) with the heading from north.
    const double c_gamma = -2.0 * w / (speed * d) * std::sin(chi) * std::cos(lat);
    v.a = d * (cdpp - cdp * cdp) + v.drag_rate * (cdp + 2.0 / v2) - 4.0 * d / (v2 * v2) +
          big_a * (g - v2 / r) / (d * v2) + big_a * c_gamma;  // Eq. (9.6)
    v.b = -big_a / v2;                                        // Eq. (9.7)
    return v;
}

// ---------------------------------------------------------------- drag reference

namespace {

class ReferenceRecorder final : public Controller {
public:
    ReferenceRecorder(Controller& inner, DragEstimator est) : m_inner(inner), m_est(est) {}
    ControlCommand command(const GuidanceInput& in) override {
        const DragEstimator::Values v = m_est.update(in);
        const ControlCommand c = m_inner.command(in);
        if (v.drag > 0.0) {
            e.push_back(v.energy);
            d.push_back(v.drag);
            d1.push_back(v.drag_rate);
            d2.push_back(v.a + v.b * v.lift_over_drag * std::cos(c.bank_rad));  // Eq. (9.4)
            bank.push_back(c.bank_rad);
        }
        theta.push_back(in.atmospheric_bending_rad);
        bank_theta.push_back(std::abs(c.bank_rad));
        return c;
    }
    std::vector<double> e, d, d1, d2, bank, theta, bank_theta;

private:
    Controller& m_inner;
    DragEstimator m_est;
};

}  // namespace

DragReference record_drag_reference(const SimulationSettings& settings, const PassModels& models,
                                    Controller& reference_controller, const DragTrackingSettings& tracking,
                                    SimulationResult* result) {
    ReferenceRecorder rec(reference_controller,
                          DragEstimator(tracking.model, settings.integrator.guidance_interval_s));
    SimulationResult r = simulate(settings, models, rec);
    DragReference ref;
    // Energy falls along the pass; keep the strictly falling samples and store them ascending.
    double last = INFINITY;
    std::vector<std::size_t> keep;
    for (std::size_t i = 0; i < rec.e.size(); ++i)
        if (rec.e[i] < last) {
            keep.push_back(i);
            last = rec.e[i];
        }
    for (auto it = keep.rbegin(); it != keep.rend(); ++it) {
        ref.energy_j_kg.push_back(rec.e[*it]);
        ref.drag_mps2.push_back(rec.d[*it]);
        ref.drag_rate_per_m.push_back(rec.d1[*it]);
        ref.drag_second_per_m_j.push_back(rec.d2[*it]);
        ref.bank_rad.push_back(rec.bank[*it]);
    }
    double lt = -INFINITY;
    for (std::size_t i = 0; i < rec.theta.size(); ++i)
        if (rec.theta[i] > lt) {
            ref.theta_rad.push_back(rec.theta[i]);
            ref.bank_by_theta_rad.push_back(rec.bank_theta[i]);
            lt = rec.theta[i];
        }
    if (result) *result = std::move(r);
    return ref;
}

// ---------------------------------------------------------------- drag tracking

DragTrackingController::DragTrackingController(std::shared_ptr<const DragReference> ref,
                                               DragTrackingSettings s, double alpha_rad,
                                               double guidance_interval_s, HermiteSpline alpha_by_theta)
    : m_ref(std::move(ref)),
      m_s(s),
      m_alpha(alpha_rad),
      m_dt(guidance_interval_s),
      m_alpha_theta(std::move(alpha_by_theta)),
      m_est(s.model, guidance_interval_s),
      m_reversal(s.reversal) {
    if (!m_ref || m_ref->energy_j_kg.size() < 2)
        throw std::invalid_argument("drag tracking needs a reference drag profile of at least 2 points");
    m_d = HermiteSpline(m_ref->energy_j_kg, m_ref->drag_mps2);
    m_d1 = HermiteSpline(m_ref->energy_j_kg, m_ref->drag_rate_per_m);
    m_d2 = HermiteSpline(m_ref->energy_j_kg, m_ref->drag_second_per_m_j);
    if (m_ref->theta_rad.size() >= 2)
        m_bank_theta = HermiteSpline(m_ref->theta_rad, m_ref->bank_by_theta_rad);
}

double DragTrackingController::rate_limited(double desired, double dt) {
    // Eq. (9.10): a reversal turns the bank at a finite rate along the shorter way round; outside
    // reversals the command follows the law directly.
    if (!(m_s.bank_rate_rad_s > 0.0) || !m_started) return desired;
    if (!m_reversing && sgn(desired) != 0 && sgn(m_bank) != 0 && sgn(desired) != sgn(m_bank))
        m_reversing = true;
    if (!m_reversing) return desired;
    const double diff = wrap_pi(desired - m_bank);
    const double step = m_s.bank_rate_rad_s * dt;
    if (std::abs(diff) <= step) {
        m_reversing = false;
        return desired;
    }
    return wrap_pi(m_bank + (diff > 0.0 ? step : -step));
}

ControlCommand DragTrackingController::command(const GuidanceInput& in) {
    const DragEstimator::Values v = m_est.update(in);
    const double theta = in.atmospheric_bending_rad;
    const int s = m_reversal.update(in.state);
    if (m_phase == Phase::arrival && v.drag >= m_s.drag_threshold_mps2)
        m_phase = Phase::tracking;
    else if (m_phase == Phase::tracking && v.drag < m_s.drag_threshold_mps2)
        m_phase = Phase::exit;

    double desired = 0.0;
    if (m_phase == Phase::tracking) {
        // Eq. (9.8) with the time-domain gains of Eq. (9.1) carried to energy: d/dE = -1/(DV) d/dt
        // turns w into w/(DV) and flips the sign of the damping term (energy falls with time).
        const double e = v.energy;
        const double we = m_s.omega_rad_s / (v.drag * v.speed);
        const double u =
            (m_d2(e) - v.a - 2.0 * m_s.zeta * we * (m_d1(e) - v.drag_rate) + we * we * (m_d(e) - v.drag)) /
            v.b;
        const double c = v.lift_over_drag != 0.0 ? u / v.lift_over_drag : 1.0;
        // Saturation of Section 9.1: 0 deg when more lift up is asked than there is, 180 deg for the
        // opposite.
        const double mag = c >= 1.0 ? 0.0 : (c <= -1.0 ? pi : std::acos(c));
        desired = s * mag;
    } else if (m_phase == Phase::exit && m_s.exit_lateral) {
        // Eq. (9.9): the bank that turns the inclination back, 90 deg at kappa_0 |delta i| >= 1.
        const double di = std::abs(m_reversal.inclination_error_rad(in.state));
        const int ls = m_reversal.sign_reducing_inclination_error(in.state);
        desired = ls * std::asin(std::clamp(m_s.exit_gain_per_rad * di, 0.0, 1.0));
    } else {
        // Open loop on the reference (below the drag threshold the bank barely matters).
        desired = s * (m_bank_theta.empty() ? 0.0 : std::clamp(m_bank_theta(theta), 0.0, pi));
    }
    m_bank = rate_limited(desired, m_dt);
    m_started = true;
    const double alpha = m_alpha_theta.empty() ? m_alpha : m_alpha_theta(theta);
    return {m_bank, alpha, 0.0};
}

}  // namespace aga::guidance
