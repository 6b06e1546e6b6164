#pragma once
// Built-in inertial frames of SPICE (Frames Required Reading, "Inertial Frames"; the constants
// are those NAIF documents for CHGIRF): ids 1..21, J2000 = 1, ECLIPJ2000 = 17.
#include <Eigen/Dense>
#include <optional>
#include <string>

namespace aga::ephemeris {

constexpr int frame_j2000 = 1;
constexpr int frame_eclipj2000 = 17;

/// Elementary frame rotation (SPICE's ROTATE): the matrix that maps a vector's components in a
/// frame to those in the frame rotated by `angle` (rad) about `axis` (1, 2 or 3).
Eigen::Matrix3d axis_rotation(int axis, double angle);

/// Is `frame_id` one of SPICE's built-in inertial frames (1..21)?
bool is_builtin_inertial_frame(int frame_id);

/// Rotation taking J2000 components to `frame_id` components. Throws InvalidInputError for a frame
/// that is not a built-in inertial one (message names the id).
Eigen::Matrix3d rotation_from_j2000(int frame_id);

/// Frame name <-> id for the built-in inertial frames ("J2000", "ECLIPJ2000", "B1950", ...).
std::optional<int> inertial_frame_id(const std::string& name);
std::string inertial_frame_name(int frame_id);

}  // namespace aga::ephemeris
