#pragma once
// The `simulate` spec (docs/api.md) read into core settings, with every default filled in and
// echoed back in `normalized`. optimize, montecarlo and patch build on the same reader.

#include <memory>
#include <string>

#include "aga/api/control_spec.hpp"
#include "aga/api/job.hpp"
#include "aga/simulator.hpp"

namespace aga::api {

struct SimulateSpec {
    SimulationSettings settings;
    ControlSpec control;
    std::string body_name;
    std::string epoch;             // as given
    double epoch_tdb_s = 0.0;      // TDB seconds past J2000
    std::string ephemeris_source;  // what served the Sun's position ("" when not used)
    json normalized;               // the validated spec, defaults filled in
};

// Reads and validates; throws ValidationError with paths under `path` (normally "spec").
// With require_control=false, a missing `control` is accepted (optimize supplies its own).
// ctx.ephemeris resolves UTC epochs and the Sun's position (perturbations.sun); null: the built-in
// ephemeris (ERFA), unless the spec asks for kernels.
SimulateSpec read_simulate_spec(const json& spec, const ValidationContext& ctx,
                                const std::string& path = "spec", bool require_control = true);

// The ephemeris a spec's "ephemeris" key selects: "auto" (default: the loaded kernels if any, else
// built in), "builtin", or "kernels" (an error when none are loaded).
const aga::ephemeris::Ephemeris& builtin_ephemeris();

// Summary document of one pass (docs/api.md, the `simulate` summary keys).
// What became of a pass: "flyby" (left the body on a hyperbola), "captured" (bound to the body or
// trapped in the atmosphere), "impact", "time_limit". A job can succeed with any of them.
std::string pass_outcome(const PassSummary& s);
json summary_json(const PassSummary& s, const std::string& body_name);

// The time series with units in the column names.
TrajectoryTable trajectory_table(const std::vector<Sample>& samples);
// What a trajectory's numbers mean: {"frame", "frame_description", "epoch", "epoch_tdb_s", "passes"}.
// time_s = 0 is the spec's epoch; x/y/z and vx/vy/vz are planetocentric inertial (docs/api.md).
json trajectory_info(const SimulateSpec& spec, const std::vector<std::string>& passes);

}  // namespace aga::api
