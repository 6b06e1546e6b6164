#include "aga/guidance/control_settings.hpp"

#include "aga/flight_parameters.hpp"

namespace aga::guidance {

namespace {

// A law's controller; `s` gives what the laws need of the run.
struct ControllerFactory {
    const SimulationSettings& s;
    const PassModels& m;

    std::unique_ptr<Controller> operator()(const ConstantBankSettings& c) const {
        return std::make_unique<ConstantController>(ControlCommand{c.bank_rad, c.alpha_rad, 0.0});
    }
    std::unique_ptr<Controller> operator()(const NodeLawSettings& c) const {
        return std::make_unique<NodeController>(c.profile, c.reversal);
    }
    std::unique_ptr<Controller> operator()(const AltitudeHoldSettings& c) const {
        return std::make_unique<AltitudeHoldController>(c, s.body.mu_m3_s2, s.body.rotation_rate_rad_s,
                                                        m.aerodynamics);
    }
    std::unique_ptr<Controller> operator()(const DragTrackingLawSettings& c) const {
        HermiteSpline alpha;
        if (!c.alpha_by_theta_rad.empty()) alpha = HermiteSpline(c.alpha_theta_rad, c.alpha_by_theta_rad);
        return std::make_unique<DragTrackingController>(resolve_drag_reference(c, s, m), c.tracking,
                                                        c.alpha_rad, s.integrator.guidance_interval_s, alpha);
    }
    std::unique_ptr<Controller> operator()(const PredictorCorrectorSettings& c) const {
        return std::make_unique<PredictorCorrectorController>(c, s, m);
    }
};

}  // namespace

std::shared_ptr<const DragReference> resolve_drag_reference(const DragTrackingLawSettings& c,
                                                            const SimulationSettings& s,
                                                            const PassModels& m) {
    if (c.drag_reference) return c.drag_reference;
    if (!c.reference_control)
        throw std::invalid_argument("drag tracking needs a reference drag profile or a reference control");
    auto ref_controller = make_controller(*c.reference_control, s, m);
    SimulationSettings rs = s;
    rs.record_trajectory = false;
    const ReferenceStateOverrides& o = c.reference_state;
    if (!o.empty()) {
        const double w = s.body.rotation_rate_rad_s, R = s.body.radius_m;
        FlightParameters fp = flight_parameters(s.initial_state, 0.0, w, R);
        if (o.altitude_m) fp.altitude_m = *o.altitude_m;
        if (o.latitude_rad) fp.latitude_rad = *o.latitude_rad;
        if (o.longitude_rad) fp.longitude_rad = *o.longitude_rad;
        if (o.speed_mps) fp.speed_mps = *o.speed_mps;
        if (o.flight_path_angle_rad) fp.flight_path_angle_rad = *o.flight_path_angle_rad;
        if (o.heading_rad) fp.heading_rad = *o.heading_rad;
        fp.radius_m = R + fp.altitude_m;
        rs.initial_state = inertial_state(fp, 0.0, w, R);
    }
    auto ref = std::make_shared<DragReference>(record_drag_reference(rs, m, *ref_controller, c.tracking));
    if (ref->energy_j_kg.size() < 2)
        throw DragReferenceError("the reference pass gave no drag profile (it never met the atmosphere)");
    return ref;
}

std::shared_ptr<const DragReference> resolve_drag_reference(const ControlSettings& c,
                                                            const SimulationSettings& s,
                                                            const PassModels& m) {
    const auto* t = drag_tracking(c);
    return t ? resolve_drag_reference(*t, s, m) : nullptr;
}

std::unique_ptr<Controller> make_controller(const ControlSettings& c, const SimulationSettings& s,
                                            const PassModels& m) {
    return std::visit(ControllerFactory{s, m}, c);
}

std::unique_ptr<Controller> make_controller(const ReferenceControl& c, const SimulationSettings& s,
                                            const PassModels& m) {
    return std::visit(ControllerFactory{s, m}, c);
}

}  // namespace aga::guidance
