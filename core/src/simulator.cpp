#include "aga/simulator.hpp"

#include <algorithm>
#include <array>
#include <boost/math/tools/minima.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>

#include "aga/constants.hpp"
#include "aga/heating.hpp"
#include "aga/patch/patch.hpp"
#include "aga/root_finding.hpp"
#include "lanes/stepped_pass.hpp"

namespace aga {

std::string exit_reason_name(ExitReason r) {
    // The names a result's exit_reason carries, in the order of the enumerators.
    static constexpr std::array<const char*, 7> names = {"exited_atmosphere",  "impact",    "captured",
                                                         "time_limit",         "cancelled", "step_limit",
                                                         "step_size_collapsed"};
    static_assert(names.size() == static_cast<std::size_t>(ExitReason::step_size_collapsed) + 1);
    const auto i = static_cast<std::size_t>(r);
    return i < names.size() ? names[i] : "?";
}

ThirdBody taylor_third_body(const TaylorThirdBodySettings& s) {
    ThirdBody tb;
    tb.name = s.name;
    tb.mu_m3_s2 = s.mu_m3_s2;
    const Vec3 p0 = s.position_m, v0 = s.velocity_mps;
    const Vec3 a0 = -(s.mu_m3_s2 + s.central_mu_m3_s2) * p0 / std::pow(p0.norm(), 3);
    tb.position_m = [p0, v0, a0](double t) { return Vec3(p0 + v0 * t + 0.5 * t * t * a0); };
    return tb;
}

ThirdBody fixed_third_body(std::string name, double mu_m3_s2, const Vec3& position_m) {
    ThirdBody tb;
    tb.name = std::move(name);
    tb.mu_m3_s2 = mu_m3_s2;
    tb.position_m = [position_m](double) { return position_m; };
    return tb;
}

Dynamics::Dynamics(const SimulationSettings& s, PassModels models)
    : m_s(s),
      m_models(std::move(models)),
      m_omega(s.body.rotation_rate_rad_s),
      m_gas_constant(m_models.atmosphere ? m_models.atmosphere->gas().gas_constant_j_kg_k() : 0.0),
      m_gamma(m_models.atmosphere ? m_models.atmosphere->gas().ratio_of_specific_heats : 1.4),
      m_model_reads_flow(!m_models.aerodynamics || m_models.aerodynamics->reads_flow_conditions()),
      m_radiative_nose(s.heating.radiative, s.vehicle.nose_radius_m, s.heating.extrapolate_radiative_table),
      m_radiative_leading_edge(s.heating.radiative, s.heating.leading_edge_radius_m,
                               s.heating.extrapolate_radiative_table) {}

FlowConditions Dynamics::flow(double altitude, double rho, double speed) const {
    const AtmosphereProperties p = m_models.atmosphere->properties_with_density(altitude, rho);
    FlowConditions f;
    f.airspeed_mps = speed;
    f.mach = speed / p.speed_of_sound_mps;
    f.density_kg_m3 = rho;
    f.temperature_k = p.temperature_k;
    f.mean_free_path_m = p.mean_free_path_m;
    f.gas_constant_j_kg_k = m_gas_constant;
    f.ratio_of_specific_heats = m_gamma;
    return f;
}

// Eqs. (3.2), (3.4) and (3.6): the gravitational acceleration at r (|r|^2 = r2, |r| = rn).
[[gnu::always_inline]] inline void Dynamics::fill_gravity(DynamicsPoint& p, double t, const Vec3& r,
                                                          double r2, double rn) const {
    const double mu = m_s.body.mu_m3_s2;

    Vec3 acc = (-mu / (r2 * rn)) * r;  // Eq. (3.2)

    if (m_s.perturbations.j2 && m_s.body.j2 != 0.0) {
        // Eq. (3.4), per unit mass.
        const double rp = m_s.body.equatorial_radius_m;
        const double z2r2 = r.z() * r.z() / r2;
        const double k = -1.5 * mu * m_s.body.j2 * rp * rp / (r2 * r2 * rn);
        acc += k * Vec3(r.x() * (1.0 - 5.0 * z2r2), r.y() * (1.0 - 5.0 * z2r2), r.z() * (3.0 - 5.0 * z2r2));
    }

    for (const auto& tb : m_s.perturbations.third_bodies) {
        // Eq. (3.6): mu_3 (R_23 / R_23^3 - R_3 / R_3^3), R_23 from the vehicle to the third body.
        const Vec3 r3 = tb.position_m(t);
        const Vec3 r23 = r3 - r;
        acc += tb.mu_m3_s2 * (r23 / std::pow(r23.squaredNorm(), 1.5) - r3 / std::pow(r3.squaredNorm(), 1.5));
    }
    p.gravity_mps2 = acc;
}

template <bool Motion>
[[gnu::always_inline]] inline void Dynamics::fill_point(DynamicsPoint& p, [[maybe_unused]] double t,
                                                        const State& y, bool with_flow) const {
    const Vec3 r = y.head<3>();
    const Vec3 v = y.tail<3>();
    p.velocity = v;
    const double r2 = r.squaredNorm();
    const double rn = std::sqrt(r2);
    if constexpr (Motion) fill_gravity(p, t, r, r2, rn);

    p.altitude_m =
        m_s.body.geodetic_altitude ? model_altitude_m(m_s.body, r.x(), r.y(), r.z()) : rn - m_s.body.radius_m;
    const double rho = m_models.atmosphere->density(p.altitude_m);
    p.density_kg_m3 = rho;
    // Airspeed relative to the rotating atmosphere, Eq. (2.19), in inertial components.
    p.v_air = v - Vec3(0.0, 0.0, m_omega).cross(r);
    if (!(rho > 0.0)) return;
    const double speed = p.v_air.norm();
    p.airspeed_mps = speed;
    if (with_flow || m_model_reads_flow) {
        p.flow = flow(p.altitude_m, rho, speed);
        p.has_flow = true;
    } else {
        p.flow.airspeed_mps = speed;
        p.flow.density_kg_m3 = rho;
    }
    p.q_area_over_mass = 0.5 * rho * speed * speed * m_s.vehicle.reference_area_m2 / m_s.vehicle.mass_kg;
    if constexpr (!Motion) return;
    // Eq. (2.13) without the trigonometry: X_A = X_T along the airspeed, Z_T the local down
    // direction made normal to it, Y_T = Z_T x X_T; the bank angle turns Y_T, Z_T about X_T
    // (Eq. 2.8; derivative() below).
    p.x_t = p.v_air / speed;
    const Vec3 down = -r / rn;
    Vec3 z_perp = down - down.dot(p.x_t) * p.x_t;
    // Flight along the local vertical leaves the vertical plane undefined (Eq. 2.7 with
    // gamma = -90 deg); any normal then serves, and the inertial Z axis gives one.
    if (z_perp.squaredNorm() < 1e-20) z_perp = Vec3::UnitZ() - Vec3::UnitZ().dot(p.x_t) * p.x_t;
    p.z_t = z_perp.normalized();
    p.y_t = p.z_t.cross(p.x_t);
}

DynamicsPoint Dynamics::point(double t, const State& y, bool with_flow) const {
    DynamicsPoint p;
    fill_point<true>(p, t, y, with_flow);
    return p;
}

void Dynamics::outputs(double t, const State& y, const HeldCommand& c, AeroState& aero) const {
    DynamicsPoint p;
    fill_point<false>(p, t, y, false);
    apply_command<false>(p, c, &aero);
}

State Dynamics::derivative(double t, const State& y, const ControlCommand& cmd, AeroState* out) const {
    return derivative(t, y, HeldCommand(cmd), out);
}

State Dynamics::derivative(double t, const State& y, const HeldCommand& c, AeroState* out) const {
    DynamicsPoint p;
    fill_point<true>(p, t, y, out != nullptr);
    return apply_command<true>(p, c, out);
}

State Dynamics::derivative(const DynamicsPoint& p, const HeldCommand& c, AeroState* out) const {
    return apply_command<true>(p, c, out);
}

template <bool Motion>
[[gnu::always_inline]] inline State Dynamics::apply_command(const DynamicsPoint& p, const HeldCommand& held,
                                                            AeroState* out) const {
    const ControlCommand& cmd = held.command;
    Vec3 acc;
    if constexpr (Motion) acc = p.gravity_mps2;
    const double rho = p.density_kg_m3;
    AeroState a;
    a.altitude_m = p.altitude_m;
    a.density_kg_m3 = rho;
    if (rho > 0.0) {
        const double speed = p.airspeed_mps;
        // The outputs need the whole free stream, whether or not the model reads it (but for
        // outputs(), which leaves the Mach and Knudsen numbers out).
        const FlowConditions flow =
            (Motion && out && !p.has_flow) ? this->flow(p.altitude_m, rho, speed) : p.flow;
        const AeroCoefficients c = m_models.aerodynamics->coefficients(cmd.alpha_rad, cmd.beta_rad, flow);
        const double cl = c.cl * m_s.vehicle.cl_scale;
        const double cd = c.cd * m_s.vehicle.cd_scale;
        const double qs_m = p.q_area_over_mass;
        const double lift = qs_m * cl;  // Eq. (2.11)
        const double drag = qs_m * cd;  // Eq. (2.12)
        if constexpr (Motion) {
            const double side = qs_m * c.cs;
            // The force is [-D, S, -L] in the aerodynamic frame: Y_T, Z_T turned by the bank (Eq. 2.8).
            const double cs = held.cos_bank, sn = held.sin_bank;
            const Vec3 y_a = cs * p.y_t + sn * p.z_t;
            const Vec3 z_a = -sn * p.y_t + cs * p.z_t;
            acc += -drag * p.x_t + side * y_a - lift * z_a;
        }
        if (out) {
            a.airspeed_mps = speed;
            a.mach = (Motion || p.has_flow) ? flow.mach : std::numeric_limits<double>::quiet_NaN();
            a.knudsen_mean_free_path_m =
                (Motion || p.has_flow) ? flow.mean_free_path_m : std::numeric_limits<double>::quiet_NaN();
            a.cl = cl;
            a.cd = cd;
            a.cs = c.cs;
            a.lift_acc_mps2 = lift;
            a.drag_acc_mps2 = drag;
            a.g_load = g_load(lift, drag);
            const double rn_nose = m_s.vehicle.nose_radius_m;
            a.convective_w_m2 = convective_heat_flux(m_s.heating.convective_coefficient, rho, rn_nose, speed);
            a.radiative_w_m2 = m_radiative_nose(rho, speed);
            if (const double rle = m_s.heating.leading_edge_radius_m; rle > 0.0)
                a.leading_edge_w_m2 =
                    convective_heat_flux(m_s.heating.convective_coefficient, rho, rle, speed) +
                    m_radiative_leading_edge(rho, speed);
        }
    } else if (out) {
        a.airspeed_mps = p.v_air.norm();
        a.mach = std::numeric_limits<double>::quiet_NaN();
        a.knudsen_mean_free_path_m = std::numeric_limits<double>::infinity();
    }
    if (out) *out = a;
    if constexpr (!Motion) {
        return State::Zero();
    } else {
        State d;
        d.head<3>() = p.velocity;  // Eq. (2.14)
        d.tail<3>() = acc;         // Eq. (2.10) divided by the mass
        return d;
    }
}

namespace {

void check_settings(const SimulationSettings& s, const PassModels& m) {
    auto positive = [](double v, const char* what) {
        if (!(v > 0.0) || !std::isfinite(v))
            throw std::invalid_argument(std::string(what) + " must be a positive finite number, got " +
                                        std::to_string(v));
    };
    positive(s.body.mu_m3_s2, "body.mu_m3_s2");
    positive(s.body.radius_m, "body.radius_m");
    positive(s.vehicle.mass_kg, "vehicle.mass_kg");
    positive(s.vehicle.reference_area_m2, "vehicle.reference_area_m2");
    positive(s.vehicle.nose_radius_m, "vehicle.nose_radius_m");
    positive(s.integrator.guidance_interval_s, "integrator.guidance_interval_s");
    positive(s.integrator.output_interval_s, "integrator.output_interval_s");
    positive(s.integrator.max_time_s, "integrator.max_time_s");
    positive(s.integrator.tolerance.relative, "integrator.tolerance");
    if (!m.atmosphere) throw std::invalid_argument("atmosphere is not set");
    if (!m.aerodynamics) throw std::invalid_argument("vehicle.aerodynamics is not set");
    if (!s.initial_state.allFinite()) throw std::invalid_argument("initial_state is not finite");
    if (s.initial_state.head<3>().norm() <= s.body.radius_m)
        throw std::invalid_argument("initial_state is below the surface of " + s.body.name);
}

}  // namespace

State dense_state(double h, const State& y0, const State& f0, const State& y1, const State& f1, double s) {
    // Quintic Hermite basis on [0, 1] (values, first and second derivatives at the two ends) and
    // the derivatives of the basis for the velocity.
    const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
    const double h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;  // r(0); r(1) takes 1 - h0
    const double h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;      // r'(0)
    const double h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5;
    const double h3 = 0.5 * s3 - s4 + 0.5 * s5;         // r''(1)
    const double h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;  // r'(1)
    const double d0 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
    const double d1 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4;
    const double d2 = s - 4.5 * s2 + 6.0 * s3 - 2.5 * s4;
    const double d3 = 1.5 * s2 - 4.0 * s3 + 2.5 * s4;
    const double d4 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4;
    const Vec3 r0 = y0.head<3>(), v0 = y0.tail<3>(), a0 = f0.tail<3>();
    const Vec3 r1 = y1.head<3>(), v1 = y1.tail<3>(), a1 = f1.tail<3>();
    State out;
    out.head<3>() = h0 * r0 + (1.0 - h0) * r1 + h * (h1 * v0 + h4 * v1) + (h * h) * (h2 * a0 + h3 * a1);
    out.tail<3>() = (d0 / h) * (r0 - r1) + d1 * v0 + d4 * v1 + h * (d2 * a0 + d3 * a1);
    return out;
}

DenseStep::DenseStep(double mu, double h, const State& y0, const State& f0, const State& y1, const State& f1)
    : m_mu(mu), m_h(h), m_y0(y0), m_f0(f0), m_y1(y1), m_f1(f1) {
    auto kepler_acc = [mu](const Vec3& r) { return Vec3((-mu / std::pow(r.squaredNorm(), 1.5)) * r); };
    if (!(mu > 0.0)) return;  // asked for the plain interpolant
    try {
        const State k1 = patch::propagate_kepler(y0, mu, h);
        if (!k1.allFinite()) return;
        m_df0 << Vec3::Zero(), f0.tail<3>() - kepler_acc(y0.head<3>());
        m_d1 = y1 - k1;
        m_df1 << m_d1.tail<3>(), f1.tail<3>() - kepler_acc(k1.head<3>());
        m_kepler = true;
    } catch (const std::exception&) {
        // A conic that does not converge (e.g. a near-radial fall): the plain interpolant.
    }
}

State DenseStep::at(double s) const {
    if (s <= 0.0) return m_y0;
    if (s >= 1.0) return m_y1;
    if (!m_kepler) return dense_state(m_h, m_y0, m_f0, m_y1, m_f1, s);
    try {
        const State k = patch::propagate_kepler(m_y0, m_mu, s * m_h);
        return k + dense_state(m_h, State::Zero(), m_df0, m_d1, m_df1, s);
    } catch (const std::exception&) {
        return dense_state(m_h, m_y0, m_f0, m_y1, m_f1, s);
    }
}

Vec3 dense_acceleration(double h, const State& y0, const State& f0, const State& y1, const State& f1,
                        double s) {
    // Second derivatives of the quintic Hermite basis of dense_state.
    const double s2 = s * s, s3 = s2 * s;
    const double e0 = -60.0 * s + 180.0 * s2 - 120.0 * s3;
    const double e1 = -36.0 * s + 96.0 * s2 - 60.0 * s3;
    const double e2 = 1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s3;
    const double e3 = 3.0 * s - 12.0 * s2 + 10.0 * s3;
    const double e4 = -24.0 * s + 84.0 * s2 - 60.0 * s3;
    return (e0 / (h * h)) * (y0.head<3>() - y1.head<3>()) +
           (1.0 / h) * (e1 * y0.tail<3>() + e4 * y1.tail<3>()) + e2 * f0.tail<3>() + e3 * f1.tail<3>();
}

Vec3 DenseStep::acceleration(double s) const {
    if (!m_kepler) return dense_acceleration(m_h, m_y0, m_f0, m_y1, m_f1, s);
    try {
        const Vec3 rk = patch::propagate_kepler(m_y0, m_mu, s * m_h).head<3>();
        return (-m_mu / std::pow(rk.squaredNorm(), 1.5)) * rk +
               dense_acceleration(m_h, State::Zero(), m_df0, m_d1, m_df1, s);
    } catch (const std::exception&) {
        return dense_acceleration(m_h, m_y0, m_f0, m_y1, m_f1, s);
    }
}

namespace {

// Where the steps of a pass may end (StepMode), and what follows from it; the one difference
// between the passes the driver (Pass::drive) flies.
//  - on_instants: every step ends on or before the next guidance or output instant (the seed's
//    scheme, Section 5.1). The command may change at the instant a step ended on, so each step's
//    first stage is evaluated afresh with it, at the point of the last output evaluation; every
//    step end is a node (extremes, heat-load trapezoid, guidance input, capture test), and the
//    least altitude is taken at the step ends.
//  - free: the command cannot change the motion (constant, or vacuum), so steps run up to
//    max_time_s across the instants. The derivative at a step's end is the next step's first
//    stage, the instants inside a step are visited on its continuous extension (DenseStep, held to
//    the tolerance by a defect control), only the instants are nodes, and the periapsis inside a
//    step is located for the least altitude. In the atmosphere the summary is taken on each step
//    (step_summary), in vacuum at the nodes.
struct StepPolicy {
    bool on_instants = true;
    // Free steps in vacuum with a constant command and no samples kept: nothing happens at the
    // instants (no extremes but the least altitude, which the periapsis search gives; no heat; E_J
    // conserved), so they are not visited: only the step ends are tested, and the cancel is polled
    // at each.
    bool skip_instants = false;
    // The conic under the interpolant pays where gravity is nearly all of the force (vacuum: J2 and
    // third bodies are left to the Hermite part). In the atmosphere drag and lift are of the order
    // of gravity, and a Kepler solve per instant cost more than the shorter steps the plain
    // interpolant needs under the defect control (docs/performance.md): 0, the plain interpolant.
    double dense_mu = 0.0;
    // Free steps with no samples kept: a node needs the aerodynamic state alone (Dynamics::outputs),
    // neither the derivative there (free steps start from the last step's end, not from a node's
    // point) nor the Mach and Knudsen numbers (only samples show them).
    bool outputs_only = false;
    // Free steps in the atmosphere with a constant command and no samples kept: nothing acts and
    // nothing is recorded on an instant (the summary is taken on each step, Pass::summarise_step),
    // so the instants inside a step are passed over (their counters advanced) unless the step's
    // end is a stop (an exit, an impact, a capture): that step is visited instant by instant as a
    // recorded pass visits it, so that the stop is located from the same bracket.
    bool pass_over_instants = false;
    // Where the summary (heat loads, extremes) is taken:
    //  - on each step (Pass::summarise_step), free steps in the atmosphere: a Lobatto rule on the
    //    step's interpolant, the maxima located on it, so that the instants need not be visited
    //    (pass_over_instants) and a recorded and a summary-only pass give the same summary;
    //  - at the nodes (Pass::node), every other pass: a trapezoid over the nodes and the extremes
    //    there. Steps on the instants end on every node, whose aerodynamic state each step
    //    computes anyway (the next step's first stage shares it), so this costs nothing more; it
    //    is the summary of the guided passes (the planner, the Monte Carlo). In vacuum there is
    //    no heat and the least altitude is located (periapsis).
    bool step_summary = false;
};

// The quadrature of a free step's summary on [0, 1] (Pass::summarise_step): four-point
// Gauss-Lobatto, nodes 0, (1 -+ 1/sqrt 5)/2, 1, weights 1/12, 5/12, 5/12, 1/12, exact for
// polynomials of degree 5, the degree of the quintic Hermite interpolant the interior states come
// from (DenseStep). The rule's error on [0, h] is -h^7 f^(6) / 1,512,000 (Abramowitz and Stegun
// 25.4.32), below the interpolant's own O(h^6) for steps shorter than the flux's time scale (a
// scale height over the sink rate, ~10 s). The ends' values every step already has (the end of
// one step is the start of the next).
struct StepRule {
    static constexpr int interior = 2;
    std::array<double, interior> s;  // interior fractions
    std::array<double, interior> w;  // their weights
    double w_end;                    // the weight of each end
};
constexpr double inv_sqrt5 = 0.44721359549995793928183473374625524708812367192230514485;
constexpr StepRule lobatto4{
    {0.5 * (1.0 - inv_sqrt5), 0.5 * (1.0 + inv_sqrt5)}, {5.0 / 12.0, 5.0 / 12.0}, 1.0 / 12.0};

// The quantities whose extremes a summary reports and which are located on the interpolant:
// g-load, total, convective and radiative heat flux at the nose, heat flux at the leading edge.
constexpr int n_peaks = 5;
using PeakValues = std::array<double, n_peaks>;
PeakValues peak_values(const AeroState& a) {
    return {a.g_load, a.convective_w_m2 + a.radiative_w_m2, a.convective_w_m2, a.radiative_w_m2,
            a.leading_edge_w_m2};
}

// The part of a step the summary is taken over: fractions [0, s_end] of the step's interpolant,
// flown with one held command.
struct Segment {
    std::optional<DenseStep> dense;
    double t0 = 0.0, h = 0.0, s_end = 1.0;
    HeldCommand held;
    double s_last = 0.0;  // the fraction of its last sample before the end
    PeakValues last{};    // the values there
};

// An accepted step (Pass::step): where it ended and what continues it.
struct StepEnd {
    double t = 0.0;  // the end time (the limit itself when the step was clipped to it)
    State y;         // the state there
    State k;         // free steps: the derivative there (the next first stage, the interpolant's end)
    // An FSAL method's last stage was at (t, y) with the step's command: its point, outputs and
    // value are kept (Pass::m_end_*), bit for bit those of an evaluation there.
    bool fsal = false;
    std::optional<DenseStep> dense;  // free steps: built once an instant inside the step needs it
    // A step taken by an outside driver (lanes::SteppedPass): the aerodynamic states it computed
    // at the end and at the summary rule's interior fractions, used by the summary of a step that
    // does not stop inside (null: the pass computes them).
    const lanes::LaneStepOutputs* lane = nullptr;
};

// One pass in progress. Its steps are taken by one driver (drive) over one step primitive (step:
// an error-controlled step from the current point towards a time limit), as in the step /
// propagate split of adaptive integrators. The lanes' driver (batch.cpp) sits beside drive: it
// takes the steps of four passes at once and hands each accepted step to after_step. The policy (StepPolicy)
// says where a step may end and what follows from that; everything else is written once: the stop conditions
// of Section 6.2 and their location, the capture test, the guidance calls, the samples (visit, node), the
// summary (at the nodes, or on each step: summarise_step), the limits and the cancel poll.
class Pass {
public:
    Pass(const SimulationSettings& settings, const PassModels& models, Controller& controller);
    SimulationResult run();

    // run() in its parts, for an outside driver of the steps (lanes::SteppedPass): the set-up,
    // what follows each accepted step (true when the pass ended in it), the result.
    void start();
    bool after_step(const State& k1, StepEnd& e);
    SimulationResult finish();
    bool lane_drivable() const { return m_policy.pass_over_instants && m_policy.step_summary; }
    double time() const { return m_t; }
    const State& state() const { return m_y; }
    double step_size() const { return m_h; }
    void set_step_size(double h) { m_h = h; }
    double next_instant() const { return std::min(m_next_guidance, m_next_output); }
    void add_evaluations(long n) { m_nfe += n; }
    void count_rejected() { ++m_sum.rejected_steps; }
    bool collapsed(double h_try);
    State derivative_here() {
        ++m_nfe;
        return m_dyn.derivative(m_t, m_y, m_held);
    }

private:
    // The right-hand side the integrator steps: counts evaluations, uses the held command.
    auto rhs() {
        return [this](double time, const State& st) {
            ++m_nfe;
            return m_dyn.derivative(time, st, m_held);
        };
    }
    // The altitude of the stop conditions: above the sphere (the seed's) or geodetic.
    double altitude_of(const State& st) const {
        return m_s.body.geodetic_altitude ? model_altitude_m(m_s.body, st[0], st[1], st[2])
                                          : st.head<3>().norm() - m_radius;
    }
    GuidanceInput guidance_input(double time, const State& state, const AeroState& aero) const;
    void record(double time, const State& state, const AeroState& aero);
    void update_extremes(const AeroState& a);
    // Adds the heat-load trapezoids from the last node to this one over dt, with the current aero state.
    void add_heat_loads(double dt) {
        const double q_new = m_aero.convective_w_m2 + m_aero.radiative_w_m2;
        m_sum.heat_load_j_m2 += 0.5 * (m_q_prev + q_new) * dt;
        m_q_prev = q_new;
        m_sum.leading_edge_heat_load_j_m2 += 0.5 * (m_q_le_prev + m_aero.leading_edge_w_m2) * dt;
        m_q_le_prev = m_aero.leading_edge_w_m2;
    }
    // The summary over the free step just taken (its interpolant in `seg`, the aerodynamic state at its
    // end in `end`): the heat loads by the step's quadrature (StepRule), the extremes at the
    // quadrature's nodes and the end, and a maximum found between two of them located on the
    // interpolant (refine_peak).
    void summarise_step(Segment& seg, const AeroState& end, const AeroState* interior);
    // The same for the step from (m_t, m_y) with first stage k1 that ended (or stopped) at
    // (t_fin, y_fin): its segment and the aerodynamic state at its end.
    void summarise_step(const State& k1, StepEnd& e, double t_fin, const State& y_fin);
    // The aerodynamic state at fraction s of a segment's interpolant, with its command.
    AeroState aero_at(const Segment& seg, double s) const {
        AeroState a;
        m_dyn.outputs(seg.t0 + s * seg.h, seg.dense->at(s), seg.held, a);
        return a;
    }
    // The largest value of peak k on [a, b] of a segment (Brent's method on the interpolant).
    double refine_peak(const Segment& seg, int k, double a, double b) const;
    // A node of the pass at (time, st): the output evaluation with the held command (kept in
    // m_point and m_aero; an FSAL method's last stage when `at_fsal_end`): what a sample, a
    // guidance call and the stop's end need; but for step_summary, the extremes and the heat-load
    // trapezoid from the last node.
    void node(double time, const State& st, bool at_fsal_end);
    // In the frame rotating with the atmosphere the Jacobi integral
    //   E_J = V_R^2 / 2 - mu / r - omega^2 (x^2 + y^2) / 2
    // is conserved by gravity (and by J2, which is axisymmetric), untouched by lift, and only
    // lowered by drag. A vehicle whose E_J is below its least possible value at the starting
    // radius can never climb back there: stop, since the rest of the run (often a vertical
    // descent, where the bank angle is undefined and the lift direction chatters) cannot
    // change the outcome.
    double jacobi(const State& st) const {
        const Vec3 v_air = airspeed_inertial(st, m_omega);
        const double rho_xy2 = st[0] * st[0] + st[1] * st[1];
        return 0.5 * v_air.squaredNorm() - m_s.body.mu_m3_s2 / st.head<3>().norm() -
               0.5 * m_omega * m_omega * rho_xy2;
    }
    bool trapped(const State& st) const {
        return m_s.stop_when_trapped && m_descended && jacobi(st) < m_trapped_energy;
    }
    // The step primitive: one error-controlled step from (m_t, m_y) with first stage k1, at most to
    // t_limit; false when the step size collapsed (the pass stops with step_size_collapsed).
    // Updates the step size for the next step.
    bool step(const State& k1, double t_limit, StepEnd& e);
    // An error-controlled step from (t, y) with first stage k1: shrinks h_try until the step is
    // accepted (then `err` is its error norm) or falls below the least step (false: the pass
    // stops with step_size_collapsed).
    bool accepted_step(const State& k1, double& h_try, double& err, State& y_new, bool& rejected);
    // The defect of the step's interpolant (builds e.dense), in units of the tolerance.
    double interpolation_defect(const State& k1, StepEnd& e);
    // The altitude stop test at a state of altitude `alt`: impact or exit (then the reason is set
    // and the altitude to locate returned), else NaN.
    double stop_target(double alt);
    // Regula falsi (Illinois) on the altitude between offsets a and b of the current step,
    // re-stepping from its start; returns the located offset and its state in `y_root`.
    double locate_altitude(double a, double fa, double b, double fb, double target, const State& k1,
                           State& y_root);
    // Time limit, step limit or (when `poll_cancel`) a cancel, in that order.
    std::optional<ExitReason> limit_reached(bool poll_cancel) const;
    // The guidance call of an instant; false when the pass was cancelled instead.
    bool command_at(double time, const State& st, const AeroState& aero) {
        if (m_s.cancelled && m_s.cancelled()) return false;
        // A constant law gives the command it gave at the start whatever it is asked (Controller::
        // constant): neither its input nor the command's trigonometry is made again.
        if (!m_constant_law) set_command(m_controller.command(guidance_input(time, st, aero)));
        return true;
    }
    void set_command(const ControlCommand& c) {
        m_cmd = c;
        m_held = HeldCommand(c);
    }
    void drive();
    bool visit(const State& k1, StepEnd& e, double& t_fin, State& y_fin);
    // pass_over_instants: whether the end of a step is a stop (then its instants are visited).
    bool ends_in_a_stop(const State& y_end, double alt_end) const;
    void locate_periapsis(const State& k1, const State& y_fin, double t_new);
    void summarise();

    const SimulationSettings& m_s;
    Controller& m_controller;
    const bool m_constant_law;  // m_controller.constant()
    const Dynamics m_dyn;
    const ButcherTableau& m_tab;
    const IntegratorSettings& m_is;
    const double m_omega, m_radius;
    const double m_table_max_speed;
    SimulationResult m_res;
    PassSummary& m_sum = m_res.summary;
    StepPolicy m_policy;
    ControlCommand m_cmd;
    HeldCommand m_held;  // m_cmd with its trigonometry
    long m_nfe = 0;
    double m_t = 0.0;
    State m_y;
    double m_alt = 0.0;  // altitude_of(m_y)
    Vec3 m_r0;
    double m_start_altitude = 0.0;
    double m_trapped_energy = 0.0;
    AeroState m_aero;           // of the last node
    DynamicsPoint m_point;      // of the last node (steps on the instants start there)
    DynamicsPoint m_end_point;  // an FSAL method's last stage (accepted_step), its outputs and value
    AeroState m_end_aero;
    State m_end_k;
    double m_q_prev = 0.0, m_q_le_prev = 0.0;  // the heat fluxes at the last node (at the nodes)
    Segment m_seg[2];                          // the step being summarised and the one before it
    int m_cur = 0;                             // which of m_seg is the current one
    AeroState m_start_aero;                    // at the start of the current step (the last step's end)
    long m_k_guidance = 1, m_k_output = 1;
    double m_next_guidance = 0.0, m_next_output = 0.0;
    double m_h = 0.0;
    bool m_descended = false;
    ExitReason m_reason = ExitReason::time_limit;
    // The time of the last node and of the last sample recorded.
    double m_t_q = 0.0, m_t_rec = 0.0;
};

Pass::Pass(const SimulationSettings& settings, const PassModels& models, Controller& controller)
    : m_s(settings),
      m_controller(controller),
      m_constant_law(controller.constant()),
      m_dyn(settings, models),
      m_tab(butcher_tableau(settings.integrator.method)),
      m_is(settings.integrator),
      m_omega(settings.body.rotation_rate_rad_s),
      m_radius(settings.body.radius_m),
      m_table_max_speed(tauber_sutton_table_max_speed(settings.heating.radiative)),
      m_y(settings.initial_state),
      m_r0(m_y.head<3>()) {
    m_alt = altitude_of(m_y);
    m_start_altitude = std::isnan(settings.exit_altitude_m) ? m_alt : settings.exit_altitude_m;
    // Least E_J on the starting altitude surface: on the sphere, at r0; on the ellipsoid, bounded
    // below by the smallest radius of that surface (polar) and the largest distance from the axis.
    const double omega = m_omega;
    m_trapped_energy =
        m_s.body.geodetic_altitude
            ? -m_s.body.mu_m3_s2 / radius_at_altitude_m(m_s.body, 0.5 * constants::pi, m_start_altitude) -
                  0.5 * omega * omega * std::pow(radius_at_altitude_m(m_s.body, 0.0, m_start_altitude), 2)
        : std::isnan(settings.exit_altitude_m)
            ? -m_s.body.mu_m3_s2 / m_r0.norm() - 0.5 * omega * omega * m_r0.squaredNorm()
            : -m_s.body.mu_m3_s2 / (m_radius + m_start_altitude) -
                  0.5 * omega * omega * std::pow(m_radius + m_start_altitude, 2);
}

GuidanceInput Pass::guidance_input(double time, const State& state, const AeroState& aero) const {
    GuidanceInput in;
    in.time_s = time;
    in.state = state;
    const bool flight_state = m_controller.reads_flight_state();
    if (flight_state) {
        in.flight = flight_parameters(state, m_omega * time, m_omega, m_radius);
        if (m_s.body.geodetic_altitude) in.flight.altitude_m = aero.altitude_m;
    }
    in.atmospheric_bending_rad = angle_between(m_r0, state.head<3>());
    in.density_kg_m3 = aero.density_kg_m3;
    in.lift_acc_mps2 = aero.lift_acc_mps2;
    in.drag_acc_mps2 = aero.drag_acc_mps2;
    in.heat_flux_w_m2 = aero.convective_w_m2 + aero.radiative_w_m2;
    // The flow for laws that evaluate the model themselves (once per guidance step).
    if (flight_state && aero.density_kg_m3 > 0.0)
        in.flow = m_dyn.flow(aero.altitude_m, aero.density_kg_m3, aero.airspeed_mps);
    in.previous = m_cmd;
    return in;
}

void Pass::record(double time, const State& state, const AeroState& aero) {
    m_t_rec = time;
    if (!m_s.record_trajectory) return;
    Sample smp;
    smp.time_s = time;
    smp.state = state;
    smp.flight = flight_parameters(state, m_omega * time, m_omega, m_radius);
    if (m_s.body.geodetic_altitude) smp.flight.altitude_m = aero.altitude_m;
    smp.control = m_cmd;
    smp.aero = aero;
    smp.atmospheric_bending_rad = angle_between(m_r0, state.head<3>());
    m_res.samples.push_back(smp);
}

void Pass::update_extremes(const AeroState& a) {
    PassSummary& sum = m_sum;
    sum.max_g_load = std::max(sum.max_g_load, a.g_load);
    sum.max_convective_w_m2 = std::max(sum.max_convective_w_m2, a.convective_w_m2);
    sum.max_radiative_w_m2 = std::max(sum.max_radiative_w_m2, a.radiative_w_m2);
    sum.max_heat_flux_w_m2 = std::max(sum.max_heat_flux_w_m2, a.convective_w_m2 + a.radiative_w_m2);
    sum.min_altitude_m = std::min(sum.min_altitude_m, a.altitude_m);
    sum.max_leading_edge_heat_flux_w_m2 = std::max(sum.max_leading_edge_heat_flux_w_m2, a.leading_edge_w_m2);
    if (a.airspeed_mps > m_table_max_speed)
        sum.max_radiative_above_table_w_m2 = std::max(sum.max_radiative_above_table_w_m2, a.radiative_w_m2);
}

bool Pass::collapsed(double h_try) {
    if (!(h_try < m_is.min_step_s)) return false;
    m_reason = ExitReason::step_size_collapsed;
    m_res.message = "integration step fell below " + std::to_string(m_is.min_step_s) +
                    " s at t = " + std::to_string(m_t) + " s (altitude " + std::to_string(m_aero.altitude_m) +
                    " m)";
    return true;
}

bool Pass::accepted_step(const State& k1, double& h_try, double& err, State& y_new, bool& rejected) {
    auto f = rhs();
    // An FSAL method's last stage is the derivative at the step's end with its command: kept with
    // its point and outputs for the output evaluation at the step's end (node).
    auto f_end = [this](double time, const State& st) {
        ++m_nfe;
        m_end_point = m_dyn.point(time, st, true);
        m_end_k = m_dyn.derivative(m_end_point, m_held, &m_end_aero);
        return m_end_k;
    };
    while (true) {
        err = embedded_step<6>(m_tab, f, f_end, m_t, m_y, k1, h_try, m_is.tolerance, y_new);
        if (err <= 1.0 && y_new.allFinite()) return true;
        rejected = true;
        ++m_sum.rejected_steps;
        h_try *= std::isfinite(err) ? step_factor(m_tab, err) : 0.2;
        if (collapsed(h_try)) return false;
    }
}

double Pass::stop_target(double alt) {
    if (alt < 0.0) {
        m_reason = ExitReason::impact;
        return 0.0;
    }
    if (m_descended && alt > m_start_altitude) {
        m_reason = ExitReason::exited_atmosphere;
        return m_start_altitude;
    }
    return std::numeric_limits<double>::quiet_NaN();
}

double Pass::locate_altitude(double a, double fa, double b, double fb, double target, const State& k1,
                             State& y_root) {
    auto f = rhs();
    auto altitude_at = [&](double c, State& y_c) {
        embedded_step<6>(m_tab, f, m_t, m_y, k1, c, m_is.tolerance, y_c);
        return altitude_of(y_c) - target;
    };
    // To 1e-12 s of the crossing or 1e-7 m of the altitude; the state past it (b's) is the stop's.
    const auto br =
        illinois<State>(altitude_at, {a, fa, m_y}, {b, fb, y_root}, {.width_abs = 1e-12, .value = 1e-7});
    y_root = br.b.at;
    return br.b.x;
}

std::optional<ExitReason> Pass::limit_reached(bool poll_cancel) const {
    if (m_t >= m_is.max_time_s) return ExitReason::time_limit;
    if (m_sum.steps >= m_is.max_steps) return ExitReason::step_limit;
    if (poll_cancel && m_s.cancelled && m_s.cancelled()) return ExitReason::cancelled;
    return std::nullopt;
}

void Pass::node(double time, const State& st, bool at_fsal_end) {
    if (at_fsal_end) {
        m_point = m_end_point;
        m_aero = m_end_aero;
    } else if (m_policy.outputs_only) {
        m_dyn.outputs(time, st, m_held, m_aero);
    } else {
        m_point = m_dyn.point(time, st, true);
        m_dyn.derivative(m_point, m_held, &m_aero);
    }
    if (!m_policy.step_summary) {
        update_extremes(m_aero);
        add_heat_loads(time - m_t_q);
    }
    m_t_q = time;
}

double Pass::refine_peak(const Segment& seg, int k, double a, double b) const {
    // The peaks are smooth maxima of the flight (of the density and the airspeed), so a value
    // located to 2^-20 of the bracket is within ~1e-12 of the maximum (the error is quadratic in
    // the location's); 40 iterations bound the work on an ill-behaved bracket.
    const auto minus = [&](double s) { return -peak_values(aero_at(seg, s))[static_cast<std::size_t>(k)]; };
    std::uintmax_t iterations = 40;
    const auto r = boost::math::tools::brent_find_minima(minus, a, b, 20, iterations);
    return -r.second;
}

void Pass::summarise_step(const State& k1, StepEnd& e, double t_fin, const State& y_fin) {
    m_cur = 1 - m_cur;
    Segment& seg = m_seg[m_cur];
    seg.held = m_held;
    seg.t0 = m_t;
    AeroState end;
    const bool lane = e.lane && t_fin == e.t;
    if (m_t_q == t_fin) {
        end = m_aero;  // the end is a node
    } else if (lane) {
        end = e.lane->end;
    } else if (e.fsal && t_fin == e.t) {
        end = m_end_aero;
    } else {
        m_dyn.outputs(t_fin, y_fin, m_held, end);
    }
    seg.h = e.t - m_t;
    seg.s_end = (t_fin - m_t) / seg.h;
    if (!e.dense) e.dense.emplace(m_policy.dense_mu, seg.h, m_y, k1, e.y, e.k);
    seg.dense = e.dense;
    summarise_step(seg, end, lane ? e.lane->interior : nullptr);
}

void Pass::summarise_step(Segment& seg, const AeroState& end, const AeroState* interior) {
    const Segment& prev = m_seg[1 - m_cur];
    const StepRule& rule = lobatto4;
    // The samples of the step in order: its start (the last step's end), the rule's interior
    // nodes, its end.
    std::array<double, 4> s{};
    std::array<PeakValues, 4> v{};
    const int n = rule.interior + 2;
    s[0] = 0.0;
    v[0] = peak_values(m_start_aero);
    const double dt = seg.s_end * seg.h;
    double q = rule.w_end * (v[0][1] + peak_values(end)[1]);
    double q_le = rule.w_end * (v[0][4] + end.leading_edge_w_m2);
    for (int i = 0; i < rule.interior; ++i) {
        const auto j = static_cast<std::size_t>(i);
        s[j + 1] = rule.s[j] * seg.s_end;
        const AeroState a = interior ? interior[j] : aero_at(seg, s[j + 1]);
        update_extremes(a);
        v[j + 1] = peak_values(a);
        q += rule.w[j] * v[j + 1][1];
        q_le += rule.w[j] * a.leading_edge_w_m2;
    }
    const auto last = static_cast<std::size_t>(n - 1);
    s[last] = seg.s_end;
    v[last] = peak_values(end);
    update_extremes(end);
    m_sum.heat_load_j_m2 += q * dt;
    m_sum.leading_edge_heat_load_j_m2 += q_le * dt;

    // A maximum between samples: a sample at least as large as its neighbours and the largest so
    // far is refined between them on the interpolant; at the step's start (the last step's end)
    // the bracket spans both steps, refined on each side.
    PassSummary& sum = m_sum;
    const std::array<double*, n_peaks> best = {&sum.max_g_load, &sum.max_heat_flux_w_m2,
                                               &sum.max_convective_w_m2, &sum.max_radiative_w_m2,
                                               &sum.max_leading_edge_heat_flux_w_m2};
    for (int k = 0; k < n_peaks; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        double& m = *best[kk];
        if (!(m > 0.0)) continue;
        for (std::size_t i = 0; i + 1 < static_cast<std::size_t>(n); ++i) {
            if (v[i][kk] < m || v[i + 1][kk] > v[i][kk]) continue;
            if (i > 0) {
                if (v[i - 1][kk] > v[i][kk]) continue;
                m = std::max(m, refine_peak(seg, k, s[i - 1], s[i + 1]));
            } else if (prev.dense && prev.last[kk] <= v[0][kk]) {
                m = std::max(
                    {m, refine_peak(prev, k, prev.s_last, prev.s_end), refine_peak(seg, k, 0.0, s[1])});
            }
        }
    }
    seg.s_last = s[last - 1];
    seg.last = v[last - 1];
    m_start_aero = end;
}

bool Pass::step(const State& k1, double t_limit, StepEnd& e) {
    auto f = rhs();
    const double remaining = t_limit - m_t;
    double h_try = std::min(m_h, remaining);
    bool clipped = h_try < m_h;
    double err;
    bool rejected = false;
    while (true) {
        if (!accepted_step(k1, h_try, err, e.y, rejected)) return false;
        e.t = (h_try == remaining) ? t_limit : m_t + h_try;
        // The time reaches the equations of motion only through third bodies.
        e.fsal = m_tab.fsal && (e.t == m_t + h_try || m_s.perturbations.third_bodies.empty());
        e.dense.reset();
        if (m_policy.on_instants) break;
        e.k = e.fsal ? m_end_k : f(e.t, e.y);
        if (m_policy.skip_instants || next_instant() >= e.t) break;
        // The interpolant is used inside this step: its error is held to the tolerance too. Too
        // large, the step is retried shorter, as for its error.
        const double est = interpolation_defect(k1, e);
        if (est <= 1.0) {
            err = std::max(err, std::pow(est, 8.0 / 6.0));  // the next step: the stricter of the two
            break;
        }
        rejected = true;
        ++m_sum.rejected_steps;
        h_try *= std::clamp(0.9 * std::pow(est, -1.0 / 6.0), 0.2, 0.9);
        clipped = false;
        if (collapsed(h_try)) return false;
    }
    // A step clipped to the limit keeps the size the error allowed (clipping alone is no reason
    // to take the next one shorter).
    const double h_next = h_try * step_factor(m_tab, err);
    m_h = (clipped && !rejected) ? std::max(m_h, h_next) : h_next;
    return true;
}

// Defect control: the equations of motion at the interpolated midpoint against the interpolant's
// own acceleration there (one evaluation); the defect, times h for the velocity and h^2 for the
// position, bounds the interpolation error in the tolerance's norm.
double Pass::interpolation_defect(const State& k1, StepEnd& e) {
    auto f = rhs();
    const double h_step = e.t - m_t;
    e.dense.emplace(m_policy.dense_mu, h_step, m_y, k1, e.y, e.k);
    const State ym = e.dense->at(0.5);
    const Vec3 defect = f(m_t + 0.5 * h_step, ym).tail<3>() - e.dense->acceleration(0.5);
    double est = 0.0;
    for (int i = 0; i < 3; ++i) {
        const double sr = m_is.tolerance.absolute + m_is.tolerance.relative * std::abs(ym[i]);
        const double sv = m_is.tolerance.absolute + m_is.tolerance.relative * std::abs(ym[i + 3]);
        est = std::max({est, h_step * h_step * std::abs(defect[i]) / sr, h_step * std::abs(defect[i]) / sv});
    }
    return est;
}

// The points of a step in order, the instants inside it (free steps, on the interpolant) then its
// end: the stop conditions of Section 6.2 are tested at each (an exit and re-entry between two
// instants of one long step is not missed), and a crossing is located by regula falsi (Illinois)
// between the last point tested and this one, re-stepping from the start of the step. The nodes
// (StepPolicy) are tested for capture too and sampled, and an instant's sample is recorded and its
// guidance called (that of an instant the step ends on by the driver, after the limits). True when
// the pass stops in the step, at (t_fin, y_fin).
bool Pass::ends_in_a_stop(const State& y_end, double alt_end) const {
    if (alt_end < 0.0) return true;
    const bool descended = m_descended || alt_end < m_start_altitude;
    if (m_descended && alt_end > m_start_altitude) return true;
    // E_J only falls (drag), so no instant of a step whose end is not trapped is trapped.
    return descended && m_s.stop_when_trapped && jacobi(y_end) < m_trapped_energy;
}

bool Pass::visit(const State& k1, StepEnd& e, double& t_fin, State& y_fin) {
    const double h_step = e.t - m_t;
    if (m_policy.pass_over_instants) {
        const double alt_end = altitude_of(e.y);
        if (!ends_in_a_stop(e.y, alt_end)) {
            // The instants up to the end are passed over as a recorded pass would have visited
            // them (their counters; a guidance instant at the end is the driver's).
            while (m_next_output <= e.t)
                m_next_output = static_cast<double>(++m_k_output) * m_is.output_interval_s;
            while (m_next_guidance < e.t)
                m_next_guidance = static_cast<double>(++m_k_guidance) * m_is.guidance_interval_s;
            if (alt_end < m_start_altitude) m_descended = true;
            m_alt = alt_end;
            return false;
        }
    }
    double tau_prev = 0.0;  // offset of the last point tested (its altitude is on the near side)
    double alt_prev = m_alt;
    while (true) {
        const double t_instant =
            m_policy.skip_instants ? std::numeric_limits<double>::infinity() : next_instant();
        const bool inside = t_instant < e.t;  // only free steps run across instants
        const double t_point = inside ? t_instant : e.t;
        const double tau = inside ? t_instant - m_t : h_step;
        if (inside && !e.dense) e.dense.emplace(m_policy.dense_mu, h_step, m_y, k1, e.y, e.k);
        const State ys = inside ? e.dense->at(tau / h_step) : e.y;
        const double alt = altitude_of(ys);
        const double target = stop_target(alt);
        if (!std::isnan(target)) {
            State y_root = ys;
            t_fin = m_t + locate_altitude(tau_prev, alt_prev - target, tau, alt - target, target, k1, y_root);
            y_fin = y_root;
            node(t_fin, y_fin, false);
            return true;
        }
        if (alt < m_start_altitude) m_descended = true;
        tau_prev = tau;
        alt_prev = alt;
        if (!inside && !m_policy.on_instants && t_instant != e.t) {
            m_alt = alt;
            return false;  // a free step's end between instants: tested, not a node
        }
        const bool at_fsal_end = !inside && e.fsal;
        if (trapped(ys)) {
            m_reason = ExitReason::captured;
            m_sum.trapped_in_atmosphere = true;
            t_fin = t_point;
            y_fin = ys;
            node(t_fin, y_fin, at_fsal_end);
            return true;
        }
        node(t_point, ys, at_fsal_end);
        if (t_point == m_next_output) {
            record(t_point, ys, m_aero);
            m_next_output = static_cast<double>(++m_k_output) * m_is.output_interval_s;
        }
        if (!inside) {
            m_alt = alt;
            return false;
        }
        if (t_point == m_next_guidance) {
            if (!command_at(t_point, ys, m_aero)) {
                m_reason = ExitReason::cancelled;
                t_fin = t_point;
                y_fin = ys;
                return true;
            }
            m_next_guidance = static_cast<double>(++m_k_guidance) * m_is.guidance_interval_s;
        }
    }
}

void Pass::drive() {
    State k1;
    if (!m_policy.on_instants) k1 = rhs()(m_t, m_y);
    StepEnd e;
    while (true) {
        // With steps on the instants the command may have changed where the last step ended: the
        // first stage is evaluated with it at the point of the last node, whose part of that
        // output evaluation is shared (Dynamics::point).
        if (m_policy.on_instants) {
            ++m_nfe;
            k1 = m_dyn.derivative(m_point, m_held);
        }
        const double t_limit =
            m_policy.on_instants ? std::min(next_instant(), m_is.max_time_s) : m_is.max_time_s;
        if (!step(k1, t_limit, e)) return;
        if (after_step(k1, e)) return;
        if (!m_policy.on_instants) k1 = e.k;
    }
}

bool Pass::after_step(const State& k1, StepEnd& e) {
    double t_fin = e.t;
    State y_fin = e.y;
    const bool stop = visit(k1, e, t_fin, y_fin);
    if (!m_policy.on_instants) locate_periapsis(k1, y_fin, t_fin);
    if (m_policy.step_summary) summarise_step(k1, e, t_fin, y_fin);
    m_t = t_fin;
    m_y = y_fin;
    ++m_sum.steps;
    if (stop) return true;
    // The cancel poll also between guidance instants, so that a pass whose steps shrank far
    // below the guidance interval still stops within a fraction of a second of a cancel.
    if (const auto r = limit_reached(m_policy.skip_instants || m_policy.pass_over_instants ||
                                     (m_sum.steps & 1023) == 0)) {
        if (m_t_q != m_t) node(m_t, m_y, e.fsal);  // a free step's end between instants: the last sample's
        m_reason = *r;
        return true;
    }
    if (!m_policy.skip_instants && m_t == m_next_guidance) {  // the instant the step ended on
        if (!command_at(m_t, m_y, m_aero)) {
            m_reason = ExitReason::cancelled;
            return true;
        }
        m_next_guidance = static_cast<double>(++m_k_guidance) * m_is.guidance_interval_s;
    }
    return false;
}

// Periapsis inside a free step (r . v from negative to positive): the least altitude is there,
// between instants; located by regula falsi on r . v, re-stepping.
void Pass::locate_periapsis(const State& k1, const State& y_fin, double t_new) {
    auto f = rhs();
    const auto rv = [](const State& st) { return st.head<3>().dot(st.tail<3>()); };
    const double fa = rv(m_y), b = t_new - m_t, fb = rv(y_fin);
    if (!(fa < 0.0 && fb >= 0.0 && b > 0.0)) return;
    auto rv_at = [&](double c, State& y_c) {
        embedded_step<6>(m_tab, f, m_t, m_y, k1, c, m_is.tolerance, y_c);
        return rv(y_c);
    };
    // To 1e-12 of the step (at least 1e-12 s), or an exact zero; the least altitude is that of the
    // last estimate, on whichever side of the periapsis it fell.
    const auto br =
        illinois<State>(rv_at, {0.0, fa, m_y}, {b, fb, y_fin}, {.width_abs = 1e-12, .width_rel = 1e-12});
    m_sum.min_altitude_m = std::min(m_sum.min_altitude_m, altitude_of(br.last.at));
}

void Pass::summarise() {
    PassSummary& sum = m_sum;
    const SimulationSettings& s = m_s;
    const State& y = m_y;
    m_res.final_state = y;
    sum.duration_s = m_t;
    sum.function_evaluations = m_nfe;
    sum.conic_in = conic_from_state(s.initial_state, s.body.mu_m3_s2);
    sum.conic_out = conic_from_state(y, s.body.mu_m3_s2);
    const double j2 = s.perturbations.j2 ? s.body.j2 : 0.0;
    sum.v_inf_in_at_infinity_mps =
        v_inf_at_infinity_mps(s.initial_state, s.body.mu_m3_s2, j2, s.body.equatorial_radius_m);
    sum.v_inf_out_at_infinity_mps = v_inf_at_infinity_mps(y, s.body.mu_m3_s2, j2, s.body.equatorial_radius_m);
    sum.atmospheric_bending_rad = angle_between(m_r0, y.head<3>());
    sum.velocity_bending_rad =
        (m_reason != ExitReason::impact && sum.conic_in.hyperbolic() && sum.conic_out.hyperbolic())
            ? angle_between(incoming_asymptote(sum.conic_in), outgoing_asymptote(sum.conic_out))
            : std::numeric_limits<double>::quiet_NaN();
    // A pass that ends bound to the body was captured, whatever stopped it first (not an impact,
    // a cancel or a failed integration, which say more).
    if (m_reason != ExitReason::impact && m_reason != ExitReason::cancelled &&
        m_reason != ExitReason::step_size_collapsed && sum.conic_out.energy_j_kg < 0.0)
        m_reason = ExitReason::captured;
    sum.exit_reason = m_reason;
}

void Pass::start() {
    const IntegratorSettings& is = m_is;
    if (m_s.record_trajectory)
        m_res.samples.reserve(
            static_cast<std::size_t>(std::min(is.max_time_s / is.output_interval_s, 20000.0)) + 2);
    m_dyn.derivative(m_t, m_y, m_cmd, &m_aero);
    set_command(m_controller.command(guidance_input(m_t, m_y, m_aero)));
    m_point = m_dyn.point(m_t, m_y, true);
    m_dyn.derivative(m_point, m_held, &m_aero);
    m_sum.min_altitude_m = m_aero.altitude_m;
    update_extremes(m_aero);
    record(m_t, m_y, m_aero);
    m_q_prev = m_aero.convective_w_m2 + m_aero.radiative_w_m2;
    m_q_le_prev = m_aero.leading_edge_w_m2;
    m_start_aero = m_aero;
    m_next_guidance = is.guidance_interval_s;
    m_next_output = is.output_interval_s;
    m_h = std::min(is.initial_step_s, is.guidance_interval_s);

    const bool vacuum = m_s.atmosphere.model == AtmosphereSettings::Model::none;
    const bool constant = m_constant_law;
    m_policy.on_instants = !(is.steps == StepMode::free && (constant || vacuum));
    m_policy.skip_instants = !m_policy.on_instants && vacuum && constant && !m_s.record_trajectory;
    m_policy.dense_mu = vacuum ? m_s.body.mu_m3_s2 : 0.0;
    m_policy.outputs_only = !m_policy.on_instants && !m_s.record_trajectory;
    m_policy.pass_over_instants = !m_policy.on_instants && !vacuum && constant && !m_s.record_trajectory;
    m_policy.step_summary = !m_policy.on_instants && !vacuum;
}

SimulationResult Pass::finish() {
    if (m_t_rec != m_t) record(m_t, m_y, m_aero);  // where the pass ended, unless just recorded
    summarise();
    return std::move(m_res);
}

SimulationResult Pass::run() {
    start();
    drive();
    return finish();
}

}  // namespace

PassModels build_models(const SimulationSettings& s, const ModelBuildOptions& options) {
    return build_models(s.atmosphere, s.vehicle.aerodynamics, options);
}

SimulationResult simulate(const SimulationSettings& s, const PassModels& models, Controller& controller) {
    check_settings(s, models);
    return Pass(s, models, controller).run();
}

SimulationResult simulate(const SimulationSettings& s, Controller& controller) {
    return simulate(s, build_models(s), controller);
}

namespace lanes {

std::array<double, 2> summary_rule_fractions() { return lobatto4.s; }

struct SteppedPass::Impl {
    Impl(const SimulationSettings& s, const PassModels& m, const ControlCommand& c)
        : controller(c), pass(s, m, controller) {}
    ConstantController controller;
    Pass pass;
    State k1;
};

SteppedPass::SteppedPass(const SimulationSettings& s, const PassModels& m, const ControlCommand& c) {
    check_settings(s, m);
    m_impl = std::make_unique<Impl>(s, m, c);
    m_impl->pass.start();
    // The scalar driver's first stage of a free-step pass (Pass::drive).
    if (m_impl->pass.lane_drivable()) m_impl->k1 = m_impl->pass.derivative_here();
}
SteppedPass::~SteppedPass() = default;
SteppedPass::SteppedPass(SteppedPass&&) noexcept = default;
SteppedPass& SteppedPass::operator=(SteppedPass&&) noexcept = default;

bool SteppedPass::free_constant() const { return m_impl->pass.lane_drivable(); }
double SteppedPass::t() const { return m_impl->pass.time(); }
const State& SteppedPass::y() const { return m_impl->pass.state(); }
const State& SteppedPass::k1() const { return m_impl->k1; }
double SteppedPass::h() const { return m_impl->pass.step_size(); }
void SteppedPass::set_h(double h) { m_impl->pass.set_step_size(h); }
double SteppedPass::next_instant() const { return m_impl->pass.next_instant(); }
void SteppedPass::add_evaluations(long n) { m_impl->pass.add_evaluations(n); }
void SteppedPass::count_rejected() { m_impl->pass.count_rejected(); }
bool SteppedPass::collapsed(double h_try) { return m_impl->pass.collapsed(h_try); }

bool SteppedPass::advance(double t_end, const State& y_end, const State& k_end, const LaneStepOutputs& out) {
    StepEnd e;
    e.t = t_end;
    e.y = y_end;
    e.k = k_end;
    e.fsal = false;  // RKF4(5), the lanes' method, is not FSAL
    e.lane = &out;
    const bool ended = m_impl->pass.after_step(m_impl->k1, e);
    m_impl->k1 = k_end;
    return ended;
}

SimulationResult SteppedPass::finish() { return m_impl->pass.finish(); }

}  // namespace lanes

}  // namespace aga
