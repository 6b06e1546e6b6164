#pragma once
// Validation without building (ValidationContext::models = ModelBuilds::defer, context.hpp):
// parse_waverider_aerodynamics then builds nothing and takes nothing from the cache (so the outcome
// does not depend on what this process built before): it checks the inputs (all of read_aero:
// ranges, limits, mesh topology) and returns a stand-in model. Values only the built model knows
// (the max-L/D angle of attack) are left out of the normalised spec rather than guessed, so that
// spec validates again, with the model, exactly as the spec posted does.

namespace aga {
class AerodynamicModel;
}

namespace aga::api {

// True for the stand-in of a deferred waverider whose angle of attack is its maximum L/D (not
// known until the model is built). The spec readers then write "max_ld" where they would write
// the angle, and no resolved angle, so that a normalised spec made with deferred builds holds no
// placeholder: it reads again, with the model built, exactly as the spec posted. (A fan-out job's
// tasks are made from it in agad's HTTP thread.)
bool max_ld_angle_is_placeholder(const AerodynamicModel& model);

}  // namespace aga::api
