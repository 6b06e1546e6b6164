#include "aga/ephemeris/frames.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <mutex>
#include <numbers>
#include <vector>

#include "aga/constants.hpp"
#include "aga/ephemeris/errors.hpp"

namespace aga::ephemeris {

namespace {

constexpr double arcsec = std::numbers::pi / (180.0 * 3600.0);

struct FrameDef {
    const char* name;
    int base;  // id of the frame this one is defined from (0 for J2000 itself)
    std::vector<std::pair<double, int>> rotations;  // (arcsec, axis); M = [a1]x1 [a2]x2 [a3]x3
};

// Frames Required Reading, "Inertial Frames": each frame is given by a sequence of rotations
// from its base frame; the rotation base -> frame is the product [a1]_x1 [a2]_x2 [a3]_x3.
const std::array<FrameDef, 21>& frame_defs() {
    static const std::array<FrameDef, 21> defs = {{
        {"J2000", 0, {}},
        {"B1950", 1, {{1152.84248596724, 3}, {-1002.26108439117, 2}, {1153.04066200330, 3}}},
        {"FK4", 2, {{0.525, 3}}},
        {"DE-118", 2, {{0.53155, 3}}},
        {"DE-96", 2, {{0.4107, 3}}},
        {"DE-102", 2, {{0.1359, 3}}},
        {"DE-108", 2, {{0.4775, 3}}},
        {"DE-111", 2, {{0.5880, 3}}},
        {"DE-114", 2, {{0.5529, 3}}},
        {"DE-122", 2, {{0.5316, 3}}},
        {"DE-125", 2, {{0.5754, 3}}},
        {"DE-130", 2, {{0.5247, 3}}},
        {"GALACTIC", 3, {{1177200.0, 3}, {225360.0, 1}, {1016100.0, 3}}},
        {"DE-200", 1, {}},
        {"DE-202", 1, {}},
        {"MARSIAU", 1, {{324000.0, 3}, {133610.4, 2}, {-152348.4, 3}}},
        {"ECLIPJ2000", 1, {{constants::obliquity_j2000_arcsec, 1}}},
        {"ECLIPB1950", 2, {{84404.836, 1}}},
        {"DE-140", 1, {{1152.71013777252, 3}, {-1002.25042010533, 2}, {1153.75719544491, 3}}},
        {"DE-142", 1, {{1152.72061453864, 3}, {-1002.25052830351, 2}, {1153.74663857521, 3}}},
        {"DE-143", 1, {{1153.03919093833, 3}, {-1002.24822382286, 2}, {1153.42900222357, 3}}},
    }};
    return defs;
}

const std::array<Eigen::Matrix3d, 21>& matrices() {
    static const std::array<Eigen::Matrix3d, 21> table = [] {
        std::array<Eigen::Matrix3d, 21> m;
        const auto& defs = frame_defs();
        for (int i = 0; i < 21; ++i) {
            Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
            for (const auto& [angle, axis] : defs[i].rotations) r = r * axis_rotation(axis, angle * arcsec);
            // bases always have lower ids, so they are already filled in
            m[i] = defs[i].base == 0 ? r : Eigen::Matrix3d(r * m[defs[i].base - 1]);
        }
        return m;
    }();
    return table;
}

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

}  // namespace

Eigen::Matrix3d axis_rotation(int axis, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    Eigen::Matrix3d r;
    switch (axis) {
        case 1:
            r << 1, 0, 0, 0, c, s, 0, -s, c;
            break;
        case 2:
            r << c, 0, -s, 0, 1, 0, s, 0, c;
            break;
        default:
            r << c, s, 0, -s, c, 0, 0, 0, 1;
            break;
    }
    return r;
}

bool is_builtin_inertial_frame(int frame_id) { return frame_id >= 1 && frame_id <= 21; }

Eigen::Matrix3d rotation_from_j2000(int frame_id) {
    if (!is_builtin_inertial_frame(frame_id))
        throw InvalidInputError(
            "reference frame id " + std::to_string(frame_id) +
            " is not supported: only SPICE's built-in inertial frames 1..21 (J2000, B1950, FK4, "
            "DE-xxx, GALACTIC, MARSIAU, ECLIPJ2000, ECLIPB1950) are");
    return matrices()[frame_id - 1];
}

std::optional<int> inertial_frame_id(const std::string& name) {
    const std::string u = upper(name);
    const auto& defs = frame_defs();
    for (int i = 0; i < 21; ++i)
        if (u == defs[i].name) return i + 1;
    if (u == "EME2000") return 1;
    return std::nullopt;
}

std::string inertial_frame_name(int frame_id) {
    if (!is_builtin_inertial_frame(frame_id)) return "FRAME_" + std::to_string(frame_id);
    return frame_defs()[frame_id - 1].name;
}

}  // namespace aga::ephemeris
