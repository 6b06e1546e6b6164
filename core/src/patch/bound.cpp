#include <algorithm>
#include <cmath>
#include <numbers>

#include "aga/conics.hpp"
#include "aga/patch/patch.hpp"

namespace aga::patch {

double speed_change_bound_mps(const Vec3& v_planet, const Vec3& v_inf_in, double v_inf_out, double cone_rad,
                              bool minimise) {
    const double vp = v_planet.norm();
    const Vec3 target = minimise ? Vec3(-v_planet) : v_planet;  // where u should point
    // Angle between the cone's axis and the target, less the half-angle: the closest reachable
    // angle between u and the target (zero when the target is inside the cone).
    const double beta = angle_between(v_inf_in, target);
    const double off = std::max(0.0, beta - std::clamp(cone_rad, 0.0, std::numbers::pi));
    // |V_p + V_out u|^2 = vp^2 + V_out^2 -/+ 2 vp V_out cos(off) (law of cosines).
    const double s = minimise ? -1.0 : 1.0;
    const double after =
        std::sqrt(std::max(0.0, vp * vp + v_inf_out * v_inf_out + 2.0 * s * vp * v_inf_out * std::cos(off)));
    return after - (v_planet + v_inf_in).norm();
}

}  // namespace aga::patch
