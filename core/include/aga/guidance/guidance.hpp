#pragma once
// Guidance laws of chapters 7 and 9: node control over the atmospheric bending angle (Section
// 7.1, Eq. 7.2) with bank reversals on the inclination error (7.3) or on the orbital-plane error
// (the fix Section 7.9 asks for), and drag tracking (Section 9.1, Eqs. 9.1-9.8 with the
// derivatives of Appendix B), its exit-phase lateral law (9.9) and rate-limited reversals (9.10).

#include <memory>
#include <numbers>
#include <optional>
#include <vector>

#include "aga/control.hpp"
#include "aga/guidance/interpolation.hpp"
#include "aga/simulator.hpp"

namespace aga::guidance {

// When the sign of the bank angle flips. The magnitude comes from the guidance law; the sign
// is chosen so that the lateral lift reduces the error once the error passes the threshold.
struct ReversalSettings {
    enum class Mode { none, inclination, plane };
    Mode mode = Mode::inclination;
    double threshold_rad = 3.0 * std::numbers::pi / 180.0;  // Section 7.5: 3 deg
    std::optional<double> target_inclination_rad;           // default: the inclination at the start
    int initial_sign = 1;                                   // +1: lift to the right of the airspeed first
};

class ReversalLogic {
public:
    ReversalLogic() = default;
    explicit ReversalLogic(ReversalSettings s) : m_s(s), m_sign(s.initial_sign >= 0 ? 1 : -1) {}
    // Updates and returns the bank sign (+1 or -1) for the state; the first call fixes the
    // initial orbital plane.
    int update(const State& inertial);
    int sign() const { return m_sign; }
    int reversals() const { return m_reversals; }
    // The sign of the bank angle whose lateral lift reduces the inclination error now (0 when
    // the error is zero or the geometry leaves it undefined).
    int sign_reducing_inclination_error(const State& inertial) const;
    double inclination_error_rad(const State& inertial) const;
    double plane_error_rad(const State& inertial) const;

private:
    void initialise(const State& inertial);
    ReversalSettings m_s;
    int m_sign = 1;
    int m_reversals = 0;
    bool m_initialised = false;
    double m_target_inclination = 0.0;
    Vec3 m_h0 = Vec3::Zero();
};

// Bank-angle magnitude (and optionally angle of attack) as Hermite splines over the
// atmospheric bending angle theta; theta beyond the last node holds its value.
struct NodeProfile {
    std::vector<double> theta_rad;  // strictly increasing, >= 2 nodes
    std::vector<double> bank_rad;   // magnitudes in [0, pi]
    std::vector<double> alpha_rad;  // empty: the constant `alpha_constant_rad`
    double alpha_constant_rad = 0.0;
    // theta_i linearly spaced from 0 to 180 deg (Section 7.1).
    static std::vector<double> default_theta_rad(std::size_t n);
};

class NodeController final : public Controller {
public:
    // Throws std::invalid_argument for fewer than 2 nodes or mismatched lengths.
    NodeController(const NodeProfile& profile, ReversalSettings reversal);
    ControlCommand command(const GuidanceInput& in) override;
    // The state (reversals) and the atmospheric bending angle only.
    bool reads_flight_state() const override { return false; }
    double bank_magnitude_rad(double theta_rad) const;
    double alpha_rad(double theta_rad) const;
    const ReversalLogic& reversal() const { return m_reversal; }

private:
    HermiteSpline m_bank, m_alpha;
    double m_alpha_constant;
    ReversalLogic m_reversal;
};

// Altitude hold: the constant-altitude cruise the seed's optimised AGAs fly (Rosetta ~300 s,
// Fig. 8.2a; Ulysses ~700 s, Fig. 8.5a), as a feedback law instead of an open-loop node profile.
// The vertical lift component cancels the rest of the flight-path-angle equation (Eq. 6.5: gravity,
// centripetal and Coriolis terms, plus the centrifugal term of the full rotating-frame equation,
// Vinh, Busemann and Culp 1980) and adds a
// second-order response of the altitude error, ḧ = -2ζω ḣ - ω² sat(h - h_ref); cos σ = that / L,
// saturated to [-1, 1]. The rest of the lift is lateral, its sign set by the reversal logic.
// From the atmospheric bending angle `exit_theta_rad` on the bank is `exit_bank_rad` (0: lift up,
// the fastest way out). As Section 8.2 describes, the bank magnitude falls as the vehicle slows:
// less vertical lift is needed, more is left to turn the plane.
struct AltitudeHoldSettings {
    double altitude_m = 0.0;
    double exit_theta_rad = std::numbers::pi;
    double exit_bank_rad = 0.0;
    double natural_frequency_rad_s = 0.1;
    double damping = 0.7;
    // The altitude error the law acts on is limited to this (m; <= 0: no limit): far above the
    // hold altitude the damping term then brakes the descent instead of the error term pulling
    // the vehicle down into an overshoot. One scale height by default (api::make_controller).
    double max_altitude_error_m = 0.0;
    double alpha_rad = 0.0;
    // Angle-of-attack modulation (the seed's recommendation, Section 10.2): with a model given, the
    // lift is sized to the vertical lift the law wants by α in [alpha_min, alpha_max] with the bank
    // at 0° or 180°, so no lift goes sideways and no reversals are needed; only where even
    // alpha_min gives too much lift is the excess turned sideways (bank as above).
    bool modulate_alpha = false;
    double alpha_min_rad = 0.0, alpha_max_rad = 0.0;
    ReversalSettings reversal;
};

class AltitudeHoldController final : public Controller {
public:
    // mu and the rotation rate of the body (the Coriolis and centrifugal terms of the EOM).
    // `aero`: the vehicle's model, needed for angle-of-attack modulation (else unused).
    AltitudeHoldController(AltitudeHoldSettings s, double mu_m3_s2, double rotation_rate_rad_s,
                           AerodynamicModelPtr aero = nullptr);
    ControlCommand command(const GuidanceInput& in) override;
    const ReversalLogic& reversal() const { return m_reversal; }

private:
    AltitudeHoldSettings m_s;
    double m_mu, m_w;
    AerodynamicModelPtr m_aero;
    double m_last_alpha = 0.0;
    ReversalLogic m_reversal;
};

// The vehicle/planet model the drag-tracking law differentiates (Appendix B): exponential
// density with one scale height (the seed's assumption, Section 9.3.2), central gravity,
// rotation rate for the Coriolis term.
struct DragModel {
    double mu_m3_s2 = 0.0;
    double rotation_rate_rad_s = 0.0;
    double scale_height_m = 11100.0;
};

// One guidance-instant evaluation of D, D' and the a, b of Eqs. (9.4)-(9.7), with C_D'/C_D and
// C_D''/C_D from backward differences (5.7, 5.9) of D/(rho V^2), which is proportional to C_D.
class DragEstimator {
public:
    DragEstimator(DragModel m, double guidance_interval_s) : m_m(m), m_k(guidance_interval_s) {}
    struct Values {
        double energy =
            0.0;  // V_R^2/2 - mu/r - omega^2 (x^2 + y^2)/2: lift cannot change it (see docs/guidance.md)
        double drag = 0.0;  // D, m/s^2
        double lift_over_drag = 0.0;
        double drag_rate = 0.0;   // D' = dD/dE, Eq. (B.19), 1/m
        double a = 0.0, b = 0.0;  // D'' = a + b (L/D) cos(sigma), Eqs. (9.6), (9.7)
        double speed = 0.0;
    };
    Values update(const GuidanceInput& in);

private:
    DragModel m_m;
    BackwardDifference m_k;
};

struct DragReference {
    // Ascending in energy, one entry per guidance instant of the reference pass with drag > 0.
    std::vector<double> energy_j_kg, drag_mps2, drag_rate_per_m, drag_second_per_m_j, bank_rad;
    std::vector<double> theta_rad, bank_by_theta_rad;  // ascending theta, for the open-loop arrival phase
};

struct DragTrackingSettings {
    double zeta = 0.662;  // Section 9.1 (SADE-tuned)
    double omega_rad_s = 0.126;
    double drag_threshold_mps2 = 0.6;  // D_T
    double bank_rate_rad_s = 0.0;      // Eq. (9.10); 0: instantaneous reversals
    bool exit_lateral = true;          // Eq. (9.9) in the exit phase; false: the reference bank
    double exit_gain_per_rad = 1.0 / (3.0 * std::numbers::pi / 180.0);  // kappa_0: 90 deg at 3 deg error
    ReversalSettings reversal;
    DragModel model;
};

// Flies `reference_controller` with `settings` and records the drag reference: D, D' by the
// same estimator as the tracker, and D''_ref = a + b (L/D) cos(sigma_ref) (Eq. 9.4), so that the
// same initial state gives back the reference bank profile (the check of Section 6.3.1).
DragReference record_drag_reference(const SimulationSettings& settings, const PassModels& models,
                                    Controller& reference_controller, const DragTrackingSettings& tracking,
                                    SimulationResult* reference_result = nullptr);

class DragTrackingController final : public Controller {
public:
    // Throws std::invalid_argument when the reference has fewer than 2 points.
    // `alpha_by_theta` (optional, may be empty) overrides the constant angle of attack.
    DragTrackingController(std::shared_ptr<const DragReference> ref, DragTrackingSettings s, double alpha_rad,
                           double guidance_interval_s, HermiteSpline alpha_by_theta = {});
    ControlCommand command(const GuidanceInput& in) override;
    enum class Phase { arrival, tracking, exit };
    Phase phase() const { return m_phase; }
    const ReversalLogic& reversal() const { return m_reversal; }

private:
    double rate_limited(double desired, double dt);
    std::shared_ptr<const DragReference> m_ref;
    DragTrackingSettings m_s;
    double m_alpha;
    double m_dt;
    HermiteSpline m_d, m_d1, m_d2, m_bank_theta, m_alpha_theta;
    DragEstimator m_est;
    ReversalLogic m_reversal;
    Phase m_phase = Phase::arrival;
    double m_bank = 0.0;
    bool m_started = false;
    bool m_reversing = false;
};

}  // namespace aga::guidance
