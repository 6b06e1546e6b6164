#include "aga/guidance/predictor_corrector.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "aga/conics.hpp"

namespace aga::guidance {

namespace {

constexpr double pi = std::numbers::pi;

// The onboard atmosphere with its density scaled by the estimator's factor.
class ScaledAtmosphere final : public Atmosphere {
public:
    ScaledAtmosphere(AtmospherePtr inner, double factor) : m_inner(std::move(inner)), m_k(factor) {}
    AtmosphereProperties properties(double altitude_m) const override {
        AtmosphereProperties p = m_inner->properties(altitude_m);
        p.density_kg_m3 *= m_k;
        // The mean free path is inversely proportional to the density (Eq. 4.1).
        p.mean_free_path_m /= m_k;
        return p;
    }
    double density(double altitude_m) const override { return m_k * m_inner->density(altitude_m); }
    const GasProperties& gas() const override { return m_inner->gas(); }
    std::string name() const override { return m_inner->name(); }

private:
    AtmospherePtr m_inner;
    double m_k;
};

void require(bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("predictor-corrector: " + what);
}

}  // namespace

AtmospherePtr scaled_atmosphere(AtmospherePtr inner, double factor) {
    return std::make_shared<ScaledAtmosphere>(std::move(inner), factor);
}

PredictorCorrectorController::PredictorCorrectorController(PredictorCorrectorSettings s,
                                                           const SimulationSettings& truth,
                                                           const PassModels& truth_models)
    : m_s(std::move(s)),
      m_onboard(truth),
      m_onboard_models(truth_models),
      m_guidance_interval_s(truth.integrator.guidance_interval_s) {
    require(
        std::isfinite(m_s.target_bending_rad) && m_s.target_bending_rad > 0.0 && m_s.target_bending_rad < pi,
        "the target bending angle must be in (0, 180) deg");
    require(!m_s.target_inclination_rad ||
                (*m_s.target_inclination_rad >= 0.0 && *m_s.target_inclination_rad <= pi),
            "the target inclination must be in [0, 180] deg");
    require(std::isfinite(m_s.cycle_s) && m_s.cycle_s > 0.0, "the cycle must be > 0 s");
    require(std::isfinite(m_s.max_cycle_s) && m_s.max_cycle_s >= m_s.cycle_s,
            "the longest cycle must be at least the cycle");
    require(std::isfinite(m_s.settled_bank_rad) && m_s.settled_bank_rad >= 0.0,
            "the settled bank change must be >= 0 deg");
    require(m_s.bank_min_rad >= 0.0 && m_s.bank_max_rad <= pi && m_s.bank_min_rad < m_s.bank_max_rad,
            "the bank range must be within [0, 180] deg and not empty");
    require(m_s.max_iterations >= 1, "at least one prediction per cycle");
    require(m_s.density_filter_gain >= 0.0 && m_s.density_filter_gain <= 1.0,
            "the density filter gain must be in [0, 1]");
    require(m_s.max_step_rad > 0.0 && m_s.secant_perturbation_rad > 0.0, "the secant steps must be > 0");
    require(std::isfinite(m_s.bank_rate_rad_s) && m_s.bank_rate_rad_s >= 0.0, "the bank rate must be >= 0");
    require(std::isfinite(m_s.limit_margin) && m_s.limit_margin >= 0.0 && m_s.limit_margin < 1.0,
            "the limit margin must be in [0, 1)");
    require(truth_models.atmosphere != nullptr, "the run has no atmosphere");
    require(m_s.onboard.density_scale > 0.0, "the onboard density scale must be > 0");
    if (m_s.onboard.atmosphere) m_onboard_models.atmosphere = m_s.onboard.atmosphere;
    if (m_s.onboard.density_scale != 1.0)
        m_onboard_models.atmosphere =
            scaled_atmosphere(m_onboard_models.atmosphere, m_s.onboard.density_scale);
    if (m_s.onboard.cl_scale) m_onboard.vehicle.cl_scale = *m_s.onboard.cl_scale;
    if (m_s.onboard.cd_scale) m_onboard.vehicle.cd_scale = *m_s.onboard.cd_scale;
    if (m_s.onboard.method) m_onboard.integrator.method = *m_s.onboard.method;
    if (m_s.onboard.tolerance) m_onboard.integrator.tolerance = *m_s.onboard.tolerance;
    if (m_s.onboard.sample_interval_s) {
        require(std::isfinite(*m_s.onboard.sample_interval_s) && *m_s.onboard.sample_interval_s > 0.0,
                "the onboard sample interval must be > 0 s");
        m_onboard.integrator.guidance_interval_s = *m_s.onboard.sample_interval_s;
        m_onboard.integrator.output_interval_s = *m_s.onboard.sample_interval_s;
    }
    // A prediction flies a constant command: free steps across the instants, no samples kept.
    m_onboard.integrator.steps = StepMode::free;
    m_onboard.record_trajectory = false;
    m_dynamics = std::make_unique<Dynamics>(m_onboard, m_onboard_models);
    m_mag = std::clamp(m_s.initial_bank_rad, m_s.bank_min_rad, m_s.bank_max_rad);
    m_sign = m_s.initial_sign >= 0 ? 1 : -1;
    m_interval_s = m_s.cycle_s;
}

Prediction PredictorCorrectorController::predict(double t, const State& y, double bank_rad) const {
    Prediction p;
    SimulationSettings ps = m_onboard;
    ps.initial_state = y;
    // The pass ends where the whole pass began, not at the altitude of this state.
    ps.exit_altitude_m = m_exit_altitude_m;
    ps.integrator.max_time_s = m_onboard.integrator.max_time_s - t;
    if (!(ps.integrator.max_time_s > 0.0)) return p;
    PassModels pm = m_onboard_models;
    if (m_density_factor != 1.0)
        pm.atmosphere = std::make_shared<ScaledAtmosphere>(m_onboard_models.atmosphere, m_density_factor);
    if (m_drag_factor != m_density_factor) ps.vehicle.cd_scale *= m_drag_factor / m_density_factor;
    // Third bodies move with the time since the start of the pass, the prediction's starts now.
    for (ThirdBody& b : ps.perturbations.third_bodies) {
        auto f = b.position_m;
        b.position_m = [f, t](double tau) { return f(tau + t); };
    }
    ConstantController c(ControlCommand{bank_rad, m_s.alpha_rad, 0.0});
    ++m_predictions;
    SimulationResult r;
    try {
        r = simulate(ps, pm, c);
    } catch (const std::exception&) {
        return p;  // a prediction that fails leaves the command as it is
    }
    const PassSummary& sm = r.summary;
    p.exit_reason = sm.exit_reason;
    p.max_g_load = sm.max_g_load;
    p.max_heat_flux_w_m2 = sm.max_heat_flux_w_m2;
    p.heat_load_j_m2 = sm.heat_load_j_m2;
    if (sm.exit_reason != ExitReason::exited_atmosphere || !sm.conic_out.hyperbolic()) return p;
    const Vec3 in_dir = m_started ? m_incoming : incoming_asymptote(sm.conic_in);
    p.bending_rad = angle_between(in_dir, outgoing_asymptote(sm.conic_out));
    p.inclination_rad = sm.conic_out.inclination_rad;
    p.v_inf_mps = sm.conic_out.v_inf_mps;
    p.ok = std::isfinite(p.bending_rad);
    return p;
}

double PredictorCorrectorController::limit_excess(const Prediction& p) const {
    // Relative to the bound the command keeps, (1 - margin) x each limit (exactly the limit
    // without a margin).
    const double keep = 1.0 - m_s.limit_margin;
    double e = -INFINITY;
    if (m_s.max_g_load > 0.0) e = std::max(e, p.max_g_load / (keep * m_s.max_g_load) - 1.0);
    if (m_s.max_heat_flux_w_m2 > 0.0)
        e = std::max(e, p.max_heat_flux_w_m2 / (keep * m_s.max_heat_flux_w_m2) - 1.0);
    // The heat load is the whole pass's at exit: what has been flown plus the prediction's rest.
    if (m_s.max_heat_load_j_m2 > 0.0)
        e = std::max(e, (m_heat_load_j_m2 + p.heat_load_j_m2) / (keep * m_s.max_heat_load_j_m2) - 1.0);
    return e;
}

double PredictorCorrectorController::bound_by_limits(double t, const State& y, double m, Prediction& best) {
    const double lo_m = m_s.bank_min_rad;
    double best_m = m;
    // The limits bound the command: lower the magnitude (less lift down) until the predicted rest
    // of the pass is inside them. The largest magnitude inside them is searched between the
    // lift-up bound and the present magnitude, from where the limits put it on the last cycle
    // they bound it (it moves little from cycle to cycle): a secant on the excess kept inside the
    // bracket (bisection when it leaves it), at most max_iterations + 3 predictions, ending when
    // the excess is within a thousandth below the limit or the bracket is narrower than the
    // settled bank change.
    // Each limit's excess grows with the magnitude, so that the search moves the same way for all
    // of them: more lift down takes the pass deeper (a denser atmosphere: a higher peak g-load and
    // heat flux) and, at the hyperbolic speeds of an aerogravity assist, where the centrifugal
    // acceleration exceeds gravity and only the lift down holds the vehicle on a bending path,
    // also longer in the atmosphere; the heat load, the time integral of a heat flux that rises
    // with the density, grows with both. Toward lift up the pass is shallower and leaves sooner, so
    // lowering the magnitude lowers the heat load too (docs/guidance.md, Limits: from the start of
    // the Mars pass the predicted load rises with every magnitude that leaves the atmosphere; a
    // deeper one is captured, beyond every limit here).
    double a = lo_m, b = m;  // a: inside the limits (assumed until shown), b: beyond them
    double gb = limit_excess(best);
    bool have_a = false;
    double ga = 0.0;
    bool inside = false;
    double c = std::isfinite(m_limited_mag) && m_limited_mag > a && m_limited_mag < b
                   ? (m_limited_out ? a : m_limited_mag)
                   : 0.5 * (a + b);
    const double width = std::max(m_s.settled_bank_rad, 1e-6);
    for (int it = 0; it < m_s.max_iterations + 3; ++it) {
        const Prediction p = predict(t, y, m_sign * c);
        const double g = p.ok ? limit_excess(p) : INFINITY;
        if (p.ok && !(g > 0.0)) {
            a = c;
            ga = g;
            have_a = true;
            best = p;
            best_m = c;
            inside = true;
            if (g > -1e-3) break;  // on the limit
        } else {
            b = c;
            gb = g;
            if (c <= lo_m) break;  // not even the least lift down keeps them
        }
        if (b - a <= width && inside) break;
        double next = 0.5 * (a + b);
        if (have_a && std::isfinite(gb) && gb > ga) next = a + (b - a) * (0.0 - ga) / (gb - ga);
        // Strictly inside the bracket, so that every prediction narrows it.
        c = std::clamp(next, a + 0.05 * (b - a), b - 0.05 * (b - a));
    }
    const double bound = inside ? best_m : lo_m;  // nothing in range keeps them: the least lift down
    m_limited_mag = bound;
    m_limited_out = !inside;
    return bound;
}

void PredictorCorrectorController::correct(double t, const State& y) {
    // Longitudinal channel: a safeguarded secant on f(m) = bending(m) - target over the magnitude
    // m. A pass that does not leave (captured or impact) had too much lift down: f > 0.
    const double lo_m = m_s.bank_min_rad, hi_m = m_s.bank_max_rad;
    double m = m_mag;
    Prediction best;
    double best_m = m;
    bool any = false;
    double lo = lo_m, hi = hi_m;  // bracket of the root as far as known
    double prev_m = NAN, prev_f = NAN;
    for (int it = 0; it < m_s.max_iterations; ++it) {
        const Prediction p = predict(t, y, m_sign * m);
        const bool trapped =
            !p.ok && (p.exit_reason == ExitReason::captured || p.exit_reason == ExitReason::impact);
        if (!p.ok && !trapped) break;  // unusable: keep what we have
        const double f = p.ok ? p.bending_rad - m_s.target_bending_rad : INFINITY;
        if (p.ok && (!any || std::abs(f) <= std::abs(best.bending_rad - m_s.target_bending_rad))) {
            best = p;
            best_m = m;
            any = true;
        }
        if (f > 0.0)
            hi = std::min(hi, m);
        else
            lo = std::max(lo, m);
        if (p.ok && std::abs(f) <= m_s.bending_tolerance_rad) break;
        if (std::isfinite(prev_f) && std::isfinite(f) && m != prev_m) {
            const double slope = (f - prev_f) / (m - prev_m);
            if (std::isfinite(slope) && slope > 0.0) {
                m_slope = slope;
                m_have_slope = true;
            }
        }
        double next;
        if (!std::isfinite(f)) {
            next = 0.5 * (lo + m);  // back off toward the lift-up side
        } else if (m_have_slope) {
            next = m - f / m_slope;
        } else {
            next = m + (f > 0.0 ? -m_s.secant_perturbation_rad : m_s.secant_perturbation_rad);
        }
        next = std::clamp(next, m - m_s.max_step_rad, m + m_s.max_step_rad);
        // Stay inside the bracket (bisect when the step leaves it).
        if (next <= lo || next >= hi) next = 0.5 * (lo + hi);
        next = std::clamp(next, lo_m, hi_m);
        prev_m = m;
        prev_f = f;
        if (next == m) break;
        m = next;
    }
    if (!any) {
        ++m_failed_cycles;
        m_interval_s = m_s.cycle_s;
        m_next_cycle_s = t + m_interval_s;
        return;  // no usable prediction: the last command stays
    }
    m = best_m;
    const bool limited = limit_excess(best) > 0.0;
    if (limited) m = bound_by_limits(t, y, m, best);
    // Settled: the command moved little and no limit bounds it. A bound command stays on the
    // cycle: held longer, a pass that rides the limit crosses it between corrections by the
    // truth's difference from the prediction, and from a state past the limit nothing keeps it.
    const bool settled = !limited && std::abs(m - m_mag) <= m_s.settled_bank_rad;
    m_mag = m;
    m_last = best;
    // The next correction: sooner after one that moved the command, later after a settled one
    // (the lateral channel below may bring it forward to a reversal's instant).
    m_interval_s = settled ? std::min(2.0 * m_interval_s, m_s.max_cycle_s) : m_s.cycle_s;
    m_next_cycle_s = t + m_interval_s;

    // Lateral channel: with the present sign held the predicted exit inclination misses the
    // target by e_cur; with the sign reversed now and held, by e_alt. Reverse when e_cur overshoots
    // by more than the deadband on the side the present sign drives it and e_alt has come to the
    // aim below.
    const double target_i = m_target_inclination;
    const double e_cur = best.inclination_rad - target_i;
    if (std::abs(e_cur) > m_s.inclination_deadband_rad && m_mag > 0.0 && m_mag < pi) {
        const Prediction alt = predict(t, y, -m_sign * m_mag);
        if (alt.ok) {
            const double e_alt = alt.inclination_rad - target_i;
            const double d = e_cur > e_alt ? 1.0 : -1.0;  // the direction the present sign drives
            // c rises while the present sign is flown; switching when it crosses zero lands one
            // reversal on the target (earlier falls short on the far side, later leaves the error
            // it has then for good, as no sign can undo it). The first reversal comes a margin
            // early: the overshoot it leaves is one a second reversal can trim once the
            // dispersions have shown themselves (the two-reversal lateral logic of Zucchelli and
            // Mooij), where a late first one could not be undone.
            const double c = d * e_alt;
            const double aim = m_reversals == 0 ? -m_s.first_reversal_margin_rad : 0.0;
            const double db = m_s.inclination_deadband_rad;
            if (d * e_cur > db && c >= std::min(aim, -db)) {
                m_sign = -m_sign;
                ++m_reversals;
                m_last = alt;
                m_have_crossing = false;
                m_interval_s = m_s.cycle_s;
                m_next_cycle_s = t + m_interval_s;
            } else if (d * e_cur > db) {
                // Where c will reach the aim, from its rate since the last cycle: when that is
                // before the next cycle, correct again there (to the guidance instant) instead.
                if (m_have_crossing && t > m_crossing_t && c > m_crossing_c) {
                    const double rate = (c - m_crossing_c) / (t - m_crossing_t);
                    const double t_cross = t + (aim - c) / rate;
                    if (t_cross < m_next_cycle_s)
                        m_next_cycle_s = std::max(t + m_guidance_interval_s, t_cross);
                }
                m_have_crossing = true;
                m_crossing_t = t;
                m_crossing_c = c;
            }
        }
    }
}

ControlCommand PredictorCorrectorController::command(const GuidanceInput& in) {
    if (!m_started) {
        const Conic c0 = conic_from_state(in.state, m_onboard.body.mu_m3_s2);
        m_incoming = incoming_asymptote(c0);
        m_target_inclination = m_s.target_inclination_rad.value_or(c0.inclination_rad);
        const BodyConstants& b = m_onboard.body;
        const Vec3 r = in.state.head<3>();
        m_exit_altitude_m =
            b.geodetic_altitude ? model_altitude_m(b, r.x(), r.y(), r.z()) : r.norm() - b.radius_m;
        m_started = true;
    } else if (m_s.density_filter_gain > 0.0 && in.drag_acc_mps2 > 0.0) {
        // Fading-memory density estimate: the measured drag against the onboard model's at the
        // same state with the same command (unscaled onboard atmosphere).
        AeroState a;
        m_dynamics->derivative(in.time_s, in.state, in.previous, &a);
        if (a.drag_acc_mps2 > m_s.density_drag_threshold_mps2) {
            // The lift ratio measures the density alone when the model's C_L is right, the drag
            // ratio density times the C_D error: the density factor from the lift (from the drag
            // for a vehicle without lift), the drag coefficient's factor from their quotient.
            const double rd = in.drag_acc_mps2 / a.drag_acc_mps2;
            const double rl =
                a.lift_acc_mps2 > 0.0 && in.lift_acc_mps2 > 0.0 ? in.lift_acc_mps2 / a.lift_acc_mps2 : rd;
            if (std::isfinite(rd) && std::isfinite(rl)) {
                m_density_factor += m_s.density_filter_gain * (rl - m_density_factor);
                m_drag_factor += m_s.density_filter_gain * (rd - m_drag_factor);
            }
        }
    }
    // The heat load flown so far, by the trapezoid over the instants (before a correction, which
    // adds it to the predicted rest's).
    if (m_q_t < in.time_s) m_heat_load_j_m2 += 0.5 * (m_q_w_m2 + in.heat_flux_w_m2) * (in.time_s - m_q_t);
    m_q_t = in.time_s;
    m_q_w_m2 = in.heat_flux_w_m2;
    // Corrections on the cycle's instants (a half guidance interval of slack for rounding).
    if (in.time_s + 0.5 * m_guidance_interval_s >= m_next_cycle_s) {
        m_next_cycle_s = in.time_s + m_interval_s;  // correct() sets it again, unless it fails
        correct(in.time_s, in.state);
    }
    const double target = m_sign * m_mag;
    if (!(m_s.bank_rate_rad_s > 0.0)) return {target, m_s.alpha_rad, 0.0};
    if (m_have_flown) {
        // Toward the command along the shorter arc, at most the rate times the time since the
        // last instant (bank angles wrapped to (-180, 180] deg).
        const double most = m_s.bank_rate_rad_s * std::max(0.0, in.time_s - m_flown_t);
        const double d = std::remainder(target - m_flown, 2.0 * pi);
        m_flown = std::remainder(m_flown + std::clamp(d, -most, most), 2.0 * pi);
    } else {
        m_flown = target;
        m_have_flown = true;
    }
    m_flown_t = in.time_s;
    return {m_flown, m_s.alpha_rad, 0.0};
}

}  // namespace aga::guidance
