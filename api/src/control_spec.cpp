#include "aga/api/control_spec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <variant>

#include "aga/api/context.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"

namespace aga::api {

namespace {
constexpr double deg = constants::deg;

// A law's angle of attack as read: one value, and per node when the law has nodes.
struct AngleOfAttack {
    double rad = 0.0;
    std::vector<double> per_node_rad;  // empty: `rad` throughout
};

// angle_of_attack_deg: a number, "max_ld", or (when `per_node` > 0) one value per node. An angle
// that only the built model gives (a waverider's maximum L/D, refined on the panel method) is
// NaN until the run completes the control with the models (complete_control).
AngleOfAttack read_alpha(const Reader& cr, const SimulationSettings& s,
                         std::optional<double> alpha_default_rad, json& cn, std::size_t per_node) {
    AngleOfAttack a;
    if (cr.has("angle_of_attack_deg") && cr.raw("angle_of_attack_deg").is_string()) {
        if (cr.string("angle_of_attack_deg") != "max_ld")
            cr.fail("angle_of_attack_deg",
                    "'" + cr.field("angle_of_attack_deg") + "' must be a number or \"max_ld\"");
        const std::optional<double> max_ld = settings_alpha_at_max_lift_to_drag_rad(s.vehicle.aerodynamics);
        const bool when_built = !max_ld && knows_max_lift_to_drag(s.vehicle.aerodynamics);
        if (!max_ld && !when_built)
            cr.fail("angle_of_attack_deg",
                    "\"max_ld\" needs an aerodynamic model that knows its maximum L/D (table or waverider)");
        a.rad = when_built ? std::numeric_limits<double>::quiet_NaN() : *max_ld;
        cn["angle_of_attack_deg"] = "max_ld";
        if (!when_built) cn["angle_of_attack_resolved_deg"] = a.rad / deg;
    } else if (!cr.has("angle_of_attack_deg") && alpha_default_rad && std::isnan(*alpha_default_rad)) {
        // The default is the model's maximum L/D, not known before it is built. The key stays
        // absent in the normalised spec; the run, with the model built, completes it as the
        // branch below reads a default, through degrees (resolve_default_alpha: "max_ld" gives
        // the angle without that round trip, an ulp apart).
        a.rad = *alpha_default_rad;
    } else if (per_node > 0 && cr.has("angle_of_attack_deg") && cr.raw("angle_of_attack_deg").is_array()) {
        const auto v = cr.numbers("angle_of_attack_deg", 0, Range::closed(-90.0, 90.0));
        if (v.size() != per_node)
            cr.fail("angle_of_attack_deg", "'" + cr.field("angle_of_attack_deg") +
                                               "' needs one value per node (" + std::to_string(per_node) +
                                               ")");
        for (double x : v) a.per_node_rad.push_back(x * deg);
        a.rad = a.per_node_rad.front();
        cn["angle_of_attack_deg"] = v;
    } else {
        const double dflt = alpha_default_rad ? *alpha_default_rad / deg : 0.0;
        const double alpha_deg = cr.number("angle_of_attack_deg", dflt, Range::closed(-90.0, 90.0));
        a.rad = alpha_deg * deg;
        cn["angle_of_attack_deg"] = alpha_deg;
    }
    return a;
}

// The `reversal` object of a law (all defaults when absent).
guidance::ReversalSettings read_law_reversal(const Reader& cr, json& rn) {
    static const json empty = json::object();
    return read_reversal(cr.reader(cr.has("reversal") ? cr.raw("reversal") : empty, cr.field("reversal")),
                         rn);
}

json read_constant(const Reader& cr, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                   guidance::ControlSettings& c) {
    // angle_of_attack_resolved_deg is an output of "max_ld", echoed in the normalised spec and
    // recomputed when that spec is read again.
    cr.allow_only({"type", "bank_deg", "angle_of_attack_deg", "angle_of_attack_resolved_deg"});
    guidance::ConstantBankSettings b;
    const double bank_deg = cr.number("bank_deg", 0.0, Range::closed(-360.0, 360.0));
    b.bank_rad = bank_deg * deg;
    json cn = {{"type", "constant"}, {"bank_deg", bank_deg}};
    b.alpha_rad = read_alpha(cr, s, alpha_default_rad, cn, 0).rad;
    c = b;
    return cn;
}

json read_nodes(const Reader& cr, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                guidance::ControlSettings& c) {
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
    guidance::NodeLawSettings n;
    for (double t : theta) n.profile.theta_rad.push_back(t * deg);
    for (double b : bank) n.profile.bank_rad.push_back(b * deg);
    AngleOfAttack a = read_alpha(cr, s, alpha_default_rad, cn, bank.size());
    n.profile.alpha_rad = std::move(a.per_node_rad);
    n.profile.alpha_constant_rad = a.rad;
    json rn;
    n.reversal = read_law_reversal(cr, rn);
    cn["reversal"] = rn;
    c = std::move(n);
    return cn;
}

json read_altitude_hold(const Reader& cr, const SimulationSettings& s,
                        std::optional<double> alpha_default_rad, guidance::ControlSettings& c) {
    cr.allow_only({"type", "altitude_m", "exit_theta_deg", "exit_bank_deg", "natural_frequency_rad_s",
                   "damping", "max_altitude_error_m", "alpha_bounds_deg", "angle_of_attack_deg",
                   "angle_of_attack_resolved_deg", "reversal"});
    guidance::AltitudeHoldSettings h;
    h.altitude_m = cr.number("altitude_m", Range::positive());
    h.exit_theta_rad = cr.number("exit_theta_deg", 180.0, Range::closed(0.0, 360.0)) * deg;
    h.exit_bank_rad = cr.number("exit_bank_deg", 0.0, Range::closed(0.0, 180.0)) * deg;
    h.natural_frequency_rad_s = cr.number("natural_frequency_rad_s", 0.1, Range{0.0, 10.0, false, true});
    h.damping = cr.number("damping", 0.7, Range::closed(0.0, 10.0));
    // Default: one scale height of the run's atmosphere (as the drag-tracking law assumes it).
    h.max_altitude_error_m =
        cr.number("max_altitude_error_m", default_scale_height(s), Range::non_negative());
    json alpha_norm = json::object();
    h.alpha_rad = read_alpha(cr, s, alpha_default_rad, alpha_norm, 0).rad;
    // Angle-of-attack modulation over [lo, hi] (bank 0/180°, no lateral lift).
    if (const auto v = cr.interval("alpha_bounds_deg", Range::closed(-90.0, 90.0))) {
        h.modulate_alpha = true;
        h.alpha_min_rad = (*v)[0] * deg;
        h.alpha_max_rad = (*v)[1] * deg;
    }
    json rn;
    h.reversal = read_law_reversal(cr, rn);
    json cn = altitude_hold_json(h);
    for (auto it = alpha_norm.begin(); it != alpha_norm.end(); ++it)
        cn[it.key()] = it.value();  // keeps "max_ld"
    // Absent while the model's maximum L/D is not known (read_alpha): no stand-in angle.
    if (!alpha_norm.contains("angle_of_attack_deg")) cn.erase("angle_of_attack_deg");
    c = h;
    return cn;
}

// reference.initial_state of a drag-tracking reference control, into `o`; returns its normalised form.
json read_reference_state(const Reader& sr, guidance::ReferenceStateOverrides& o) {
    sr.allow_only({"altitude_m", "latitude_deg", "longitude_deg", "velocity_mps", "flight_path_angle_deg",
                   "heading_deg"});
    json state_norm = json::object();
    const struct {
        const char* key;
        std::optional<double> guidance::ReferenceStateOverrides::*field;
        bool positive;  // else an angle in degrees
    } keys[] = {{"altitude_m", &guidance::ReferenceStateOverrides::altitude_m, true},
                {"latitude_deg", &guidance::ReferenceStateOverrides::latitude_rad, false},
                {"longitude_deg", &guidance::ReferenceStateOverrides::longitude_rad, false},
                {"velocity_mps", &guidance::ReferenceStateOverrides::speed_mps, true},
                {"flight_path_angle_deg", &guidance::ReferenceStateOverrides::flight_path_angle_rad, false},
                {"heading_deg", &guidance::ReferenceStateOverrides::heading_rad, false}};
    for (const auto& k : keys)
        if (sr.has(k.key)) {
            const double v = sr.number(k.key, k.positive ? Range::positive() : Range::closed(-360.0, 360.0));
            o.*k.field = k.positive ? v : v * deg;
            state_norm[k.key] = v;
        }
    return state_norm;
}

// A reference control for drag tracking (any law but drag tracking), into `t`; its normalised form.
json read_reference_control(const Reader& cr, const Reader& rr, const SimulationSettings& s,
                            std::optional<double> alpha_default_rad, guidance::DragTrackingLawSettings& t,
                            bool& have_reversal_default) {
    // The reference control's own keys plus an optional initial_state for its pass; read it
    // from a copy without that key so the control reader still rejects unknown keys.
    json ref_obj = cr.raw("reference");
    json state_norm = json::object();
    if (ref_obj.contains("initial_state")) {
        state_norm = read_reference_state(rr.reader(ref_obj["initial_state"], rr.field("initial_state")),
                                          t.reference_state);
        ref_obj.erase("initial_state");
    }
    guidance::ControlSettings ref;
    json rn = read_control_object(rr.reader(ref_obj, rr.path()), s, alpha_default_rad, ref);
    if (!state_norm.empty()) rn["initial_state"] = state_norm;
    if (guidance::drag_tracking(ref))
        rr.fail("type",
                "'" + rr.field("type") + "': a drag-tracking reference cannot itself be drag tracking");
    if (std::holds_alternative<guidance::PredictorCorrectorSettings>(ref))
        rr.fail("type", "'" + rr.field("type") +
                            "': a drag-tracking reference must be an open-loop or feedback law, not the "
                            "predictor-corrector");
    // The tracker's angle of attack and reversal default to the reference's.
    std::visit(
        [&](const auto& law) {
            using Law = std::decay_t<decltype(law)>;
            if constexpr (std::is_same_v<Law, guidance::DragTrackingLawSettings> ||
                          std::is_same_v<Law, guidance::PredictorCorrectorSettings>) {
                // rejected above
            } else {
                t.reference_control = law;
                t.tracking.reversal.mode = guidance::ReversalSettings::Mode::none;
                t.tracking.reversal.initial_sign = 1;
                if constexpr (std::is_same_v<Law, guidance::ConstantBankSettings>) {
                    t.alpha_rad = law.alpha_rad;
                    t.tracking.reversal.initial_sign = law.bank_rad < 0.0 ? -1 : 1;
                } else if constexpr (std::is_same_v<Law, guidance::AltitudeHoldSettings>) {
                    t.alpha_rad = law.alpha_rad;
                } else {
                    t.alpha_rad = law.profile.alpha_constant_rad;
                    t.alpha_theta_rad = law.profile.theta_rad;
                    t.alpha_by_theta_rad = law.profile.alpha_rad;
                    t.tracking.reversal = law.reversal;
                    have_reversal_default = true;
                }
            }
        },
        ref);
    return rn;
}

// An inline reference drag profile {"energy_j_kg", "drag_mps2", "theta_deg", "bank_deg"}; its
// normalised form.
json read_reference_profile(const Reader& rr, guidance::DragTrackingLawSettings& t) {
    rr.allow_only({"energy_j_kg", "drag_mps2", "theta_deg", "bank_deg"});
    if (!rr.has("drag_mps2"))
        rr.fail("drag_mps2", "the reference has no drag profile: give '" + rr.field("drag_mps2") +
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
    t.drag_reference = ref;
    return rn;
}

json read_drag_tracking(const Reader& cr, const SimulationSettings& s,
                        std::optional<double> alpha_default_rad, guidance::ControlSettings& c) {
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
    guidance::DragTrackingLawSettings d;
    guidance::DragTrackingSettings& t = d.tracking;
    bool have_reversal_default = false;
    cn["reference"] = rr.has("type")
                          ? read_reference_control(cr, rr, s, alpha_default_rad, d, have_reversal_default)
                          : read_reference_profile(rr, d);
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
        json rv;
        t.reversal = read_law_reversal(cr, rv);
    }
    if (cr.has("angle_of_attack_deg")) {
        json an;
        d.alpha_rad = read_alpha(cr, s, alpha_default_rad, an, 0).rad;
        d.alpha_theta_rad.clear();
        d.alpha_by_theta_rad.clear();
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
    c = std::move(d);
    return cn;
}

// A predictor-corrector target out of reach from the entry: the least lift down bends more than
// the target, or the most lift down leaves on a hyperbola bending less (predicted with the onboard
// model, so with the built models: checked when the run completes the control, before the pass
// is flown). `field` is the target's dotted path.
void check_target_reachable(const guidance::PredictorCorrectorSettings& p, const SimulationSettings& s,
                            const PassModels& models, const std::string& field) {
    const guidance::PredictorCorrectorController law(p, s, models);
    const guidance::Prediction lo = law.predict(0.0, s.initial_state, p.bank_min_rad);
    const guidance::Prediction hi = law.predict(0.0, s.initial_state, p.bank_max_rad);
    auto text = [](double rad) {
        char b[32];
        std::snprintf(b, sizeof b, "%.3f", rad / deg);
        return std::string(b);
    };
    if (!lo.ok)
        throw ValidationError(field, "'" + field + "' is out of reach: with the least lift down (bank " +
                                         text(p.bank_min_rad) +
                                         " deg) the pass does not leave the atmosphere (" +
                                         exit_reason_name(lo.exit_reason) + ")");
    if (lo.bending_rad > p.target_bending_rad || (hi.ok && hi.bending_rad < p.target_bending_rad))
        throw ValidationError(
            field, "'" + field + "' = " + text(p.target_bending_rad) +
                       " deg is out of reach: the bank range gives " + text(lo.bending_rad) + " to " +
                       (hi.ok ? text(hi.bending_rad) + " deg" : "a pass that does not leave"));
}

// The predictor-corrector law (aga/guidance/predictor_corrector.hpp). Its onboard model is the
// spec's atmosphere and coefficient scales as read here (a Monte Carlo sample's dispersed truth
// then differs from it), each optionally scaled under `onboard`.
json read_predictor_corrector(const Reader& cr, const SimulationSettings& s,
                              std::optional<double> alpha_default_rad, guidance::ControlSettings& c) {
    cr.allow_only({"type",
                   "target_bending_deg",
                   "target_inclination_deg",
                   "cycle_s",
                   "max_cycle_s",
                   "settled_bank_deg",
                   "initial_bank_deg",
                   "bank_limits_deg",
                   "secant_step_deg",
                   "max_step_deg",
                   "max_iterations",
                   "bending_tolerance_deg",
                   "inclination_deadband_deg",
                   "first_reversal_margin_deg",
                   "initial_sign",
                   "bank_rate_deg_s",
                   "density_filter_gain",
                   "density_drag_threshold_mps2",
                   "max_g_load",
                   "max_heat_flux_w_cm2",
                   "max_heat_load_j_cm2",
                   "limit_margin",
                   "onboard",
                   "angle_of_attack_deg",
                   "angle_of_attack_resolved_deg"});
    guidance::PredictorCorrectorSettings p;
    const double target = cr.number("target_bending_deg", Range{0.0, 180.0, false, false});
    p.target_bending_rad = target * deg;
    json cn = {{"type", "predictor_corrector"}, {"target_bending_deg", target}};
    if (auto i = cr.optional_number("target_inclination_deg", Range::closed(0.0, 180.0))) {
        p.target_inclination_rad = *i * deg;
        cn["target_inclination_deg"] = *i;
    }
    p.cycle_s = cr.number("cycle_s", 2.0, Range{0.0, 600.0, false, true});
    if (p.cycle_s < s.integrator.guidance_interval_s)
        cr.fail("cycle_s", "'" + cr.field("cycle_s") + "' must be at least the guidance interval (" +
                               std::to_string(s.integrator.guidance_interval_s) + " s)");
    p.max_cycle_s = cr.number("max_cycle_s", std::max(8.0, p.cycle_s), Range{0.0, 600.0, false, true});
    if (p.max_cycle_s < p.cycle_s)
        cr.fail("max_cycle_s", "'" + cr.field("max_cycle_s") + "' must be at least cycle_s (" +
                                   std::to_string(p.cycle_s) + " s)");
    p.settled_bank_rad = cr.number("settled_bank_deg", 0.5, Range::closed(0.0, 180.0)) * deg;
    p.initial_bank_rad = cr.number("initial_bank_deg", 110.0, Range::closed(0.0, 180.0)) * deg;
    std::array<double, 2> limits = {0.0, 180.0};
    if (const auto v = cr.interval("bank_limits_deg", Range::closed(0.0, 180.0))) limits = *v;
    p.bank_min_rad = limits[0] * deg;
    p.bank_max_rad = limits[1] * deg;
    p.secant_perturbation_rad = cr.number("secant_step_deg", 2.0, Range{0.0, 90.0, false, true}) * deg;
    p.max_step_rad = cr.number("max_step_deg", 30.0, Range{0.0, 180.0, false, true}) * deg;
    p.max_iterations = static_cast<int>(cr.whole("max_iterations", 3, Range::closed(1, 20)));
    p.bending_tolerance_rad = cr.number("bending_tolerance_deg", 0.002, Range{0.0, 10.0, false, true}) * deg;
    p.inclination_deadband_rad = cr.number("inclination_deadband_deg", 0.03, Range::closed(0.0, 10.0)) * deg;
    p.first_reversal_margin_rad =
        cr.number("first_reversal_margin_deg", 0.25, Range::closed(0.0, 10.0)) * deg;
    const double sign = cr.number("initial_sign", 1.0, Range::closed(-1.0, 1.0));
    if (sign != 1.0 && sign != -1.0)
        cr.fail("initial_sign", "'" + cr.field("initial_sign") + "' must be 1 or -1");
    p.initial_sign = static_cast<int>(sign);
    if (auto rate = cr.optional_number("bank_rate_deg_s", Range{0.0, 1e4, false, true})) {
        // Normalised only when given: a control without it flies as before, reversals at once.
        p.bank_rate_rad_s = *rate * deg;
        cn["bank_rate_deg_s"] = *rate;
    }
    p.density_filter_gain = cr.number("density_filter_gain", 0.1, Range::closed(0.0, 1.0));
    p.density_drag_threshold_mps2 = cr.number("density_drag_threshold_mps2", 0.5, Range::positive());
    p.max_g_load = cr.number("max_g_load", 0.0, Range::non_negative());
    const double q_max = cr.number("max_heat_flux_w_cm2", 0.0, Range::non_negative());
    p.max_heat_flux_w_m2 = q_max * 1e4;
    if (auto load = cr.optional_number("max_heat_load_j_cm2", Range::positive())) {
        // Normalised only when given: a control without it normalises and flies as before.
        p.max_heat_load_j_m2 = *load * 1e4;
        cn["max_heat_load_j_cm2"] = *load;
    }
    if (auto margin = cr.optional_number("limit_margin", Range{0.0, 0.5, true, true})) {
        // Normalised only when given: a control without it rides its limits as before.
        p.limit_margin = *margin;
        cn["limit_margin"] = *margin;
    }
    json an = json::object();
    p.alpha_rad = read_alpha(cr, s, alpha_default_rad, an, 0).rad;
    double density_scale = 1.0;
    p.onboard.cl_scale = s.vehicle.cl_scale;
    p.onboard.cd_scale = s.vehicle.cd_scale;
    // The prediction's own integrator: its error need only be well below the guidance's miss
    // (docs/guidance.md: RKF4(5) at 1e-6 with loads sampled every second predicts the bending and
    // the inclination within 1e-5 deg and the peak heat flux within 1e-4 of the run's RKF7(8) at
    // 1e-10), so the defaults are those, whatever the run's own integrator.
    std::string method = "rkf45";
    double tolerance = 1e-6, sample_interval_s = 1.0;
    json on = json::object();
    if (auto o = cr.optional_object("onboard")) {
        o->allow_only({"density_scale", "cl_scale", "cd_scale", "tolerance", "method", "sample_interval_s"});
        density_scale = o->number("density_scale", 1.0, Range{0.0, 100.0, false, true});
        p.onboard.cl_scale = o->number("cl_scale", s.vehicle.cl_scale, Range{0.0, 100.0, false, true});
        p.onboard.cd_scale = o->number("cd_scale", s.vehicle.cd_scale, Range{0.0, 100.0, false, true});
        tolerance = o->number("tolerance", tolerance, Range{0.0, 1e-3, false, true});
        method = o->choice("method", method, {"rkf45", "rkf56", "rkf78", "rk87dp"});
        sample_interval_s = o->number("sample_interval_s", sample_interval_s, Range{0.0, 60.0, false, true});
    }
    p.onboard.tolerance = StepTolerance{tolerance, tolerance};
    p.onboard.method = *integrator_method_from_name(method);
    p.onboard.sample_interval_s = sample_interval_s;
    on["method"] = method;
    on["tolerance"] = tolerance;
    on["sample_interval_s"] = sample_interval_s;
    on["density_scale"] = density_scale;
    on["cl_scale"] = *p.onboard.cl_scale;
    on["cd_scale"] = *p.onboard.cd_scale;
    p.onboard.density_scale = density_scale;
    if (!(p.bank_max_rad > p.bank_min_rad))
        cr.fail("bank_limits_deg", "'" + cr.field("bank_limits_deg") + "' must not be empty");
    cn["cycle_s"] = p.cycle_s;
    cn["max_cycle_s"] = p.max_cycle_s;
    cn["settled_bank_deg"] = p.settled_bank_rad / deg;
    cn["initial_bank_deg"] = p.initial_bank_rad / deg;
    cn["bank_limits_deg"] = {limits[0], limits[1]};
    cn["secant_step_deg"] = p.secant_perturbation_rad / deg;
    cn["max_step_deg"] = p.max_step_rad / deg;
    cn["max_iterations"] = p.max_iterations;
    cn["bending_tolerance_deg"] = p.bending_tolerance_rad / deg;
    cn["inclination_deadband_deg"] = p.inclination_deadband_rad / deg;
    cn["first_reversal_margin_deg"] = p.first_reversal_margin_rad / deg;
    cn["initial_sign"] = p.initial_sign;
    cn["density_filter_gain"] = p.density_filter_gain;
    cn["density_drag_threshold_mps2"] = p.density_drag_threshold_mps2;
    cn["max_g_load"] = p.max_g_load;
    cn["max_heat_flux_w_cm2"] = q_max;
    cn["onboard"] = on;
    for (auto it = an.begin(); it != an.end(); ++it) cn[it.key()] = it.value();
    if (!an.contains("angle_of_attack_deg")) cn.erase("angle_of_attack_deg");
    c = std::move(p);
    return cn;
}

// The laws by their spec name, in the order the `type` error message lists them.
using LawReader = json (*)(const Reader&, const SimulationSettings&, std::optional<double>,
                           guidance::ControlSettings&);
struct LawEntry {
    const char* name;
    LawReader read;
};
constexpr LawEntry laws[] = {{"constant", read_constant},
                             {"nodes", read_nodes},
                             {"drag_tracking", read_drag_tracking},
                             {"altitude_hold", read_altitude_hold},
                             {"predictor_corrector", read_predictor_corrector}};

}  // namespace

double default_scale_height(const SimulationSettings& s) {
    // The density from the atmosphere's settings (a closed form or a table look-up, nothing cached).
    AtmospherePtr atmosphere;
    try {
        atmosphere = make_atmosphere(s.atmosphere);
    } catch (const std::invalid_argument&) {
        // Settings no atmosphere is made of (the reader has refused them already): the body's value.
    }
    if (atmosphere) {
        const double r1 = atmosphere->density(40e3), r2 = atmosphere->density(50e3);
        if (r1 > 0.0 && r2 > 0.0 && r1 > r2) return 10e3 / std::log(r1 / r2);
    }
    return s.body.atmosphere.scale_height_m > 0.0 ? s.body.atmosphere.scale_height_m : 11.1e3;
}

namespace {

bool unresolved(double alpha_rad) { return std::isnan(alpha_rad); }

struct NeedsModels {
    bool operator()(const guidance::ConstantBankSettings& c) const { return unresolved(c.alpha_rad); }
    bool operator()(const guidance::NodeLawSettings& c) const {
        return unresolved(c.profile.alpha_constant_rad);
    }
    bool operator()(const guidance::AltitudeHoldSettings& c) const { return unresolved(c.alpha_rad); }
    bool operator()(const guidance::DragTrackingLawSettings& c) const {
        return unresolved(c.alpha_rad) || (c.reference_control && std::visit(*this, *c.reference_control));
    }
    bool operator()(const guidance::PredictorCorrectorSettings&) const { return true; }
};

}  // namespace

bool control_needs_models(const ControlSpec& c) { return std::visit(NeedsModels{}, c); }

namespace {

// Completes a control read before its models were built (control_needs_models) with what the
// built models give, on the settings and their normalised form `cn` (the law's object), as
// read_control reads the same object with the models: an angle of attack left NaN becomes the
// model's maximum-L/D angle `max_ld()`, and a predictor-corrector's target is checked against
// its predictions.
struct Completion {
    const SimulationSettings& s;
    const PassModels& models;
    const std::function<double()>& max_ld;

    // One angle as read_alpha gives it with the model built: "max_ld" given, the model's angle
    // (its degrees echoed as angle_of_attack_resolved_deg); the key absent (the model's default),
    // the default read as a number, through degrees.
    double angle(double alpha_rad, json& cn) const {
        if (!std::isnan(alpha_rad)) return alpha_rad;
        const double m = max_ld();
        if (cn.contains("angle_of_attack_deg")) {  // "max_ld": the reader leaves no other NaN
            cn["angle_of_attack_resolved_deg"] = m / deg;
            return m;
        }
        const double alpha_deg = m / deg;
        cn["angle_of_attack_deg"] = alpha_deg;
        return alpha_deg * deg;
    }

    void operator()(guidance::ConstantBankSettings& c, json& cn) const {
        c.alpha_rad = angle(c.alpha_rad, cn);
    }
    void operator()(guidance::NodeLawSettings& c, json& cn) const {
        c.profile.alpha_constant_rad = angle(c.profile.alpha_constant_rad, cn);
    }
    void operator()(guidance::AltitudeHoldSettings& c, json& cn) const {
        c.alpha_rad = angle(c.alpha_rad, cn);
    }
    void operator()(guidance::DragTrackingLawSettings& c, json& cn) const {
        double reference_alpha = c.alpha_rad;
        if (c.reference_control)
            std::visit(
                [&](auto& law) {
                    (*this)(law, cn["reference"]);
                    if constexpr (std::is_same_v<std::decay_t<decltype(law)>, guidance::NodeLawSettings>)
                        reference_alpha = law.profile.alpha_constant_rad;
                    else
                        reference_alpha = law.alpha_rad;
                },
                *c.reference_control);
        // The tracker's own angle when the control gives one, else the reference's
        // (read_reference_control).
        c.alpha_rad = cn.contains("angle_of_attack_deg")
                          ? angle(c.alpha_rad, cn)
                          : (std::isnan(c.alpha_rad) ? reference_alpha : c.alpha_rad);
    }
    void operator()(guidance::PredictorCorrectorSettings& c, json& cn) const {
        c.alpha_rad = angle(c.alpha_rad, cn);
        check_target_reachable(c, s, models, "spec.control.target_bending_deg");
    }
};

}  // namespace

SimulateSpec complete_control(const SimulateSpec& spec, const PassModels& models, const ValidationContext&) {
    if (spec.control_source.is_null() || !control_needs_models(spec.control)) return spec;
    SimulateSpec s = spec;
    // The default angle of attack the reader left to the model, or a "max_ld" it could not resolve.
    std::optional<double> max_ld;
    const std::function<double()> model_max_ld = [&] {
        if (!max_ld) max_ld = models.aerodynamics->alpha_at_max_lift_to_drag_rad();
        // The reader leaves an angle open only for a model that knows its maximum L/D.
        if (!max_ld) throw std::logic_error("complete_control: the model has no maximum-L/D angle");
        return *max_ld;
    };
    const Completion complete{s.settings, models, model_max_ld};
    std::visit([&](auto& law) { complete(law, s.normalized["control"]); }, s.control);
    return s;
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
    std::vector<std::string> names;
    for (const auto& law : laws) names.emplace_back(law.name);
    const std::string type = cr.choice("type", "constant", names);
    for (const auto& law : laws)
        if (law.name == type) return law.read(cr, s, alpha_default_rad, c);
    return {};  // cr.choice allows only the names above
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

}  // namespace aga::api
