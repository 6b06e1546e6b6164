#pragma once
// Flight parameters from a Cartesian inertial state and back, Section 2.3 (Eqs. 2.16-2.25).

#include "aga/frames.hpp"

namespace aga {

// A state in spherical, body-relative terms. Velocity, flight-path angle and heading are
// relative to the rotating atmosphere (V^R of Eq. 2.19) unless stated otherwise.
struct FlightParameters {
    double radius_m = 0.0;
    double altitude_m = 0.0;             // Eq. (2.25), above the reference sphere
    double latitude_rad = 0.0;           // Eq. (2.20)
    double longitude_rad = 0.0;          // Eq. (2.21), atan2 for the full circle
    double speed_mps = 0.0;              // |V^V|
    double flight_path_angle_rad = 0.0;  // Eq. (2.24), positive above the horizon
    double heading_rad = 0.0;            // Eq. (2.23), from north toward east: atan2(v_E, v_N)
};

enum class VelocityFrame { rotating, inertial };

// rotation_angle = omega * (t - t0): the angle the rotating frame has turned since the start.
// With VelocityFrame::inertial the speed and angles describe V^I itself instead of V^R.
FlightParameters flight_parameters(const State& inertial, double rotation_angle, double rotation_rate,
                                   double reference_radius, VelocityFrame frame = VelocityFrame::rotating);

// The exact inverse of flight_parameters.
State inertial_state(const FlightParameters& fp, double rotation_angle, double rotation_rate,
                     double reference_radius, VelocityFrame frame = VelocityFrame::rotating);

// Velocity relative to the rotating atmosphere expressed in the inertial frame: V^I - w x R^I.
inline Vec3 airspeed_inertial(const State& s, double rotation_rate) {
    return s.tail<3>() - Vec3(0.0, 0.0, rotation_rate).cross(s.head<3>());
}

}  // namespace aga
