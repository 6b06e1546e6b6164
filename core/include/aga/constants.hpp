#pragma once
// Physical constants used across the models, with their sources.

#include <numbers>

namespace aga::constants {

inline constexpr double pi = std::numbers::pi;
inline constexpr double deg = pi / 180.0;  // radians per degree

// Obliquity of the ecliptic of J2000 as SPICE's ECLIPJ2000 uses it (IAU 1976, 84381.448"); the
// ephemeris' frame table and the patching (ecliptic elements) both use these.
inline constexpr double obliquity_j2000_arcsec = 84381.448;
inline constexpr double obliquity_j2000_rad = obliquity_j2000_arcsec / 3600.0 * pi / 180.0;

// Standard gravity for the g-load, Eq. (2.26) of the seed (g0 = 9.81 m/s^2 as written there).
inline constexpr double g0 = 9.81;

// Universal gas constant, Section 3.2.1 of the seed (8.3145 J/K/mol); CODATA 2018 8.314462618.
inline constexpr double universal_gas_constant = 8.314462618;
inline constexpr double avogadro = 6.02214076e23;  // 1/mol, SI 2019 exact
inline constexpr double boltzmann = 1.380649e-23;  // J/K, SI 2019 exact
inline constexpr double standard_atmosphere_pa = 101325.0;

inline constexpr double seconds_per_day = 86400.0;

}  // namespace aga::constants
