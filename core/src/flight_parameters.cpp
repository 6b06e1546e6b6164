#include "aga/flight_parameters.hpp"

#include <algorithm>
#include <cmath>

namespace aga {

FlightParameters flight_parameters(const State& s, double rotation_angle, double rotation_rate,
                                   double reference_radius, VelocityFrame frame) {
    const Mat3 c_ri = c_rotating_from_inertial(rotation_angle);
    const Vec3 r_i = s.head<3>();
    const Vec3 v_i = s.tail<3>();
    const Vec3 r_r = c_ri * r_i;  // Eq. (2.18)
    const Vec3 v = frame == VelocityFrame::rotating
                       ? Vec3(c_ri * airspeed_inertial(s, rotation_rate))  // Eq. (2.19)
                       : Vec3(c_ri * v_i);
    FlightParameters fp;
    fp.radius_m = r_r.norm();
    fp.altitude_m = fp.radius_m - reference_radius;                                    // Eq. (2.25)
    fp.latitude_rad = std::asin(std::clamp(r_r.z() / fp.radius_m, -1.0, 1.0));         // Eq. (2.20)
    fp.longitude_rad = std::atan2(r_r.y(), r_r.x());                                   // Eq. (2.21)
    const Vec3 v_v = c_vertical_from_rotating(fp.latitude_rad, fp.longitude_rad) * v;  // Eq. (2.22)
    fp.speed_mps = v_v.norm();
    fp.heading_rad = std::atan2(v_v.y(), v_v.x());  // Eq. (2.23)
    fp.flight_path_angle_rad =
        fp.speed_mps > 0.0 ? -std::asin(std::clamp(v_v.z() / fp.speed_mps, -1.0, 1.0)) : 0.0;  // Eq. (2.24)
    return fp;
}

State inertial_state(const FlightParameters& fp, double rotation_angle, double rotation_rate,
                     double reference_radius, VelocityFrame frame) {
    const double r = reference_radius + fp.altitude_m;
    const double cd = std::cos(fp.latitude_rad), sd = std::sin(fp.latitude_rad);
    const double ct = std::cos(fp.longitude_rad), st = std::sin(fp.longitude_rad);
    const Vec3 r_r(r * cd * ct, r * cd * st, r * sd);
    const double cg = std::cos(fp.flight_path_angle_rad), sg = std::sin(fp.flight_path_angle_rad);
    const Vec3 v_v(fp.speed_mps * cg * std::cos(fp.heading_rad), fp.speed_mps * cg * std::sin(fp.heading_rad),
                   -fp.speed_mps * sg);
    const Vec3 v_r = c_vertical_from_rotating(fp.latitude_rad, fp.longitude_rad).transpose() * v_v;
    const Mat3 c_ir = c_rotating_from_inertial(rotation_angle).transpose();
    State s;
    s.head<3>() = c_ir * r_r;
    s.tail<3>() = c_ir * v_r;
    if (frame == VelocityFrame::rotating)
        s.tail<3>() += Vec3(0.0, 0.0, rotation_rate).cross(Vec3(s.head<3>()));
    return s;
}

}  // namespace aga
