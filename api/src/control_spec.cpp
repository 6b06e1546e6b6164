#include "aga/api/control_spec.hpp"

#include "aga/constants.hpp"

namespace aga::api {

namespace {
constexpr double deg = constants::deg;
}

void read_control(const Reader& r, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                  ControlSpec& c, json& norm, bool required) {
    if (!r.has("control")) {
        if (required) r.fail("control", "missing required key 'spec.control' (e.g. {\"type\": \"constant\", \"bank_deg\": 0})");
        return;
    }
    const Reader cr = r.object("control");
    // angle_of_attack_resolved_deg is an output of "max_ld", echoed in the normalised spec and
    // recomputed when that spec is read again.
    cr.allow_only({"type", "bank_deg", "angle_of_attack_deg", "angle_of_attack_resolved_deg"});
    c.type = cr.choice("type", "constant", {"constant"});
    const double bank_deg = cr.number("bank_deg", 0.0, Range::closed(-360.0, 360.0));
    c.bank_rad = bank_deg * deg;
    json cn = {{"type", c.type}, {"bank_deg", bank_deg}};
    if (cr.has("angle_of_attack_deg") && cr.raw("angle_of_attack_deg").is_string()) {
        if (cr.string("angle_of_attack_deg") != "max_ld")
            cr.fail("angle_of_attack_deg", "'" + cr.field("angle_of_attack_deg") + "' must be a number or \"max_ld\"");
        const auto max_ld = s.vehicle.aerodynamics->alpha_at_max_lift_to_drag_rad();
        if (!max_ld)
            cr.fail("angle_of_attack_deg",
                    "\"max_ld\" needs an aerodynamic model that knows its maximum L/D (table or waverider)");
        c.alpha_max_ld = true;
        c.alpha_rad = *max_ld;
        cn["angle_of_attack_deg"] = "max_ld";
        cn["angle_of_attack_resolved_deg"] = c.alpha_rad / deg;
    } else {
        const double dflt = alpha_default_rad ? *alpha_default_rad / deg : 0.0;
        const double alpha_deg = cr.number("angle_of_attack_deg", dflt, Range::closed(-90.0, 90.0));
        c.alpha_rad = alpha_deg * deg;
        cn["angle_of_attack_deg"] = alpha_deg;
    }
    norm["control"] = cn;
}

std::unique_ptr<Controller> make_controller(const ControlSpec& c, const SimulationSettings&) {
    return std::make_unique<ConstantController>(ControlCommand{c.bank_rad, c.alpha_rad, 0.0});
}

}  // namespace aga::api
