#include "aga/frames.hpp"

#include <cmath>

#include "aga/constants.hpp"

namespace aga {

Mat3 rot_x(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Mat3 m;
    m << 1, 0, 0, 0, c, s, 0, -s, c;
    return m;
}

Mat3 rot_y(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Mat3 m;
    m << c, 0, -s, 0, 1, 0, s, 0, c;
    return m;
}

Mat3 rot_z(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Mat3 m;
    m << c, s, 0, -s, c, 0, 0, 0, 1;
    return m;
}

Mat3 c_vertical_from_rotating(double latitude, double longitude) {
    // C_y(-(delta + pi/2)) C_z(tau): the closed form of Eq. (2.6).
    return rot_y(-(latitude + constants::pi / 2.0)) * rot_z(longitude);
}

Mat3 c_trajectory_from_vertical(double flight_path_angle, double heading) {
    return rot_y(flight_path_angle) * rot_z(heading);
}

Mat3 c_aerodynamic_from_body(double alpha, double beta) { return rot_z(beta) * rot_y(-alpha); }

}  // namespace aga
