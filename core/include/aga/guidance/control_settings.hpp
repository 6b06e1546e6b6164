#pragma once
// The settings of each guidance law as one value, and the controller they make. The job layer
// fills a ControlSettings from the spec (api/src/control_spec.cpp); everything that flies a pass
// builds its controller here, so the laws' construction lives beside the laws.

#include <memory>
#include <optional>
#include <stdexcept>
#include <variant>
#include <vector>

#include "aga/computation_error.hpp"
#include "aga/guidance/guidance.hpp"
#include "aga/guidance/predictor_corrector.hpp"

namespace aga::guidance {

// A constant bank angle and angle of attack (the seed's constant-bank passes, Chapter 6).
struct ConstantBankSettings {
    double bank_rad = 0.0;
    double alpha_rad = 0.0;
};

// Node control over the atmospheric bending angle (Section 7.1) with bank reversals.
struct NodeLawSettings {
    NodeProfile profile;
    ReversalSettings reversal;
};

// The laws a drag-tracking reference pass may fly (not drag tracking itself).
using ReferenceControl = std::variant<ConstantBankSettings, NodeLawSettings, AltitudeHoldSettings>;

// Flight parameters of the initial state that differ for the reference pass (e.g. the nominal
// flight-path angle when the run itself is dispersed); unset ones are the run's own.
struct ReferenceStateOverrides {
    std::optional<double> altitude_m, latitude_rad, longitude_rad, speed_mps, flight_path_angle_rad,
        heading_rad;
    bool empty() const {
        return !altitude_m && !latitude_rad && !longitude_rad && !speed_mps && !flight_path_angle_rad &&
               !heading_rad;
    }
};

// Drag tracking (Section 9.1). The reference drag profile is given (`drag_reference`) or recorded
// by flying `reference_control` with the run's own settings (resolve_drag_reference).
struct DragTrackingLawSettings {
    DragTrackingSettings tracking;
    double alpha_rad = 0.0;
    // Angle of attack over the bending angle (a node reference's per-node values); empty: alpha_rad.
    std::vector<double> alpha_theta_rad, alpha_by_theta_rad;
    std::optional<ReferenceControl> reference_control;
    ReferenceStateOverrides reference_state;
    std::shared_ptr<const DragReference> drag_reference;
};

// The predictor-corrector law (predictor_corrector.hpp) is its own settings.
using ControlSettings = std::variant<ConstantBankSettings, NodeLawSettings, AltitudeHoldSettings,
                                     DragTrackingLawSettings, PredictorCorrectorSettings>;

// Thrown when the reference pass of drag tracking gives no drag profile (it never met the
// atmosphere): an outcome of the run, not of the settings' form (a run failure, hence a
// ComputationError).
class DragReferenceError : public ComputationError {
public:
    using ComputationError::ComputationError;
};

// The reference drag profile: the given one, or the one recorded on the reference pass (flown
// with `s` and its models `m`, the reference state overrides applied). Not drag tracking:
// nullptr. Throws DragReferenceError when the reference pass has fewer than 2 points in the
// atmosphere.
std::shared_ptr<const DragReference> resolve_drag_reference(const ControlSettings& c,
                                                            const SimulationSettings& s, const PassModels& m);
std::shared_ptr<const DragReference> resolve_drag_reference(const DragTrackingLawSettings& c,
                                                            const SimulationSettings& s, const PassModels& m);

// The controller of a law for a run with settings `s` and its models `m` (the body's mu and
// rotation rate, the vehicle's model, the guidance interval). Drag tracking resolves its
// reference first.
std::unique_ptr<Controller> make_controller(const ControlSettings& c, const SimulationSettings& s,
                                            const PassModels& m);
std::unique_ptr<Controller> make_controller(const ReferenceControl& c, const SimulationSettings& s,
                                            const PassModels& m);

// The drag-tracking settings of a drag-tracking law, else nullptr.
inline const DragTrackingLawSettings* drag_tracking(const ControlSettings& c) {
    return std::get_if<DragTrackingLawSettings>(&c);
}
inline DragTrackingLawSettings* drag_tracking(ControlSettings& c) {
    return std::get_if<DragTrackingLawSettings>(&c);
}

}  // namespace aga::guidance
