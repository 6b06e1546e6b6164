#pragma once
// The tour job's simulated aerogravity assists (docs/tours.md, "Simulated AGA capability"): an
// `aga` flyby with `"capability": "simulated"` read with the simulate reader's vehicle,
// atmosphere, heating, perturbations and integrator keys, its capability table flown (and kept in
// this process, keyed by everything that decides it), and the best tour's AGA flown again as a
// patch pass. Internal to api/src/jobs (tour.cpp).
#include <memory>
#include <string>
#include <vector>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/body.hpp"
#include "aga/planning/planner.hpp"
#include "aga/tour/tour.hpp"

namespace aga::api::tour_job {

struct SimulatedAga {
    std::size_t flyby = 0;  // index into TourProblem::flybys
    std::string field;      // spec.sequence[K]
    BodyConstants body;
    json pass_keys;     // vehicle, atmosphere, ... as given (the patch pass reads them again)
    SimulateSpec base;  // read once: the capability's passes start from it
    double interface_altitude_m = 0.0, pass_altitude_m = 0.0;
    planning::PassLimits limits;
    std::vector<double> v_inf_mps, exit_theta_rad;
    double flown_tolerance_mps = 100.0;
    std::string key;  // what decides the table (the cache's key)
    json normalized;  // its keys in the normalised spec
};

// Limits on the counts (docs/api.md, "tour").
inline constexpr std::size_t max_capability_v_inf = 16;
inline constexpr std::size_t max_capability_exit = 32;

// The keys of `"capability": "simulated"` (r: the sequence entry), for flyby `k` of `body`.
SimulatedAga read_simulated_aga(const Reader& r, const BodyConstants& body, double pass_altitude_m,
                                std::size_t k);

// The table: from this process' cache when an identical one was built, else flown now
// (`cached` says which). Cancellation between passes.
std::shared_ptr<const tour::Capability> capability_for(const SimulatedAga& a, const JobContext& ctx,
                                                       bool& cached, double& wall_s);
json capability_json(const tour::Capability& c);

// The best tour's AGA flown as a patch pass (B-plane targeting of the legs' V∞⁻, the altitude-hold
// pass at the front point chosen, patched at the planet): the document of `flybys[k].flown`.
// `miss` is set when the flown V∞⁺ is farther than the tolerance beyond the model's correction.
json fly_simulated_aga(const SimulatedAga& a, double epoch_tdb_s, const Vec3& v_inf_in_ecl,
                       const Vec3& v_inf_out_ecl, const tour::FlybyOutcome& f, const JobContext& ctx,
                       bool& miss, double& correction_mps);

}  // namespace aga::api::tour_job
