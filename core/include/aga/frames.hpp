#pragma once
// Reference frames of Section 2.1 (after Mooij, 1997). C^{B/A} maps components in frame A to
// components in frame B; the inverse is the transpose, Eq. (2.4).

#include <Eigen/Dense>

namespace aga {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using State = Eigen::Matrix<double, 6, 1>;  // [x y z vx vy vz], Eq. (2.15)

// Elementary rotations, Eqs. (2.1)-(2.3) (with the last row of C_z being [0 0 1]).
Mat3 rot_x(double angle);
Mat3 rot_y(double angle);
Mat3 rot_z(double angle);

// Eq. (2.5): inertial planetocentric -> rotating planetocentric, after rotating by angle = w t.
inline Mat3 c_rotating_from_inertial(double rotation_angle) { return rot_z(rotation_angle); }
// Eq. (2.6): rotating -> vertical (North, East, Down) at latitude delta, longitude tau.
Mat3 c_vertical_from_rotating(double latitude, double longitude);
// Eq. (2.7): vertical -> trajectory, flight-path angle gamma, heading chi.
Mat3 c_trajectory_from_vertical(double flight_path_angle, double heading);
// Eq. (2.8): trajectory -> aerodynamic, bank angle sigma.
inline Mat3 c_aerodynamic_from_trajectory(double bank) { return rot_x(bank); }
// Eq. (2.9): body -> aerodynamic, angle of attack alpha, sideslip beta.
Mat3 c_aerodynamic_from_body(double alpha, double beta);

}  // namespace aga
