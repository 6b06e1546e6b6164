#pragma once
// The `control` object of a simulate spec and the controller it makes:
//   {"type": "constant", "bank_deg", "angle_of_attack_deg"}
//   {"type": "nodes", "bank_deg": [...], "theta_deg": [...], "angle_of_attack_deg", "reversal": {...}}
//   {"type": "drag_tracking", "reference": {nodes control} | {"energy_j_kg", "drag_mps2", ...}, gains...}
// (docs/guidance.md has every key.)

#include <memory>
#include <optional>
#include <string>

#include "aga/api/job.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/guidance/guidance.hpp"
#include "aga/simulator.hpp"

namespace aga::api {

struct ControlSpec {
    std::string type = "constant";
    double bank_rad = 0.0;
    double alpha_rad = 0.0;
    bool alpha_max_ld = false;  // "angle_of_attack_deg": "max_ld"
    // "nodes"
    guidance::NodeProfile nodes;
    guidance::ReversalSettings reversal;
    // "altitude_hold" (its reversal is `reversal`, its angle of attack `alpha_rad`)
    guidance::AltitudeHoldSettings hold;
    // "drag_tracking": the reference is a control (flown with the run's own settings to record its
    // drag profile) or an inline drag profile.
    guidance::DragTrackingSettings tracking;
    std::shared_ptr<const ControlSpec> reference_control;
    std::shared_ptr<const guidance::DragReference> drag_reference;
    // reference.initial_state: keys of spec.initial_state that differ for the reference pass
    // (e.g. the nominal flight-path angle when the run itself is dispersed).
    std::vector<std::pair<std::string, double>> reference_state;
};

// The scale height the drag-tracking and altitude-hold laws assume (Section 9.3.2: an
// exponential atmosphere), from the run's own density between 40 and 50 km, or the body's table
// value without one.
double default_scale_height(const SimulationSettings& s);

// An `altitude_hold` control as the spec writes it (read back by read_control to the same settings).
json altitude_hold_json(const guidance::AltitudeHoldSettings& h);

// Reads spec.control into `c` and its normalised form into norm["control"]. `alpha_default_rad`
// is the vehicle model's default angle of attack (waverider, table), if any. Throws
// ValidationError; a missing control is an error only when `required`.
void read_control(const Reader& spec, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                  ControlSpec& c, json& norm, bool required);

// Reads one control object (the value of a `control` key) at `path`; returns its normalised form.
json read_control_object(const Reader& cr, const SimulationSettings& s,
                         std::optional<double> alpha_default_rad, ControlSpec& c);

// Reversal settings {"mode", "threshold_deg", "target_inclination_deg", "initial_sign"}; the
// normalised form goes to `norm`.
guidance::ReversalSettings read_reversal(const Reader& r, json& norm);
json reversal_json(const guidance::ReversalSettings& s);

// For drag tracking: the reference drag profile, flying the reference control with `s` when
// the spec gave a control rather than a profile. Other control types: nullptr.
std::shared_ptr<const guidance::DragReference> resolve_drag_reference(const ControlSpec& c,
                                                                      const SimulationSettings& s);

std::unique_ptr<Controller> make_controller(const ControlSpec& c, const SimulationSettings& s);

}  // namespace aga::api
