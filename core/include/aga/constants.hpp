#pragma once
// Physical constants used across the models, with their sources.

namespace aga::constants {

inline constexpr double pi = 3.14159265358979323846;
inline constexpr double deg = pi / 180.0;  // radians per degree

// Standard gravity for the g-load, Eq. (2.26) of the seed (g0 = 9.81 m/s^2 as written there).
inline constexpr double g0 = 9.81;

// Universal gas constant, Section 3.2.1 of the seed (8.3145 J/K/mol); CODATA 2018 8.314462618.
inline constexpr double universal_gas_constant = 8.314462618;
inline constexpr double avogadro = 6.02214076e23;  // 1/mol, SI 2019 exact
inline constexpr double boltzmann = 1.380649e-23;  // J/K, SI 2019 exact
inline constexpr double standard_atmosphere_pa = 101325.0;

inline constexpr double seconds_per_day = 86400.0;

}  // namespace aga::constants
