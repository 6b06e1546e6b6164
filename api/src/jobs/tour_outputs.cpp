#include "tour_outputs.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "aga/constants.hpp"
#include "aga/ephemeris/oem.hpp"
#include "aga/patch/patch.hpp"

namespace aga::api {

namespace eph = aga::ephemeris;

TourOutputs read_tour_outputs(const Reader& r, const tour::TourProblem& problem, std::size_t max_states,
                              json& n) {
    TourOutputs o;
    const auto out = r.optional_object("outputs");
    if (!out) return o;
    out->allow_only({"oem", "step_days", "object_name", "object_id"});
    o.oem = out->boolean("oem", false);
    o.step_days = out->number("step_days", 1.0, Range::closed(1e-3, 3650.0));
    o.object_name = out->string("object_name", o.object_name);
    o.object_id = out->string("object_id", o.object_id);
    // The widest tour the bounds allow: every leg at its longest.
    double longest_days = 0.0;
    for (const auto& [lo, hi] : problem.tof_days) longest_days += hi;
    const double states = longest_days / o.step_days + 2.0 * static_cast<double>(problem.tof_days.size());
    if (o.oem)
        check_limit(*out, "step_days", std::ceil(states), static_cast<double>(max_states),
                    "the OEM's states over the legs' longest times of flight; agad --max-trajectory-points");
    n["outputs"] = {{"oem", o.oem},
                    {"step_days", o.step_days},
                    {"object_name", o.object_name},
                    {"object_id", o.object_id}};
    return o;
}

json tour_outputs_json(const TourOutputs& o, const tour::TourProblem& p, const tour::TourEvaluation& ev) {
    json outputs = json::object();
    if (!o.oem || ev.legs.empty()) return outputs;
    // The tour's vectors are in the ecliptic of J2000; an OEM's REF_FRAME here is EME2000, so
    // each state is rotated back by the obliquity (the transpose of ecliptic_from_j2000).
    const Mat3 to_j2000 = patch::ecliptic_from_j2000().transpose();
    const double step_s = o.step_days * constants::seconds_per_day;
    std::vector<eph::OemSegment> segments;
    std::size_t states = 0;
    for (std::size_t i = 0; i < ev.legs.size(); ++i) {
        const tour::LegOutcome& l = ev.legs[i];
        State start;
        start << p.state(i, l.departure_tdb_s).head<3>(), l.departure_velocity_mps;
        const double tof = l.arrival_tdb_s - l.departure_tdb_s;
        // Evenly spaced states no further apart than step_days, both ends included.
        const auto intervals = static_cast<std::size_t>(std::max(1.0, std::ceil(tof / step_s)));
        eph::OemSegment seg;
        seg.meta.object_name = o.object_name;
        seg.meta.object_id_text = o.object_id;
        seg.meta.center_name = "SUN";
        seg.meta.comment = "leg " + std::to_string(i + 1) + ": " + p.bodies[i].name + " to " +
                           p.bodies[i + 1].name + " (two-body Lambert arc about the Sun)";
        for (std::size_t k = 0; k <= intervals; ++k) {
            const double dt = tof * static_cast<double>(k) / static_cast<double>(intervals);
            const State s =
                patch::rotate_state(to_j2000, k == 0 ? start : patch::propagate_kepler(start, p.mu_sun, dt));
            seg.samples.push_back({l.departure_tdb_s + dt, s.head<3>(), s.tail<3>()});
        }
        states += seg.samples.size();
        segments.push_back(std::move(seg));
    }
    eph::OemHeader header;
    header.comment = "aga tour job: " + std::to_string(ev.legs.size()) + " legs, heliocentric, EME2000 axes";
    std::ostringstream os;
    eph::write_oem(os, header, segments);
    outputs["oem"] = os.str();
    outputs["oem_states"] = states;
    return outputs;
}

}  // namespace aga::api
