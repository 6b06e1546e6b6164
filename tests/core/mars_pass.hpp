#pragma once
// The Mars pass the step tests fly: the vehicle of Section 7.1's Mars cases with constant
// coefficients (C_L 0.2215, C_D 0.63, 800 kg, 66.67 m^2), the Sutton-Graves coefficient of
// Eq. (4.20), from the top of the atmosphere (162.545 km) at heading 45 deg, under a constant bank.

#include "aga/constants.hpp"
#include "aga/simulator.hpp"

namespace aga::testing {

inline SimulationSettings mars_constant_pass(double speed_mps, double fpa_deg, bool atmosphere = true) {
    SimulationSettings s;
    s.body = *builtin_body("Mars");
    AtmosphereSettings as;
    as.exponential = s.body.atmosphere;
    if (!atmosphere) as.model = AtmosphereSettings::Model::none;
    s.atmosphere = as;
    s.vehicle.mass_kg = 800.0;
    s.vehicle.reference_area_m2 = 66.67;
    s.vehicle.aerodynamics = ConstantAerodynamicsSettings{0.2215, 0.63};
    s.heating.convective_coefficient = 1.9027e-4;  // Mars, Eq. (4.20)
    FlightParameters fp;
    fp.altitude_m = 162.545e3;
    fp.speed_mps = speed_mps;
    fp.flight_path_angle_rad = fpa_deg * constants::deg;
    fp.heading_rad = 45.0 * constants::deg;
    s.initial_state = inertial_state(fp, 0.0, s.body.rotation_rate_rad_s, s.body.radius_m);
    return s;
}

// The pass flown with `mode`'s steps under a constant bank.
inline SimulationResult fly_constant_bank(SimulationSettings s, StepMode mode, double bank_deg = 0.0) {
    s.integrator.steps = mode;
    ConstantController c({bank_deg * constants::deg, 0.0, 0.0});
    return simulate(s, c);
}

}  // namespace aga::testing
