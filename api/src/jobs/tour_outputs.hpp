#pragma once
// A tour's exports (docs/api.md, "tour" `outputs`): its legs as a CCSDS 502.0-B-3 OEM, one segment
// per leg, heliocentric, EME2000 axes, TDB.
#include <cstddef>
#include <string>
#include <vector>

#include "aga/api/job.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/tour/tour.hpp"

namespace aga::api {

struct TourOutputs {
    bool oem = false;
    double step_days = 1.0;  // the spacing of the states on each leg (its ends always kept)
    std::string object_name = "AGA TOUR";
    std::string object_id = "AGA-TOUR";
};

// Reads `spec.outputs` (absent: no exports) and writes its normalised form into `n["outputs"]`.
// The states a spec asks for (the legs' time of flight over step_days, ends included) are bounded
// by `max_states`, checked against the launch window and leg bounds at their widest.
TourOutputs read_tour_outputs(const Reader& r, const tour::TourProblem& problem, std::size_t max_states,
                              json& n);

// result.outputs for the best tour: {"oem": text} (with "oem_states", the states written).
json tour_outputs_json(const TourOutputs& o, const tour::TourProblem& p, const tour::TourEvaluation& ev);

}  // namespace aga::api
