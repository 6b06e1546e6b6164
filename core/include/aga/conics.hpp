#pragma once
// Two-body conics about the central body: energy, hyperbolic excess speed, eccentricity,
// asymptotes, inclination and node relative to the body's equator (the Z axis of the
// planetocentric inertial frame).

#include "aga/frames.hpp"

namespace aga {

struct Conic {
    double energy_j_kg = 0.0;  // V^2/2 - mu/r (the seed's Eq. 9.3 with the sign of B.1 fixed)
    double v_inf_mps = 0.0;    // sqrt(2 energy), NaN when bound
    double eccentricity = 0.0;
    double sma_m = 0.0;  // -mu / (2 energy)
    double periapsis_radius_m = 0.0;
    double inclination_rad = 0.0;
    double raan_rad = 0.0;                 // from +X toward +Y, in [0, 2 pi)
    Vec3 angular_momentum = Vec3::Zero();  // r x v
    Vec3 eccentricity_vector = Vec3::Zero();
    bool hyperbolic() const { return energy_j_kg > 0.0 && eccentricity > 1.0; }
};

Conic conic_from_state(const State& s, double mu);

// Hyperbolic excess speed at infinity of a state moving in the field of a point mass plus the
// zonal J2 term of Eq. (3.4): sqrt(2 (V^2/2 + Phi)) with the potential
//   Phi = -mu / r + mu J2 R^2 (3 z^2 / r^2 - 1) / (2 r^3),
// whose gradient is exactly the J2 acceleration of the equations of motion. Phi is axisymmetric, so
// the inertial energy V^2/2 + Phi is conserved by gravity with J2, and -> V_inf^2/2 as r -> inf:
// this is the V_inf a drag-free pass keeps between its two asymptotes (with j2 = 0 it is the
// osculating conic's). NaN when bound.
double v_inf_at_infinity_mps(const State& s, double mu, double j2, double j2_radius_m);

// Unit vectors of the incoming (t -> -inf) and outgoing (t -> +inf) asymptotic velocities of a
// hyperbola: (+-p + sqrt(e^2 - 1) q) / e with p along the eccentricity vector, q = h x p / |h|.
// Both are NaN for a bound orbit.
Vec3 incoming_asymptote(const Conic& c);
Vec3 outgoing_asymptote(const Conic& c);

// Angle between two vectors, robust for small and near-pi angles (atan2 of cross and dot).
double angle_between(const Vec3& a, const Vec3& b);

}  // namespace aga
