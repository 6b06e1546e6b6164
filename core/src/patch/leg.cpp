#include "aga/patch/leg.hpp"

#include <cmath>
#include <string>

#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"

namespace aga::patch {

namespace {
constexpr double deg = constants::deg;
}

LegTargeting::LegTargeting(const LegBody& body, Approach approach, const TargetingSettings& targeting)
    : body_(body), approach_(std::move(approach)), tg_(targeting) {
    const BodyConstants& b = body_.constants;
    retarget_ = tg_.any() || !approach_.given_entry;
    interface_alt_ = tg_.interface_altitude_m ? *tg_.interface_altitude_m : NAN;
    if (approach_.given_entry && std::isnan(interface_alt_))
        interface_alt_ =
            flight_parameters(*approach_.given_entry, 0.0, b.rotation_rate_rad_s, b.radius_m).altitude_m;
    ri_ = b.radius_m + interface_alt_;
    const double soi = body_.sphere_of_influence_m;
    if (ri_ >= soi)
        throw LegError("spec.targeting.interface_altitude_m",
                       "the interface altitude " + std::to_string(interface_alt_) +
                           " m is above the sphere of influence of " + b.name + " (" +
                           std::to_string(soi - b.radius_m) + " m altitude)");
    if (tg_.v_inf_mps) approach_.v_inf_mps = approach_.v_inf_mps.normalized() * *tg_.v_inf_mps;
    if (tg_.b_plane_angle_deg) approach_.b_plane_angle_rad = *tg_.b_plane_angle_deg * deg;
    if (approach_.given_entry && !retarget_) {
        // The closest approach of the given entry's conic.
        const LegEntry en = entry();
        const double tp = hyperbolic_time_from_periapsis(
            b.mu_m3_s2, en.bplane.v_inf, en.bplane.periapsis_radius_m,
            std::max(en.j2000.head<3>().norm(), en.bplane.periapsis_radius_m), true);
        approach_.closest_approach_tdb_s = en.epoch_tdb_s - tp;
    }
}

LegEntry LegTargeting::entry(std::optional<double> fpa_override, const std::string& override_field) const {
    const BodyConstants& b = body_.constants;
    const double mu = b.mu_m3_s2;
    const Approach& ap = approach_;
    LegEntry en;
    if (ap.given_entry && !retarget_ && !fpa_override) {
        en.epoch_tdb_s = ap.epoch_tdb_s;
        en.j2000 = rotate_state(body_.equator_from_j2000(ap.epoch_tdb_s).transpose(), *ap.given_entry);
        en.bplane = *b_plane_from_state(en.j2000, mu, body_.pole_j2000);
        return en;
    }
    EntryTarget t;
    t.interface_radius_m = ri_;
    t.rotation_rate_rad_s = b.rotation_rate_rad_s;
    std::string field = "spec.targeting";
    if (fpa_override) {
        t.mode = EntryTarget::Mode::flight_path_angle_rotating;
        t.value = *fpa_override;
        field = override_field;
    } else if (tg_.periapsis_altitude_m) {
        t.mode = EntryTarget::Mode::periapsis_altitude;
        t.value = b.radius_m + *tg_.periapsis_altitude_m;
        field += ".periapsis_altitude_m";
    } else if (tg_.flight_path_angle_deg) {
        t.mode = tg_.inertial_flight_path_angle ? EntryTarget::Mode::flight_path_angle_inertial
                                                : EntryTarget::Mode::flight_path_angle_rotating;
        t.value = *tg_.flight_path_angle_deg * deg;
        field += ".flight_path_angle_deg";
    } else if (std::isfinite(ap.b_m)) {  // keep |B| of the arrival
        t.mode = EntryTarget::Mode::periapsis_altitude;
        t.value = periapsis_for_impact_parameter(ap.b_m, ap.v_inf_mps.norm(), mu);
        if (t.value > ri_)
            throw LegError(field,
                           "the arrival's periapsis altitude " + std::to_string(t.value - b.radius_m) +
                               " m is above the interface altitude " + std::to_string(interface_alt_) +
                               " m: set spec.targeting.periapsis_altitude_m or flight_path_angle_deg to "
                               "enter the atmosphere");
    } else {
        throw LegError("spec.targeting",
                       "this arrival defines no B-plane offset: give "
                       "spec.targeting.periapsis_altitude_m or flight_path_angle_deg");
    }
    if (t.mode == EntryTarget::Mode::periapsis_altitude && t.value <= b.radius_m)
        throw LegError(field, "the periapsis is below the surface of " + b.name);
    EntryResult er;
    try {
        er = target_entry(ap.v_inf_mps, ap.b_plane_angle_rad, mu, body_.pole_j2000, t);
    } catch (const std::invalid_argument& ex) {
        throw LegError(field, std::string("targeting: ") + ex.what());
    }
    en.bplane = er.b_plane;
    en.flight_path_angle_inertial_rad = er.flight_path_angle_inertial_rad;
    en.j2000 = er.entry_state;
    en.epoch_tdb_s = ap.closest_approach_tdb_s - er.time_to_periapsis_s;
    return en;
}

namespace {
bool flown_as_given(const LegEntry& entry) { return std::isnan(entry.flight_path_angle_inertial_rad); }

// The speed of a planetocentric state set to v_inf at infinity, two-body from r: v^2 = v_inf^2 + 2 mu / r.
void set_energy(State& rel, double v_inf, double mu) {
    const double speed = std::sqrt(v_inf * v_inf + 2.0 * mu / rel.head<3>().norm());
    rel.tail<3>() *= speed / rel.tail<3>().norm();
}
}  // namespace

Heliocentric heliocentric_before(Patching patching, const LegBody& body, const Approach& ap,
                                 const LegEntry& entry, double v_inf_in_at_infinity_mps) {
    const double mu = body.constants.mu_m3_s2;
    const double t_ca = ap.closest_approach_tdb_s;
    const bool given = flown_as_given(entry) && std::isfinite(v_inf_in_at_infinity_mps);
    Heliocentric h;
    if (patching == Patching::planet) {
        h.j2000 = body.heliocentric_state(t_ca, "spec.arrival.epoch");
        h.j2000.tail<3>() +=
            given ? ap.v_inf_mps * (v_inf_in_at_infinity_mps / ap.v_inf_mps.norm()) : ap.v_inf_mps;
    } else {
        const double tin = hyperbolic_time_from_periapsis(
            mu, entry.bplane.v_inf, entry.bplane.periapsis_radius_m, body.sphere_of_influence_m, true);
        State rel = propagate_kepler(entry.j2000, mu, (t_ca + tin) - entry.epoch_tdb_s);
        if (given) set_energy(rel, v_inf_in_at_infinity_mps, mu);
        h.j2000 = body.heliocentric_state(t_ca + tin, "spec.patching") + rel;
    }
    h.ecl = rotate_state(ecliptic_from_j2000(), h.j2000);
    return h;
}

double patched_v_inf_out_mps(const Approach& ap, const LegEntry& entry, const PassSummary& pass) {
    // Patched with V-infinity at infinity (docs/patch.md, `patching`), not the osculating value at
    // the exit, which carries the J2 potential there. A targeted entry is two-body, so its own
    // V-infinity at infinity is not exactly the approach's (0.6 m/s at Mars, 0.3 km/s at Jupiter):
    // the pass's energy change at infinity, v_out^2 - v_in^2 (the aerodynamic force's work; J2 is
    // conservative), is added to the approach's. Either way a GA leaves with the |V-infinity| it
    // arrived with.
    const double v_in = pass.v_inf_in_at_infinity_mps, v_out = pass.v_inf_out_at_infinity_mps;
    const double v_ap = flown_as_given(entry) ? v_in : ap.v_inf_mps.norm();
    const double v2 = v_ap * v_ap + (v_out * v_out - v_in * v_in);
    return std::isfinite(v2) && v2 > 0.0 ? std::sqrt(v2) : pass.conic_out.v_inf_mps;
}

Departure heliocentric_after(Patching patching, const LegBody& body, const Approach& ap,
                             const LegEntry& entry, const SimulationResult& res) {
    const double mu = body.constants.mu_m3_s2;
    const double soi = body.sphere_of_influence_m;
    const double t_ca = ap.closest_approach_tdb_s;
    const Mat3 to_j2000 = body.equator_from_j2000(entry.epoch_tdb_s).transpose();
    Departure o;
    const Conic& c = res.summary.conic_out;
    if (!c.hyperbolic() || res.summary.exit_reason == ExitReason::impact) return o;
    o.ok = true;
    const double v_inf = patched_v_inf_out_mps(ap, entry, res.summary);  // at infinity, not osculating
    o.v_inf_j2000 = to_j2000 * (v_inf * outgoing_asymptote(c));
    const double t_end = entry.epoch_tdb_s + res.summary.duration_s;
    if (patching == Patching::planet) {
        // Zero-radius patch at the same planet state as the arrival, so that the difference
        // between GA and AGA is the atmosphere's alone.
        o.epoch_tdb_s = t_ca;
        o.h.j2000 = body.heliocentric_state(t_ca, "spec.arrival.epoch");
        o.h.j2000.tail<3>() += o.v_inf_j2000;
    } else {
        const State fin = rotate_state(to_j2000, res.final_state);
        const double r0 = fin.head<3>().norm();
        double dt = 0.0;
        if (r0 < soi) {
            const double rp = c.periapsis_radius_m;
            dt = hyperbolic_time_from_periapsis(mu, c.v_inf_mps, rp, soi, false) -
                 hyperbolic_time_from_periapsis(mu, c.v_inf_mps, rp, std::max(r0, rp),
                                                fin.head<3>().dot(fin.tail<3>()) < 0);
        }
        State rel = propagate_kepler(fin, mu, dt);
        set_energy(rel, v_inf, mu);  // the same V-infinity at the sphere of influence, direction kept
        o.epoch_tdb_s = t_end + dt;
        o.h.j2000 = body.heliocentric_state(o.epoch_tdb_s, "spec.patching") + rel;
    }
    o.h.ecl = rotate_state(ecliptic_from_j2000(), o.h.j2000);
    return o;
}

std::optional<OnwardLeg> onward_leg(const Departure& d, const OnwardSettings& s) {
    if (!d.ok) return std::nullopt;
    const double mu_sun = builtin_body("Sun")->mu_m3_s2;
    OnwardLeg leg;
    leg.departure_epoch_tdb_s = d.epoch_tdb_s;
    const double t0 = d.epoch_tdb_s;
    auto next = [&](double t) { return s.next_state(t0 + t); };
    leg.sphere_of_influence_m = sphere_of_influence_m(next(0.0).head<3>().norm(), s.mu_next_m3_s2, mu_sun);
    leg.result = onward_closest_approach(d.h.j2000, mu_sun, next, s.max_days * 86400.0,
                                         leg.sphere_of_influence_m, s.samples);
    return leg;
}

LegResult fly_leg(const LegBody& body, const Approach& approach, const LegEntry& entry, Patching patching,
                  const LegPasses& passes, const std::optional<OnwardSettings>& onward) {
    LegResult r;
    r.entry = entry;
    const Mat3 c_entry = body.equator_from_j2000(entry.epoch_tdb_s);
    r.entry_pci = rotate_state(c_entry, entry.j2000);
    r.pci_to_j2000 = c_entry.transpose();
    r.ga = passes.fly(entry, r.entry_pci, false);
    r.aga = passes.fly(entry, r.entry_pci, true);
    r.before = heliocentric_before(patching, body, approach, entry, r.ga.summary.v_inf_in_at_infinity_mps);
    r.after_ga = heliocentric_after(patching, body, approach, entry, r.ga);
    r.after_aga = heliocentric_after(patching, body, approach, entry, r.aga);
    // For the geometric bound of the speed change (speed_change_bound_mps), with either patching.
    r.planet_velocity_ca_j2000 =
        body.heliocentric_state(approach.closest_approach_tdb_s, "spec.arrival.epoch").tail<3>();
    if (onward) {
        r.onward_ga = onward_leg(r.after_ga, *onward);
        r.onward_aga = onward_leg(r.after_aga, *onward);
    }
    return r;
}

}  // namespace aga::patch
