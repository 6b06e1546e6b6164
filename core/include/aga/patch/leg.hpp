#pragma once
// The leg of a patch job (docs/api.md, `patch`) on values: the arrival's approach targeted into the
// atmosphere, both passes (AGA and GA, flown by the caller's callback), the heliocentric states
// before and after (patched at the planet or at the sphere of influence) and the onward leg. The
// planet states come through callbacks, so core never sees the ephemeris (the job layer supplies
// them). Formulas and sources: docs/patch.md.
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

#include "aga/body.hpp"
#include "aga/patch/patch.hpp"
#include "aga/simulator.hpp"

namespace aga::patch {

// A request the leg cannot meet, with the settings field it comes from (as the job names it,
// e.g. "spec.targeting.periapsis_altitude_m"); the job layer turns it into a validation error.
class LegError : public std::invalid_argument {
public:
    LegError(std::string field, const std::string& message)
        : std::invalid_argument(message), field_(std::move(field)) {}
    const std::string& field() const { return field_; }

private:
    std::string field_;
};

// The swing-by body as the leg sees it.
struct LegBody {
    BodyConstants constants;
    Vec3 pole_j2000;  // spin axis at the arrival epoch, J2000 components
    double sphere_of_influence_m = 0.0;
    // J2000 -> the body's equator of date (planetocentric inertial axes at `et`).
    std::function<Mat3(double et)> equator_from_j2000;
    // The body's heliocentric J2000 state at `et`; `field` names the setting whose epoch it is, for
    // an error the callback raises.
    std::function<State(double et, const std::string& field)> heliocentric_state;
};

// The arrival resolved to a planetocentric J2000 approach.
struct Approach {
    Vec3 v_inf_mps = Vec3::Zero();
    double b_plane_angle_rad = 0.0;
    double b_m = NAN;  // |B| when the arrival defines it (NaN: not defined)
    double closest_approach_tdb_s = NAN;
    std::optional<State> given_entry;  // an entry_state arrival: planetocentric inertial at `epoch`
    double epoch_tdb_s = NAN;          // the arrival epoch
};

// Where the entry goes (all optional: unset keeps the arrival's value).
struct TargetingSettings {
    std::optional<double> interface_altitude_m;
    std::optional<double> v_inf_mps;
    std::optional<double> b_plane_angle_deg;
    std::optional<double> periapsis_altitude_m;
    std::optional<double> flight_path_angle_deg;
    bool inertial_flight_path_angle = false;  // velocity_frame "inertial" (default rotating)
    bool any() const {
        return interface_altitude_m || v_inf_mps || b_plane_angle_deg || periapsis_altitude_m ||
               flight_path_angle_deg;
    }
};

struct LegEntry {
    State j2000;  // planetocentric, J2000 axes
    double epoch_tdb_s = NAN;
    BPlane bplane;
    double flight_path_angle_inertial_rad = NAN;  // NaN when the given entry is flown as it is
};

// The targeting of one arrival: fixes the approach (V-infinity, B-plane angle) and the interface,
// then gives the entry for the settings or for a flight-path angle relative to the rotating
// atmosphere (the embedded optimisation's first decision variable).
class LegTargeting {
public:
    // Throws LegError naming the targeting field at fault.
    LegTargeting(const LegBody& body, Approach approach, const TargetingSettings& targeting);
    // The settings' entry (fpa_override unset) or the entry for that rotating-frame flight-path
    // angle (rad), keeping V-infinity and the B-plane angle; errors name `override_field`.
    LegEntry entry(std::optional<double> fpa_override = std::nullopt,
                   const std::string& override_field = "") const;
    const Approach& approach() const { return approach_; }
    double interface_altitude_m() const { return interface_alt_; }

private:
    const LegBody& body_;
    Approach approach_;
    TargetingSettings tg_;
    bool retarget_ = true;
    double interface_alt_ = NAN;
    double ri_ = NAN;
};

struct Heliocentric {
    State ecl;  // ECLIPJ2000 wrt the Sun
    State j2000;
};
// The heliocentric state after a pass (ok = false when the pass does not leave on a hyperbola).
struct Departure {
    bool ok = false;
    Vec3 v_inf_j2000 = Vec3::Zero();
    Heliocentric h;
    double epoch_tdb_s = NAN;
};

enum class Patching { planet, sphere_of_influence };

// The heliocentric state before the swing-by and after one pass from `entry`, patched with
// V-infinity at infinity, not the osculating value at the exit, which carries the J2 potential
// there (docs/patch.md, `patching`). An entry flown as given (flight_path_angle_inertial_rad NaN)
// is the truth: before uses its V-infinity at infinity (the pass summary's
// v_inf_in_at_infinity_mps; NaN: the approach's as it is). A targeted entry is two-body from the
// approach, which is then the truth, and after adds the pass's energy change at infinity to it.
Heliocentric heliocentric_before(Patching patching, const LegBody& body, const Approach& approach,
                                 const LegEntry& entry, double v_inf_in_at_infinity_mps = NAN);
// The |V-infinity| a pass from `entry` is patched with after it (heliocentric_after): its V_inf+
// at infinity for an entry flown as given, else the approach's |V_inf|^2 plus the pass's energy
// change at infinity; the osculating V_inf+ when that is not finite. The patch job's embedded
// optimisation scores its candidates with it, so its objective is the reported figure.
double patched_v_inf_out_mps(const Approach& approach, const LegEntry& entry, const PassSummary& pass);
Departure heliocentric_after(Patching patching, const LegBody& body, const Approach& approach,
                             const LegEntry& entry, const SimulationResult& pass);

// Onward: a departure's heliocentric conic (two-body about the Sun) against the next body.
struct OnwardSettings {
    double mu_next_m3_s2 = 0.0;
    double max_days = 3650.0;
    std::size_t samples = 4000;
    // The next body's heliocentric J2000 state at `et`.
    std::function<State(double et)> next_state;
};
struct OnwardLeg {
    OnwardResult result;
    double departure_epoch_tdb_s = NAN;
    double sphere_of_influence_m = 0.0;
};
std::optional<OnwardLeg> onward_leg(const Departure& d, const OnwardSettings& s);

// Both passes from one entry, patched back to the Sun, and the onward leg if asked for.
struct LegPasses {
    // Flies the pass from `entry` (planetocentric inertial state `pci` at the entry epoch) with the
    // atmosphere (AGA) or without (GA); the caller builds the settings and the controller.
    std::function<SimulationResult(const LegEntry& entry, const State& pci, bool atmosphere)> fly;
};
struct LegResult {
    LegEntry entry;
    State entry_pci;
    Mat3 pci_to_j2000;
    SimulationResult ga, aga;
    Heliocentric before;
    Departure after_ga, after_aga;
    std::optional<OnwardLeg> onward_ga, onward_aga;
    Vec3 planet_velocity_ca_j2000 = Vec3::Zero();  // the planet's heliocentric velocity at closest approach
};
LegResult fly_leg(const LegBody& body, const Approach& approach, const LegEntry& entry, Patching patching,
                  const LegPasses& passes, const std::optional<OnwardSettings>& onward);

}  // namespace aga::patch
