#pragma once
// Built-in ephemeris (no kernels): ERFA's eraPlan94 (Simon et al. 1994 analytical theory, planets
// 1..8 heliocentric, valid 1000-3000 AD), eraEpv00 (Earth heliocentric and barycentric, hence the
// Sun wrt the SSB) and eraMoon98 (geocentric Moon). Output J2000 equatorial, SI units.
#include <Eigen/Dense>
#include <optional>

namespace aga::ephemeris {

/// Bodies the built-in ephemeris knows: 0, 1..8 (barycentres), 10, 199..899 (served by their
/// system barycentre, an approximation within the theory's own error), 3, 399, 301.
bool builtin_knows(int body);

/// Heliocentric state of `body` at `et` (TDB s past J2000), J2000 equatorial, m and m/s.
/// Throws CoverageError outside 1000-3000 AD and UnknownBodyError for a body it lacks.
void builtin_heliocentric_state(int body, double et, Eigen::Vector3d& position_m,
                                Eigen::Vector3d& velocity_mps);

}  // namespace aga::ephemeris
