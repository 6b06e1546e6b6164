#pragma once
// Numerical predictor-corrector guidance for an aerogravity assist. Every guidance cycle the law
// predicts the rest of the pass with an onboard model (the same simulator, its own atmosphere and
// aerodynamic scales) and corrects the bank-angle magnitude, held constant to the exit, by a
// safeguarded secant step so that the predicted velocity bending angle (the angle between the
// incoming asymptote of the pass and the outgoing asymptote of the predicted exit state) equals
// the target. The lateral channel reverses the bank when the predicted outgoing inclination with
// the present sign overshoots the target by more than a deadband and the reversed sign would not
// fall short by more than it. The g-load, heat-flux and heat-load limits bound the magnitude: where
// the predicted pass exceeds one, the magnitude is lowered (less lift down, a shallower and shorter
// pass) until it does not. Fading-memory filters on the ratios of the measured lift and drag to
// the onboard model's at the same state scale the onboard density and drag coefficient.
//
// This is the family of the fully numerical predictor-corrector aerocapture guidance (Lu, Cerimele,
// Tigges and Matz, JGCD 38(4), 2015) with the target moved from the apoapsis to the outgoing V-inf
// direction; the tracking law it is compared with is the drag tracking of Chapter 9 of Hess,
// "Aerogravity assists" (MSc thesis, TU Delft), Table 9.1.

#include <limits>
#include <memory>
#include <numbers>
#include <optional>

#include "aga/control.hpp"
#include "aga/simulator.hpp"

namespace aga::guidance {

// `inner` with its density (and the inverse of its mean free path) multiplied by `factor`.
AtmospherePtr scaled_atmosphere(AtmospherePtr inner, double factor);

// The model the law predicts with; unset members are the truth's (the run's own settings and
// models).
struct OnboardModel {
    AtmospherePtr atmosphere;    // null: the truth's
    double density_scale = 1.0;  // on the onboard atmosphere (scaled_atmosphere)
    std::optional<double> cl_scale, cd_scale;
    std::optional<IntegratorMethod> method;
    std::optional<StepTolerance> tolerance;
    // The interval of the prediction's nodes, where its g-load and heat flux are sampled (the
    // limits' figures) and its heat load summed; unset: the truth's guidance and output intervals.
    std::optional<double> sample_interval_s;
};

struct PredictorCorrectorSettings {
    double target_bending_rad = 0.0;               // velocity bending angle to hit
    std::optional<double> target_inclination_rad;  // default: the inclination at the start
    double cycle_s = 2.0;                          // between corrections (rounded up to guidance instants)
    // A settled correction (the magnitude moved by at most `settled_bank_rad`, no reversal, no
    // limit bounding it) doubles the interval to the next, up to
    // `max_cycle_s`; any other goes back to `cycle_s`. max_cycle_s == cycle_s: a correction
    // every cycle, as with a fixed cycle.
    double max_cycle_s = 8.0;
    double settled_bank_rad = 0.5 * std::numbers::pi / 180.0;
    double initial_bank_rad = 110.0 * std::numbers::pi / 180.0;       // first guess of the magnitude
    double bank_min_rad = 0.0, bank_max_rad = std::numbers::pi;       // the magnitude's range
    double secant_perturbation_rad = 2.0 * std::numbers::pi / 180.0;  // first secant step
    double max_step_rad = 30.0 * std::numbers::pi / 180.0;            // per correction
    int max_iterations = 3;                                           // predictions per correction
    double bending_tolerance_rad = 0.002 * std::numbers::pi / 180.0;  // stop correcting below this
    double inclination_deadband_rad = 0.03 * std::numbers::pi / 180.0;
    // How far past the target (on the far side) the first reversal aims, for a second to trim.
    double first_reversal_margin_rad = 0.25 * std::numbers::pi / 180.0;
    int initial_sign = 1;  // +1: lift to the right of the airspeed first
    // The flown bank follows the command at most this fast, the shorter way round (a reversal
    // from +110 deg to -110 deg turns through 180 deg); 0: at once. The predictions assume the
    // command is flown from the present instant (the turn's own effect is not predicted).
    double bank_rate_rad_s = 0.0;
    // Fading-memory density estimator: K <- K + gain (D_measured / D_model - K) at every guidance
    // instant where the model's drag is above the threshold; 0 switches it off.
    double density_filter_gain = 0.1;
    double density_drag_threshold_mps2 = 0.5;
    // Limits that bound the command (<= 0: none).
    double max_g_load = 0.0;
    double max_heat_flux_w_m2 = 0.0;
    // On the stagnation heat load at exit: the load flown so far (the trapezoid of the heat flux
    // over the guidance instants, GuidanceInput::heat_flux_w_m2) plus the predicted rest's.
    double max_heat_load_j_m2 = 0.0;
    // The fraction of each limit the command keeps away from: the predicted rest of the pass is
    // held below (1 - limit_margin) x the limit, so that the truth's difference from the
    // prediction (a density the estimator has not seen yet, the flown bank's lag) can cross the
    // bound without crossing the limit. In [0, 1); 0: the command may ride the limit.
    double limit_margin = 0.0;
    double alpha_rad = 0.0;
    OnboardModel onboard;
};

// One prediction of the rest of the pass.
struct Prediction {
    bool ok = false;  // the pass left the atmosphere on a hyperbola
    ExitReason exit_reason = ExitReason::time_limit;
    double bending_rad = 0.0;      // velocity bending from the pass's incoming asymptote
    double inclination_rad = 0.0;  // of the predicted exit conic
    double v_inf_mps = 0.0;
    double max_g_load = 0.0, max_heat_flux_w_m2 = 0.0;
    double heat_load_j_m2 = 0.0;  // of the predicted rest of the pass only (from its start)
};

class PredictorCorrectorController final : public Controller {
public:
    // `truth`: the run's settings (the onboard model's defaults, third bodies, time limit) and
    // `truth_models` its models. Throws std::invalid_argument for settings outside their ranges.
    PredictorCorrectorController(PredictorCorrectorSettings s, const SimulationSettings& truth,
                                 const PassModels& truth_models);
    PredictorCorrectorController(const PredictorCorrectorController&) = delete;
    PredictorCorrectorController& operator=(const PredictorCorrectorController&) = delete;
    ControlCommand command(const GuidanceInput& in) override;
    // The rest of the pass from (t, y) flown by the onboard model with the bank `bank_rad` (signed)
    // held to the exit; the incoming asymptote is the pass's (set on the first command, else that
    // of y itself).
    Prediction predict(double t, const State& y, double bank_rad) const;
    double density_factor() const { return m_density_factor; }
    double drag_factor() const { return m_drag_factor; }
    double bank_magnitude_rad() const { return m_mag; }
    int sign() const { return m_sign; }
    int reversals() const { return m_reversals; }
    int predictions() const { return m_predictions; }
    int failed_cycles() const { return m_failed_cycles; }
    // The heat load flown up to the last command: the trapezoid of GuidanceInput::heat_flux_w_m2
    // over the instants the law was called on.
    double flown_heat_load_j_m2() const { return m_heat_load_j_m2; }
    // The last successful prediction with the command flown now.
    const Prediction& last_prediction() const { return m_last; }

private:
    void correct(double t, const State& y);
    double limit_excess(const Prediction& p) const;
    // The largest magnitude up to `m` whose predicted rest of the pass keeps the limits (the
    // least lift down when none does); `best` becomes its prediction when one keeps them.
    double bound_by_limits(double t, const State& y, double m, Prediction& best);
    PredictorCorrectorSettings m_s;
    SimulationSettings m_onboard;          // with the truth's defaults filled in
    PassModels m_onboard_models;           // the truth's, the onboard atmosphere in place
    std::unique_ptr<Dynamics> m_dynamics;  // of m_onboard, for the density estimator
    double m_guidance_interval_s;
    Vec3 m_incoming = Vec3::Zero();
    double m_exit_altitude_m = std::numeric_limits<double>::quiet_NaN();  // NaN: that of the state
    bool m_started = false;
    double m_next_cycle_s = 0.0;
    double m_interval_s = 0.0;  // to the next correction: cycle_s, doubled while settled
    double m_target_inclination = 0.0;
    double m_mag = 0.0;
    int m_sign = 1;
    int m_reversals = 0;
    // The limit search's memory: the magnitude the limits allowed on the last cycle they bound the
    // command (NaN: none yet), and whether that cycle found nothing inside them.
    double m_limited_mag = std::numeric_limits<double>::quiet_NaN();
    bool m_limited_out = false;
    double m_density_factor = 1.0;  // measured lift over the model's: the density's factor
    double m_drag_factor = 1.0;     // measured drag over the model's: density times C_D's factor
    // The secant's memory: the last two (magnitude, bending error) pairs of the previous cycle.
    bool m_have_slope = false;
    double m_slope = 0.0;  // d(bending)/d(magnitude), from the last two predictions
    // The lateral channel's last look at the reversal criterion (time, value) with the present sign.
    bool m_have_crossing = false;
    double m_crossing_t = 0.0, m_crossing_c = 0.0;
    // The bank flown under a rate limit, and when it was.
    bool m_have_flown = false;
    double m_flown = 0.0, m_flown_t = 0.0;
    // The flown heat load and the last instant's (time, heat flux) it was summed to.
    double m_heat_load_j_m2 = 0.0;
    double m_q_t = 0.0, m_q_w_m2 = 0.0;
    mutable int m_predictions = 0;
    int m_failed_cycles = 0;
    Prediction m_last;
};

}  // namespace aga::guidance
