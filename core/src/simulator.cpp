#include "aga/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "aga/constants.hpp"
#include "aga/heating.hpp"

namespace aga {

std::string exit_reason_name(ExitReason r) {
    switch (r) {
        case ExitReason::exited_atmosphere:
            return "exited_atmosphere";
        case ExitReason::impact:
            return "impact";
        case ExitReason::captured:
            return "captured";
        case ExitReason::time_limit:
            return "time_limit";
        case ExitReason::cancelled:
            return "cancelled";
        case ExitReason::step_limit:
            return "step_limit";
    }
    return "?";
}

Dynamics::Dynamics(const SimulationSettings& s)
    : m_s(s),
      m_omega(s.body.rotation_rate_rad_s),
      m_gas_constant(s.atmosphere ? s.atmosphere->gas().gas_constant_j_kg_k() : 0.0),
      m_gamma(s.atmosphere ? s.atmosphere->gas().ratio_of_specific_heats : 1.4) {}

FlowConditions Dynamics::flow(double altitude, double rho, double speed) const {
    const AtmosphereProperties p = m_s.atmosphere->properties(altitude);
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

State Dynamics::derivative(double t, const State& y, const ControlCommand& cmd, AeroState* out) const {
    const Vec3 r = y.head<3>();
    const Vec3 v = y.tail<3>();
    const double r2 = r.squaredNorm();
    const double rn = std::sqrt(r2);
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

    const double altitude =
        m_s.body.geodetic_altitude ? model_altitude_m(m_s.body, r.x(), r.y(), r.z()) : rn - m_s.body.radius_m;
    const double rho = m_s.atmosphere->density(altitude);
    AeroState a;
    a.altitude_m = altitude;
    a.density_kg_m3 = rho;
    if (rho > 0.0) {
        // Airspeed relative to the rotating atmosphere, Eq. (2.19), in inertial components.
        const Vec3 v_air = v - Vec3(0.0, 0.0, m_omega).cross(r);
        const double speed = v_air.norm();
        const FlowConditions flow = this->flow(altitude, rho, speed);
        const AeroCoefficients c = m_s.vehicle.aerodynamics->coefficients(cmd.alpha_rad, cmd.beta_rad, flow);
        const double cl = c.cl * m_s.vehicle.cl_scale;
        const double cd = c.cd * m_s.vehicle.cd_scale;
        const double qs_m = 0.5 * rho * speed * speed * m_s.vehicle.reference_area_m2 / m_s.vehicle.mass_kg;
        const double lift = qs_m * cl;  // Eq. (2.11)
        const double drag = qs_m * cd;  // Eq. (2.12)
        const double side = qs_m * c.cs;
        // Eq. (2.13) without the trigonometry: X_A = X_T along the airspeed, Z_T the local down
        // direction made normal to it, Y_T = Z_T x X_T; the bank angle turns Y_T, Z_T about X_T
        // (Eq. 2.8), and the force is [-D, S, -L] in the aerodynamic frame.
        const Vec3 x_t = v_air / speed;
        const Vec3 down = -r / rn;
        Vec3 z_perp = down - down.dot(x_t) * x_t;
        // Flight along the local vertical leaves the vertical plane undefined (Eq. 2.7 with
        // gamma = -90 deg); any normal then serves, and the inertial Z axis gives one.
        if (z_perp.squaredNorm() < 1e-20) z_perp = Vec3::UnitZ() - Vec3::UnitZ().dot(x_t) * x_t;
        const Vec3 z_t = z_perp.normalized();
        const Vec3 y_t = z_t.cross(x_t);
        const double cs = std::cos(cmd.bank_rad), sn = std::sin(cmd.bank_rad);
        const Vec3 y_a = cs * y_t + sn * z_t;
        const Vec3 z_a = -sn * y_t + cs * z_t;
        acc += -drag * x_t + side * y_a - lift * z_a;
        if (out) {
            a.airspeed_mps = speed;
            a.mach = flow.mach;
            a.knudsen_mean_free_path_m = flow.mean_free_path_m;
            a.cl = cl;
            a.cd = cd;
            a.cs = c.cs;
            a.lift_acc_mps2 = lift;
            a.drag_acc_mps2 = drag;
            a.g_load = g_load(lift, drag);
            const double rn_nose = m_s.vehicle.nose_radius_m;
            a.convective_w_m2 = convective_heat_flux(m_s.heating.convective_coefficient, rho, rn_nose, speed);
            const bool extrapolate = m_s.heating.extrapolate_radiative_table;
            a.radiative_w_m2 = radiative_heat_flux(m_s.heating.radiative, rho, rn_nose, speed, extrapolate);
            if (const double rle = m_s.heating.leading_edge_radius_m; rle > 0.0)
                a.leading_edge_w_m2 =
                    convective_heat_flux(m_s.heating.convective_coefficient, rho, rle, speed) +
                    radiative_heat_flux(m_s.heating.radiative, rho, rle, speed, extrapolate);
        }
    } else if (out) {
        a.airspeed_mps = (v - Vec3(0.0, 0.0, m_omega).cross(r)).norm();
        a.mach = std::numeric_limits<double>::quiet_NaN();
        a.knudsen_mean_free_path_m = std::numeric_limits<double>::infinity();
    }
    if (out) *out = a;

    State d;
    d.head<3>() = v;    // Eq. (2.14)
    d.tail<3>() = acc;  // Eq. (2.10) divided by the mass
    return d;
}

namespace {

void check_settings(const SimulationSettings& s) {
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
    if (!s.atmosphere) throw std::invalid_argument("atmosphere is not set");
    if (!s.vehicle.aerodynamics) throw std::invalid_argument("vehicle.aerodynamics is not set");
    if (!s.initial_state.allFinite()) throw std::invalid_argument("initial_state is not finite");
    if (s.initial_state.head<3>().norm() <= s.body.radius_m)
        throw std::invalid_argument("initial_state is below the surface of " + s.body.name);
}

}  // namespace

SimulationResult simulate(const SimulationSettings& s, Controller& controller) {
    check_settings(s);
    const Dynamics dyn(s);
    const ButcherTableau& tab = butcher_tableau(s.integrator.method);
    const IntegratorSettings& is = s.integrator;
    const double omega = s.body.rotation_rate_rad_s;
    const double radius = s.body.radius_m;

    SimulationResult res;
    PassSummary& sum = res.summary;
    ControlCommand cmd;
    long nfe = 0;
    auto f = [&](double t, const State& y) {
        ++nfe;
        return dyn.derivative(t, y, cmd);
    };

    double t = 0.0;
    State y = s.initial_state;
    const Vec3 r0 = y.head<3>();
    // The altitude of the stop conditions: above the sphere (the seed's) or geodetic.
    auto altitude_of = [&](const State& st) {
        return s.body.geodetic_altitude ? model_altitude_m(s.body, st[0], st[1], st[2])
                                        : st.head<3>().norm() - radius;
    };
    const double start_altitude = altitude_of(y);

    auto guidance_input = [&](double time, const State& state, const AeroState& aero) {
        GuidanceInput in;
        in.time_s = time;
        in.state = state;
        in.flight = flight_parameters(state, omega * time, omega, radius);
        if (s.body.geodetic_altitude) in.flight.altitude_m = aero.altitude_m;
        in.atmospheric_bending_rad = angle_between(r0, state.head<3>());
        in.density_kg_m3 = aero.density_kg_m3;
        in.lift_acc_mps2 = aero.lift_acc_mps2;
        in.drag_acc_mps2 = aero.drag_acc_mps2;
        // The flow for laws that evaluate the model themselves (once per guidance step).
        if (aero.density_kg_m3 > 0.0)
            in.flow = dyn.flow(aero.altitude_m, aero.density_kg_m3, aero.airspeed_mps);
        in.previous = cmd;
        return in;
    };
    auto record = [&](double time, const State& state, const AeroState& aero) {
        if (!s.record_trajectory) return;
        Sample smp;
        smp.time_s = time;
        smp.state = state;
        smp.flight = flight_parameters(state, omega * time, omega, radius);
        if (s.body.geodetic_altitude) smp.flight.altitude_m = aero.altitude_m;
        smp.control = cmd;
        smp.aero = aero;
        smp.atmospheric_bending_rad = angle_between(r0, state.head<3>());
        res.samples.push_back(smp);
    };
    const double table_max_speed = tauber_sutton_table_max_speed(s.heating.radiative);
    auto update_extremes = [&](const AeroState& a) {
        sum.max_g_load = std::max(sum.max_g_load, a.g_load);
        sum.max_convective_w_m2 = std::max(sum.max_convective_w_m2, a.convective_w_m2);
        sum.max_radiative_w_m2 = std::max(sum.max_radiative_w_m2, a.radiative_w_m2);
        sum.max_heat_flux_w_m2 = std::max(sum.max_heat_flux_w_m2, a.convective_w_m2 + a.radiative_w_m2);
        sum.min_altitude_m = std::min(sum.min_altitude_m, a.altitude_m);
        sum.max_leading_edge_heat_flux_w_m2 =
            std::max(sum.max_leading_edge_heat_flux_w_m2, a.leading_edge_w_m2);
        if (a.airspeed_mps > table_max_speed)
            sum.max_radiative_above_table_w_m2 =
                std::max(sum.max_radiative_above_table_w_m2, a.radiative_w_m2);
    };

    if (s.record_trajectory)
        res.samples.reserve(
            static_cast<std::size_t>(std::min(is.max_time_s / is.output_interval_s, 20000.0)) + 2);

    AeroState aero;
    dyn.derivative(t, y, cmd, &aero);
    cmd = controller.command(guidance_input(t, y, aero));
    dyn.derivative(t, y, cmd, &aero);
    sum.min_altitude_m = aero.altitude_m;
    update_extremes(aero);
    record(t, y, aero);
    double q_prev = aero.convective_w_m2 + aero.radiative_w_m2;
    double q_le_prev = aero.leading_edge_w_m2;

    long k_guidance = 1, k_output = 1;
    double next_guidance = is.guidance_interval_s, next_output = is.output_interval_s;
    double h = std::min(is.initial_step_s, is.guidance_interval_s);
    bool descended = false;
    ExitReason reason = ExitReason::time_limit;
    // Least E_J on the starting altitude surface: on the sphere, at r0; on the ellipsoid, bounded
    // below by the smallest radius of that surface (polar) and the largest distance from the axis.
    const double trapped_energy =
        s.body.geodetic_altitude
            ? -s.body.mu_m3_s2 / radius_at_altitude_m(s.body, 0.5 * constants::pi, start_altitude) -
                  0.5 * omega * omega * std::pow(radius_at_altitude_m(s.body, 0.0, start_altitude), 2)
            : -s.body.mu_m3_s2 / r0.norm() - 0.5 * omega * omega * r0.squaredNorm();
    bool recorded_last = true;

    while (true) {
        const double t_stop = std::min({next_guidance, next_output, is.max_time_s});
        const double remaining = t_stop - t;
        double h_try = std::min(h, remaining);
        const bool clipped = h_try < h;
        State y_new;
        double err;
        bool rejected = false;
        const State k1 = f(t, y);
        while (true) {
            err = embedded_step<6>(tab, f, t, y, k1, h_try, is.tolerance, y_new);
            if (err <= 1.0 && y_new.allFinite()) break;
            rejected = true;
            ++sum.rejected_steps;
            h_try *= std::isfinite(err) ? step_factor(tab, err) : 0.2;
            if (h_try < is.min_step_s)
                throw std::runtime_error("integration step fell below " + std::to_string(is.min_step_s) +
                                         " s at t = " + std::to_string(t) + " s (altitude " +
                                         std::to_string(aero.altitude_m) + " m)");
        }
        const double h_next = h_try * step_factor(tab, err);
        h = (clipped && !rejected) ? std::max(h, h_next) : h_next;
        double t_new = (h_try == remaining) ? t_stop : t + h_try;

        // Stop conditions of Section 6.2, located to the crossing by regula falsi (Illinois) on the
        // step size, re-stepping from the start of the accepted step.
        const double alt_new = altitude_of(y_new);
        double target = std::numeric_limits<double>::quiet_NaN();
        if (alt_new < 0.0) {
            reason = ExitReason::impact;
            target = 0.0;
        } else if (descended && alt_new > start_altitude) {
            reason = ExitReason::exited_atmosphere;
            target = start_altitude;
        }
        bool stop = false;
        if (!std::isnan(target)) {
            stop = true;
            const double alt_old = altitude_of(y);
            double a = 0.0, fa = alt_old - target, b = t_new - t, fb = alt_new - target;
            State y_root = y_new;
            double tau = b;
            int side = 0;
            for (int it = 0; it < 60 && std::abs(b - a) > 1e-12 && std::abs(fb) > 1e-7; ++it) {
                tau = (a * fb - b * fa) / (fb - fa);
                if (!(tau > a && tau < b)) tau = 0.5 * (a + b);
                State y_tau;
                embedded_step<6>(tab, f, t, y, k1, tau, is.tolerance, y_tau);
                const double ft = altitude_of(y_tau) - target;
                if ((ft < 0.0) == (fb < 0.0)) {
                    b = tau;
                    fb = ft;
                    y_root = y_tau;
                    if (side == -1) fa *= 0.5;
                    side = -1;
                } else {
                    a = tau;
                    fa = ft;
                    if (side == 1) fb *= 0.5;
                    side = 1;
                }
            }
            t_new = t + b;
            y_new = y_root;
        }
        if (alt_new < start_altitude) descended = true;
        // In the frame rotating with the atmosphere the Jacobi integral
        //   E_J = V_R^2 / 2 - mu / r - omega^2 (x^2 + y^2) / 2
        // is conserved by gravity (and by J2, which is axisymmetric), untouched by lift, and only
        // lowered by drag. A vehicle whose E_J is below its least possible value at the starting
        // radius can never climb back there: stop, since the rest of the run (often a vertical
        // descent, where the bank angle is undefined and the lift direction chatters) cannot
        // change the outcome.
        const Vec3 v_air_new = airspeed_inertial(y_new, omega);
        const double rho_xy2 = y_new[0] * y_new[0] + y_new[1] * y_new[1];
        const double jacobi = 0.5 * v_air_new.squaredNorm() - s.body.mu_m3_s2 / y_new.head<3>().norm() -
                              0.5 * omega * omega * rho_xy2;
        if (!stop && s.stop_when_trapped && descended && jacobi < trapped_energy) {
            stop = true;
            reason = ExitReason::captured;
            sum.trapped_in_atmosphere = true;
        }

        dyn.derivative(t_new, y_new, cmd, &aero);
        update_extremes(aero);
        const double q_new = aero.convective_w_m2 + aero.radiative_w_m2;
        sum.heat_load_j_m2 += 0.5 * (q_prev + q_new) * (t_new - t);  // trapezoid over the step
        q_prev = q_new;
        sum.leading_edge_heat_load_j_m2 += 0.5 * (q_le_prev + aero.leading_edge_w_m2) * (t_new - t);
        q_le_prev = aero.leading_edge_w_m2;
        t = t_new;
        y = y_new;
        ++sum.steps;
        recorded_last = false;

        if (stop) {
            record(t, y, aero);
            recorded_last = true;
            break;
        }
        if (t == next_output) {
            record(t, y, aero);
            recorded_last = true;
            next_output = static_cast<double>(++k_output) * is.output_interval_s;
        }
        if (t >= is.max_time_s) {
            reason = ExitReason::time_limit;
            break;
        }
        if (sum.steps >= is.max_steps) {
            reason = ExitReason::step_limit;
            break;
        }
        // Also between guidance points, so that a pass whose steps shrank far below the guidance
        // interval still stops within a fraction of a second of a cancel.
        if ((sum.steps & 1023) == 0 && s.cancelled && s.cancelled()) {
            reason = ExitReason::cancelled;
            break;
        }
        if (t == next_guidance) {
            if (s.cancelled && s.cancelled()) {
                reason = ExitReason::cancelled;
                break;
            }
            cmd = controller.command(guidance_input(t, y, aero));
            next_guidance = static_cast<double>(++k_guidance) * is.guidance_interval_s;
        }
    }
    if (!recorded_last) record(t, y, aero);

    res.final_state = y;
    sum.duration_s = t;
    sum.function_evaluations = nfe;
    sum.conic_in = conic_from_state(s.initial_state, s.body.mu_m3_s2);
    sum.conic_out = conic_from_state(y, s.body.mu_m3_s2);
    const double j2 = s.perturbations.j2 ? s.body.j2 : 0.0;
    sum.v_inf_in_at_infinity_mps =
        v_inf_at_infinity_mps(s.initial_state, s.body.mu_m3_s2, j2, s.body.equatorial_radius_m);
    sum.v_inf_out_at_infinity_mps = v_inf_at_infinity_mps(y, s.body.mu_m3_s2, j2, s.body.equatorial_radius_m);
    sum.atmospheric_bending_rad = angle_between(r0, y.head<3>());
    sum.velocity_bending_rad =
        (reason != ExitReason::impact && sum.conic_in.hyperbolic() && sum.conic_out.hyperbolic())
            ? angle_between(incoming_asymptote(sum.conic_in), outgoing_asymptote(sum.conic_out))
            : std::numeric_limits<double>::quiet_NaN();
    if (reason != ExitReason::impact && reason != ExitReason::cancelled && sum.conic_out.energy_j_kg < 0.0)
        reason = ExitReason::captured;
    sum.exit_reason = reason;
    return res;
}

}  // namespace aga
