#pragma once
// The patch job's spec read into typed settings: the arrival as a variant of its five
// kinds, the targeting, the patching, the exports, the onward leg and the embedded optimisation.
// Internal to api/src/jobs (patch.cpp and its parts).
#include <array>
#include <optional>
#include <string>
#include <variant>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/constants.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/guidance/guidance.hpp"
#include "aga/patch/leg.hpp"

namespace aga::api::patch_job {

// A vector as a result-document list (non-finite components as null).
inline json vec(const Vec3& v) {
    return json::array({finite_or_null(v.x()), finite_or_null(v.y()), finite_or_null(v.z())});
}

// The arrival kinds (spec.arrival.type).
struct EntryStateArrival {
    json initial_state;  // read by the simulate reader (one reader of initial states)
};
struct HeliocentricArrival {
    bool ecliptic = true;  // frame ECLIPJ2000 (else J2000)
    Vec3 position_m = Vec3::Zero(), velocity_mps = Vec3::Zero();
};
struct VInfinityArrival {
    bool ecliptic = false;  // frame ECLIPJ2000 (default J2000)
    Vec3 v_inf_mps = Vec3::Zero();
    double b_plane_angle_deg = 0.0;
};
struct SpkArrival {
    std::string target;  // NAIF name or id
};
struct LambertArrival {
    std::string departure_body;
    double departure_epoch_tdb_s = 0.0;
    int revolutions = 0;
    bool right_branch = false;
    bool retrograde = false;
};
using Arrival =
    std::variant<EntryStateArrival, HeliocentricArrival, VInfinityArrival, SpkArrival, LambertArrival>;
const char* arrival_type(const Arrival& a);

enum class Objective {
    min_heliocentric_speed,
    max_heliocentric_speed,
    max_velocity_bending,
    max_inclination_change,
    target_heliocentric_inclination
};
const char* objective_name(Objective o);

// Embedded optimisation of the pass's control (planning::minimise_sade) for a heliocentric
// objective; the targeting's entry state is kept.
struct OptimizeSettings {
    Objective objective = Objective::min_heliocentric_speed;
    double target_inclination_rad = 0.0;
    std::size_t nodes = 5, population = 16, generations = 20;
    unsigned seed = 1;
    std::size_t islands = 1;    // SADE runs with seeds seed, seed+1, ...; the best is kept
    bool island_tasks = false;  // agad runs each island as a task (patch_island)
    double max_g_load = 15.0, max_heat_flux_w_m2 = 500e4;
    std::optional<double> alpha_rad;  // default: the vehicle model's (waverider angle_of_attack, max L/D)
    guidance::ReversalSettings reversal;
    // Entry flight-path angle range (rad, relative to the rotating atmosphere at the
    // interface): when set, the angle is the first decision variable.
    std::optional<std::array<double, 2>> fpa_bounds_rad;
    // The nodes span 0..theta_span of the atmospheric bending angle (Eq. 7.1 with θ_max in place
    // of 180°): a pass that turns 60° in the atmosphere is steered by all its nodes, not by
    // the first third of them.
    double theta_span_rad = constants::pi;
    // Angle-of-attack range (rad): when set, a constant α over the pass is a decision variable
    // (after the flight-path angle): a higher α raises C_L, so the same lift needs a thinner
    // atmosphere and the heat flux falls, at the cost of L/D (Section 10.2's trade).
    std::optional<std::array<double, 2>> alpha_bounds_rad;
    // The control law searched: bank magnitudes at nodes (Section 7.1), or altitude_hold
    // (guidance::AltitudeHoldController: the hold altitude and the bending angle at which to exit
    // are the decision variables).
    bool altitude_hold = false;
    std::array<double, 2> altitude_bounds_m{0.0, 0.0};
    std::array<double, 2> exit_theta_bounds_rad{0.0, constants::pi};
    // altitude_hold: modulate α over angle_of_attack_bounds_deg (bank 0/180°) instead of
    // searching one constant α.
    bool modulate_alpha = false;
};

struct OnwardSpec {
    std::string body;
    double max_days = 0.0;
    std::size_t samples = 4000;
};

struct PatchSpec {
    json normalized;  // the patch-specific keys, normalised
    Arrival arrival;
    double epoch_tdb_s = 0.0;  // spec.arrival.epoch
    patch::TargetingSettings targeting;
    patch::Patching patching = patch::Patching::planet;
    bool oem = false, spk = false;
    int spk_id = -999;
    // The OEM's OBJECT_NAME and OBJECT_ID (outputs.object_name / object_id; defaults "AGA VEHICLE"
    // and spk_id).
    std::string object_name = "AGA VEHICLE", object_id;
    std::optional<OnwardSpec> onward;  // propagate the states after GA and AGA to a next body
    std::optional<OptimizeSettings> optimize;
};

// Keys of the patch spec that go on to the simulate reader as they are.
inline constexpr const char* pass_keys[] = {"body",          "ephemeris", "vehicle", "atmosphere",
                                            "perturbations", "heating",   "control", "integrator"};

// Reads the patch-specific keys; `e` parses the epochs (UTC needs the leap seconds it holds).
PatchSpec read_patch_spec(const json& spec, const ephemeris::Ephemeris& e, const ValidationContext& vc);
// A simulate spec for one pass: the patch spec's pass keys, the entry epoch and state.
json simulate_spec_for(const json& spec, double epoch_tdb_s, const State& entry,
                       const std::string& ephemeris_override);
// A patch spec read once: what a run needs, and the normalised document.
struct PatchJob {
    json normalized;        // the whole spec validated, defaults filled in
    PatchSpec p;            // the patch-specific keys
    std::string ephemeris;  // spec.ephemeris: "auto", "builtin" or "kernels"
    // The pass keys (body, vehicle, atmosphere, ...) read by the simulate reader, from a
    // placeholder entry: simulate_spec_at gives each pass from its own entry state and epoch.
    SimulateSpec pass;
    std::optional<State> entry_state;  // an entry_state arrival's initial state (planetocentric inertial)
};
// The whole spec read and validated (the job type's `read`).
PatchJob read_patch_job(const json& spec, const ValidationContext& vc);

}  // namespace aga::api::patch_job
