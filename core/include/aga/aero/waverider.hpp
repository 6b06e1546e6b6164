#pragma once
// The Starkey-Lewis waverider (Starkey and Lewis 1999; thesis Section 4.2, Eqs. 4.2-4.5) defined
// by width w, length l, planform exponent n, wedge angle theta and shock angle delta.
//
// Geometry frame of the equations: x from the nose (x = 0) to the base (x = l), y spanwise,
// z positive downward. With A = w / (2 l^n):
//   leading edge (planform), Eq. (4.2):  y_le(x) = A x^n
//   upper surface, Eq. (4.3):            z_u(y) = (|y| / B)^(1/n),  B = A / tan^n(delta)
//                                               = x_le(y) tan(delta),  x_le(y) = (|y| / A)^(1/n)
//   lower surface, Eq. (4.4):            z_l(x, y) = x tan(theta) - x_le(y) (tan(theta) - tan(delta))
// The lower surface is the wedge-flow stream surface leaving the leading edge at theta; the
// extracted text of Eq. (4.4) shows "+" before the last term, which would detach the lower surface
// from the leading edge (z_l != z_u at y = y_le) unless theta = delta, so the sign is read as "-".
// With it the thickness is (x - x_le) tan(theta), whose integral gives
//   V = w l^2 tan(theta) / ((n + 1)(n + 2))
// = 1.1665 m^3 for configurations 1 and 3 and 4.332 m^3 for configuration 2 of Table 4.1, the
// table's 1.17 and 4.33 (the volume does not depend on delta, as the table shows).
//
// The mesh is written in the body frame of Section 2.1 with the origin at the nose:
// X_B = -x (forward), Y_B = y, Z_B = z (down).

#include <optional>
#include <string>

#include "aga/aero/mesh.hpp"

namespace aga::aero {

struct WaveriderParameters {
    double width_m = 2.0;          // w
    double length_m = 5.0;         // l
    double n = 0.5;                // planform exponent, (0, 1]
    double wedge_angle_rad = 0.0;  // theta
    double shock_angle_rad = 0.0;  // delta
};

// Table 4.1's three configurations (w = 2 m, l = 5 m, n = 0.5).
WaveriderParameters table_4_1_configuration(int index);  // 1, 2 or 3

// A problem with the parameters: the offending parameter ("width_m", "length_m", "n",
// "wedge_angle_deg", "shock_angle_deg") and a message with the allowed range.
struct ParameterProblem {
    std::string parameter;
    std::string message;
};
// n in (0, 1]; both angles in (0, 45) deg; theta <= delta (a wedge angle above the shock angle
// has no attached shock; theta = delta is accepted because Table 4.1's configurations 2 and 3
// use it); w, l positive and finite.
std::optional<ParameterProblem> check_parameters(const WaveriderParameters& p);

struct WaveriderMeshOptions {
    int streamwise_stations = 40;  // stations from nose to base
    int spanwise_intervals = 24;   // intervals across the full span, per surface (made even)
    // Station spacing x_i = l (i/N)^clustering: the leading edge y = A x^n has an infinite slope at
    // the nose for n < 1, so stations cluster there to keep the planform error small.
    double clustering = 1.6;
};

// Analytic properties.
double waverider_planform_area(const WaveriderParameters& p);  // Eq. (4.5): w l / (n + 1)
double waverider_volume(const WaveriderParameters& p);         // w l^2 tan(theta) / ((n+1)(n+2))
double waverider_base_area(const WaveriderParameters& p);      // w l tan(theta) / (n + 1)

// Closed, outward-oriented mesh: upper, lower and base parts sharing the leading-edge and base
// vertices (watertight). Throws std::invalid_argument on invalid parameters.
TriangleMesh make_waverider_mesh(const WaveriderParameters& p, const WaveriderMeshOptions& options = {});

}  // namespace aga::aero
