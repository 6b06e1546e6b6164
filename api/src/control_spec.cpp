#include "aga/api/control_spec.hpp"

#include <algorithm>
#include <cmath>

#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"

namespace aga::api {

namespace {
constexpr double deg = constants::deg;

// angle_of_attack_deg: a number, "max_ld", or (when `per_node` > 0) one value per node.
void read_alpha(const Reader& cr, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                ControlSpec& c, json& cn, std::size_t per_node) {
    if (cr.has("angle_of_attack_deg") && cr.raw("angle_of_attack_deg").is_string()) {
        if (cr.string("angle_of_attack_deg") != "max_ld")
            cr.fail("angle_of_attack_deg",
                    "'" + cr.field("angle_of_attack_deg") + "' must be a number or \"max_ld\"");
        const auto max_ld = s.vehicle.aerodynamics->alpha_at_max_lift_to_drag_rad();
        if (!max_ld)
            cr.fail("angle_of_attack_deg",
                    "\"max_ld\" needs an aerodynamic model that knows its maximum L/D (table or waverider)");
        c.alpha_max_ld = true;
        c.alpha_rad = *max_ld;
        cn["angle_of_attack_deg"] = "max_ld";
        cn["angle_of_attack_resolved_deg"] = c.alpha_rad / deg;
    } else if (per_node > 0 && cr.has("angle_of_attack_deg") && cr.raw("angle_of_attack_deg").is_array()) {
        const auto a = cr.numbers("angle_of_attack_deg", 0, Range::closed(-90.0, 90.0));
        if (a.size() != per_node)
            cr.fail("angle_of_attack_deg", "'" + cr.field("angle_of_attack_deg") +
                                               "' needs one value per node (" + std::to_string(per_node) +
                                               ")");
        c.nodes.alpha_rad.clear();
        for (double v : a) c.nodes.alpha_rad.push_back(v * deg);
        c.alpha_rad = c.nodes.alpha_rad.front();
        cn["angle_of_attack_deg"] = a;
    } else {
        const double dflt = alpha_default_rad ? *alpha_default_rad / deg : 0.0;
        const double alpha_deg = cr.number("angle_of_attack_deg", dflt, Range::closed(-90.0, 90.0));
        c.alpha_rad = alpha_deg * deg;
        cn["angle_of_attack_deg"] = alpha_deg;
    }
    c.nodes.alpha_constant_rad = c.alpha_rad;
}

json read_nodes(const Reader& cr, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                ControlSpec& c) {
    cr.allow_only(
        {"type", "bank_deg", "theta_deg", "angle_of_attack_deg", "angle_of_attack_resolved_deg", "reversal"});
    if (!cr.has("bank_deg") || !cr.raw("bank_deg").is_array())
        cr.fail("bank_deg",
                "'" + cr.field("bank_deg") + "' must be a list of bank-angle magnitudes (deg), one per node");
    const auto bank = cr.numbers("bank_deg", 0, Range::closed(0.0, 180.0));
    if (bank.size() < 2)
        cr.fail("bank_deg",
                "'" + cr.field("bank_deg") + "' needs at least 2 nodes, got " + std::to_string(bank.size()));
    json cn = {{"type", "nodes"}, {"bank_deg", bank}};
    std::vector<double> theta;
    if (cr.has("theta_deg")) {
        theta = cr.numbers("theta_deg", 0, Range::closed(0.0, 360.0));
        if (theta.size() != bank.size())
            cr.fail("theta_deg", "'" + cr.field("theta_deg") + "' needs one value per node (" +
                                     std::to_string(bank.size()) + ")");
        for (std::size_t i = 1; i < theta.size(); ++i)
            if (!(theta[i] > theta[i - 1]))
                cr.fail("theta_deg", "'" + cr.field("theta_deg") + "' must be strictly increasing");
    } else {
        for (double t : guidance::NodeProfile::default_theta_rad(bank.size())) theta.push_back(t / deg);
    }
    cn["theta_deg"] = theta;
    c.nodes = {};
    for (double t : theta) c.nodes.theta_rad.push_back(t * deg);
    for (double b : bank) c.nodes.bank_rad.push_back(b * deg);
    read_alpha(cr, s, alpha_default_rad, c, cn, bank.size());
    static const json empty = json::object();
    json rn;
    c.reversal =
        read_reversal(Reader(cr.has("reversal") ? cr.raw("reversal") : empty, cr.field("reversal")), rn);
    cn["reversal"] = rn;
    return cn;
}

json read_altitude_hold(const Reader& cr, const SimulationSettings& s,
                        std::optional<double> alpha_default_rad, ControlSpec& c) {
    cr.allow_only({"type", "altitude_m", "exit_theta_deg", "exit_bank_deg", "natural_frequency_rad_s",
                   "damping", "max_altitude_error_m", "alpha_bounds_deg", "angle_of_attack_deg",
                   "angle_of_attack_resolved_deg", "reversal"});
    guidance::AltitudeHoldSettings& h = c.hold;
    h = {};
    h.altitude_m = cr.number("altitude_m", Range::positive());
    h.exit_theta_rad = cr.number("exit_theta_deg", 180.0, Range::closed(0.0, 360.0)) * deg;
    h.exit_bank_rad = cr.number("exit_bank_deg", 0.0, Range::closed(0.0, 180.0)) * deg;
    h.natural_frequency_rad_s = cr.number("natural_frequency_rad_s", 0.1, Range{0.0, 10.0, false, true});
    h.damping = cr.number("damping", 0.7, Range::closed(0.0, 10.0));
    // Default: one scale height of the run's atmosphere (as the drag-tracking law assumes it).
    h.max_altitude_error_m =
        cr.number("max_altitude_error_m", default_scale_height(s), Range::non_negative());
    json alpha_norm = json::object();
    read_alpha(cr, s, alpha_default_rad, c, alpha_norm, 0);
    h.alpha_rad = c.alpha_rad;
    // Angle-of-attack modulation over [lo, hi] (bank 0/180°, no lateral lift).
    if (const auto v = cr.interval("alpha_bounds_deg", Range::closed(-90.0, 90.0))) {
        h.modulate_alpha = true;
        h.alpha_min_rad = (*v)[0] * deg;
        h.alpha_max_rad = (*v)[1] * deg;
    }
    static const json empty = json::object();
    json rn;
    c.reversal =
        read_reversal(Reader(cr.has("reversal") ? cr.raw("reversal") : empty, cr.field("reversal")), rn);
    h.reversal = c.reversal;
    json cn = altitude_hold_json(h);
    for (auto it = alpha_norm.begin(); it != alpha_norm.end(); ++it)
        cn[it.key()] = it.value();  // keeps "max_ld"
    return cn;
}

json read_drag_tracking(const Reader& cr, const SimulationSettings& s,
                        std::optional<double> alpha_default_rad, ControlSpec& c) {
    cr.allow_only({"type", "reference", "zeta", "omega_rad_s", "drag_threshold_mps2", "bank_rate_deg_s",
                   "exit_guidance", "exit_gain_per_deg", "scale_height_m", "reversal", "angle_of_attack_deg",
                   "angle_of_attack_resolved_deg"});
    json cn = {{"type", "drag_tracking"}};
    if (!cr.has("reference"))
        cr.fail("reference",
                "missing required key '" + cr.field("reference") +
                    "': a control to fly as the reference ({\"type\": \"nodes\", ...}) or a drag profile "
                    "{\"energy_j_kg\": [...], \"drag_mps2\": [...]}");
    const Reader rr = cr.object("reference");
    if (rr.has("job"))
        rr.fail("job", "'" + rr.field("job") +
                           "': a reference by optimize job id is resolved by agad when the job is "
                           "submitted; in-process, give the optimize result's control inline");
    guidance::DragTrackingSettings& t = c.tracking;
    t = {};
    bool have_reversal_default = false;
    c.reference_state.clear();
    if (rr.has("type")) {
        auto ref = std::make_shared<ControlSpec>();
        // The reference control's own keys plus an optional initial_state for its pass; read it
        // from a copy without that key so the control reader still rejects unknown keys.
        json ref_obj = cr.raw("reference");
        json state_norm = json::object();
        if (ref_obj.contains("initial_state")) {
            const Reader sr(ref_obj["initial_state"], rr.field("initial_state"));
            sr.allow_only({"altitude_m", "latitude_deg", "longitude_deg", "velocity_mps",
                           "flight_path_angle_deg", "heading_deg"});
            for (const char* k : {"altitude_m", "latitude_deg", "longitude_deg", "velocity_mps",
                                  "flight_path_angle_deg", "heading_deg"})
                if (sr.has(k)) {
                    const double v =
                        sr.number(k, std::string(k) == "altitude_m" || std::string(k) == "velocity_mps"
                                         ? Range::positive()
                                         : Range::closed(-360.0, 360.0));
                    c.reference_state.emplace_back(k, v);
                    state_norm[k] = v;
                }
            ref_obj.erase("initial_state");
        }
        json rn = read_control_object(Reader(ref_obj, rr.path()), s, alpha_default_rad, *ref);
        if (!state_norm.empty()) rn["initial_state"] = state_norm;
        if (ref->type == "drag_tracking")
            rr.fail("type",
                    "'" + rr.field("type") + "': a drag-tracking reference cannot itself be drag tracking");
        cn["reference"] = rn;
        c.reference_control = ref;
        c.alpha_rad = ref->alpha_rad;
        c.alpha_max_ld = ref->alpha_max_ld;
        c.nodes = ref->nodes;
        if (ref->type == "nodes") {
            t.reversal = ref->reversal;
            have_reversal_default = true;
        } else {
            t.reversal.mode = guidance::ReversalSettings::Mode::none;
            t.reversal.initial_sign = ref->bank_rad < 0.0 ? -1 : 1;
        }
    } else {
        rr.allow_only({"energy_j_kg", "drag_mps2", "theta_deg", "bank_deg"});
        if (!rr.has("drag_mps2"))
            rr.fail("drag_mps2",
                    "the reference has no drag profile: give '" + rr.field("drag_mps2") +
                        "' with 'energy_j_kg', or a reference control {\"type\": \"nodes\", ...}");
        const auto e = rr.numbers("energy_j_kg", 2);
        const auto d = rr.numbers("drag_mps2", 2, Range::non_negative());
        if (e.size() != d.size())
            rr.fail("drag_mps2", "'" + rr.field("drag_mps2") + "' needs one value per energy");
        // Ascending energy for the splines; D' and D'' by differentiating the profile (the seed
        // uses central differences on the reference, Section 5.3).
        std::vector<std::size_t> idx(e.size());
        for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
        std::sort(idx.begin(), idx.end(), [&](auto a, auto b) { return e[a] < e[b]; });
        auto ref = std::make_shared<guidance::DragReference>();
        for (auto i : idx) {
            if (!ref->energy_j_kg.empty() && !(e[i] > ref->energy_j_kg.back()))
                rr.fail("energy_j_kg", "'" + rr.field("energy_j_kg") + "' must not repeat values");
            ref->energy_j_kg.push_back(e[i]);
            ref->drag_mps2.push_back(d[i]);
        }
        const guidance::HermiteSpline sd(ref->energy_j_kg, ref->drag_mps2);
        for (double x : ref->energy_j_kg) ref->drag_rate_per_m.push_back(sd.derivative(x));
        const guidance::HermiteSpline sd1(ref->energy_j_kg, ref->drag_rate_per_m);
        for (double x : ref->energy_j_kg) ref->drag_second_per_m_j.push_back(sd1.derivative(x));
        ref->bank_rad.assign(ref->energy_j_kg.size(), 0.0);
        json rn = {{"energy_j_kg", e}, {"drag_mps2", d}};
        if (rr.has("bank_deg") || rr.has("theta_deg")) {
            const auto th = rr.numbers("theta_deg", 2, Range::closed(0.0, 360.0));
            const auto bk = rr.numbers("bank_deg", 2, Range::closed(0.0, 180.0));
            if (th.size() != bk.size())
                rr.fail("bank_deg", "'" + rr.field("bank_deg") + "' needs one value per theta_deg");
            for (std::size_t i = 0; i < th.size(); ++i) {
                if (i && !(th[i] > th[i - 1]))
                    rr.fail("theta_deg", "'" + rr.field("theta_deg") + "' must be strictly increasing");
                ref->theta_rad.push_back(th[i] * deg);
                ref->bank_by_theta_rad.push_back(bk[i] * deg);
            }
            rn["theta_deg"] = th;
            rn["bank_deg"] = bk;
        }
        c.drag_reference = ref;
        cn["reference"] = rn;
        c.nodes = {};
    }
    t.zeta = cr.number("zeta", 0.662, Range::closed(0.0, 10.0));
    t.omega_rad_s = cr.number("omega_rad_s", 0.126, Range::closed(0.0, 100.0));
    t.drag_threshold_mps2 = cr.number("drag_threshold_mps2", 0.6, Range::positive());
    t.bank_rate_rad_s = cr.number("bank_rate_deg_s", 20.0, Range::non_negative()) * deg;
    const std::string exit = cr.choice("exit_guidance", "lateral", {"lateral", "reference"});
    t.exit_lateral = exit == "lateral";
    const double gain = cr.number("exit_gain_per_deg", 1.0 / 3.0, Range::non_negative());
    t.exit_gain_per_rad = gain / deg;
    t.model.mu_m3_s2 = s.body.mu_m3_s2;
    t.model.rotation_rate_rad_s = s.body.rotation_rate_rad_s;
    t.model.scale_height_m = cr.number("scale_height_m", default_scale_height(s), Range::positive());
    if (cr.has("reversal") || !have_reversal_default) {
        static const json empty = json::object();
        json rv;
        t.reversal =
            read_reversal(Reader(cr.has("reversal") ? cr.raw("reversal") : empty, cr.field("reversal")), rv);
    }
    if (cr.has("angle_of_attack_deg")) {
        json an;
        read_alpha(cr, s, alpha_default_rad, c, an, 0);
        c.nodes.alpha_rad.clear();
        for (auto it = an.begin(); it != an.end(); ++it) cn[it.key()] = it.value();
    }
    cn["zeta"] = t.zeta;
    cn["omega_rad_s"] = t.omega_rad_s;
    cn["drag_threshold_mps2"] = t.drag_threshold_mps2;
    cn["bank_rate_deg_s"] = t.bank_rate_rad_s / deg;
    cn["exit_guidance"] = exit;
    cn["exit_gain_per_deg"] = gain;
    cn["scale_height_m"] = t.model.scale_height_m;
    cn["reversal"] = reversal_json(t.reversal);
    return cn;
}

}  // namespace

double default_scale_height(const SimulationSettings& s) {
    if (s.atmosphere) {
        const double r1 = s.atmosphere->density(40e3), r2 = s.atmosphere->density(50e3);
        if (r1 > 0.0 && r2 > 0.0 && r1 > r2) return 10e3 / std::log(r1 / r2);
    }
    return s.body.atmosphere.scale_height_m > 0.0 ? s.body.atmosphere.scale_height_m : 11.1e3;
}

guidance::ReversalSettings read_reversal(const Reader& r, json& norm) {
    r.allow_only({"mode", "threshold_deg", "target_inclination_deg", "initial_sign"});
    guidance::ReversalSettings s;
    const std::string mode = r.choice("mode", "inclination", {"none", "inclination", "plane"});
    s.mode = mode == "none" ? guidance::ReversalSettings::Mode::none
                            : (mode == "plane" ? guidance::ReversalSettings::Mode::plane
                                               : guidance::ReversalSettings::Mode::inclination);
    s.threshold_rad = r.number("threshold_deg", 3.0, Range{0.0, 180.0, false, true}) * deg;
    if (auto t = r.optional_number("target_inclination_deg", Range::closed(0.0, 180.0)))
        s.target_inclination_rad = *t * deg;
    const double sign = r.number("initial_sign", 1.0, Range::closed(-1.0, 1.0));
    if (sign != 1.0 && sign != -1.0)
        r.fail("initial_sign", "'" + r.field("initial_sign") + "' must be 1 or -1");
    s.initial_sign = static_cast<int>(sign);
    norm = reversal_json(s);
    return s;
}

json altitude_hold_json(const guidance::AltitudeHoldSettings& h) {
    json c = {{"type", "altitude_hold"},
              {"altitude_m", h.altitude_m},
              {"exit_theta_deg", h.exit_theta_rad / deg},
              {"exit_bank_deg", h.exit_bank_rad / deg},
              {"natural_frequency_rad_s", h.natural_frequency_rad_s},
              {"damping", h.damping},
              {"max_altitude_error_m", h.max_altitude_error_m},
              {"angle_of_attack_deg", h.alpha_rad / deg},
              {"reversal", reversal_json(h.reversal)}};
    if (h.modulate_alpha) c["alpha_bounds_deg"] = {h.alpha_min_rad / deg, h.alpha_max_rad / deg};
    return c;
}

json reversal_json(const guidance::ReversalSettings& s) {
    using M = guidance::ReversalSettings::Mode;
    json j = {{"mode", s.mode == M::none ? "none" : (s.mode == M::plane ? "plane" : "inclination")},
              {"threshold_deg", s.threshold_rad / deg},
              {"initial_sign", s.initial_sign}};
    if (s.target_inclination_rad) j["target_inclination_deg"] = *s.target_inclination_rad / deg;
    return j;
}

json read_control_object(const Reader& cr, const SimulationSettings& s,
                         std::optional<double> alpha_default_rad, ControlSpec& c) {
    c.type = cr.choice("type", "constant", {"constant", "nodes", "drag_tracking", "altitude_hold"});
    if (c.type == "nodes") return read_nodes(cr, s, alpha_default_rad, c);
    if (c.type == "altitude_hold") return read_altitude_hold(cr, s, alpha_default_rad, c);
    if (c.type == "drag_tracking") return read_drag_tracking(cr, s, alpha_default_rad, c);
    // angle_of_attack_resolved_deg is an output of "max_ld", echoed in the normalised spec and
    // recomputed when that spec is read again.
    cr.allow_only({"type", "bank_deg", "angle_of_attack_deg", "angle_of_attack_resolved_deg"});
    const double bank_deg = cr.number("bank_deg", 0.0, Range::closed(-360.0, 360.0));
    c.bank_rad = bank_deg * deg;
    json cn = {{"type", c.type}, {"bank_deg", bank_deg}};
    read_alpha(cr, s, alpha_default_rad, c, cn, 0);
    return cn;
}

void read_control(const Reader& r, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                  ControlSpec& c, json& norm, bool required) {
    if (!r.has("control")) {
        if (required)
            r.fail("control",
                   "missing required key 'spec.control' (e.g. {\"type\": \"constant\", \"bank_deg\": 0})");
        return;
    }
    norm["control"] = read_control_object(r.object("control"), s, alpha_default_rad, c);
}

std::shared_ptr<const guidance::DragReference> resolve_drag_reference(const ControlSpec& c,
                                                                      const SimulationSettings& s) {
    if (c.type != "drag_tracking") return nullptr;
    if (c.drag_reference) return c.drag_reference;
    auto ref_controller = make_controller(*c.reference_control, s);
    SimulationSettings rs = s;
    rs.record_trajectory = false;
    if (!c.reference_state.empty()) {
        const double w = s.body.rotation_rate_rad_s, R = s.body.radius_m;
        FlightParameters fp = flight_parameters(s.initial_state, 0.0, w, R);
        for (const auto& [k, v] : c.reference_state) {
            if (k == "altitude_m")
                fp.altitude_m = v;
            else if (k == "latitude_deg")
                fp.latitude_rad = v * deg;
            else if (k == "longitude_deg")
                fp.longitude_rad = v * deg;
            else if (k == "velocity_mps")
                fp.speed_mps = v;
            else if (k == "flight_path_angle_deg")
                fp.flight_path_angle_rad = v * deg;
            else if (k == "heading_deg")
                fp.heading_rad = v * deg;
        }
        fp.radius_m = R + fp.altitude_m;
        rs.initial_state = inertial_state(fp, 0.0, w, R);
    }
    auto ref = std::make_shared<guidance::DragReference>(
        guidance::record_drag_reference(rs, *ref_controller, c.tracking));
    if (ref->energy_j_kg.size() < 2)
        throw std::runtime_error("the reference pass gave no drag profile (it never met the atmosphere)");
    return ref;
}

std::unique_ptr<Controller> make_controller(const ControlSpec& c, const SimulationSettings& s) {
    if (c.type == "nodes") return std::make_unique<guidance::NodeController>(c.nodes, c.reversal);
    if (c.type == "altitude_hold")
        return std::make_unique<guidance::AltitudeHoldController>(
            c.hold, s.body.mu_m3_s2, s.body.rotation_rate_rad_s, s.vehicle.aerodynamics);
    if (c.type == "drag_tracking") {
        guidance::HermiteSpline alpha;
        if (!c.nodes.alpha_rad.empty()) alpha = guidance::HermiteSpline(c.nodes.theta_rad, c.nodes.alpha_rad);
        return std::make_unique<guidance::DragTrackingController>(
            resolve_drag_reference(c, s), c.tracking, c.alpha_rad, s.integrator.guidance_interval_s, alpha);
    }
    return std::make_unique<ConstantController>(ControlCommand{c.bank_rad, c.alpha_rad, 0.0});
}

}  // namespace aga::api
