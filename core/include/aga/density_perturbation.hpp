#pragma once
// Density perturbations correlated in altitude: a first-order Gauss-Markov process in altitude,
//   x(h + dh) = phi x(h) + sigma sqrt(1 - phi^2) w,  phi = exp(-dh / L),  w ~ N(0, 1),
// stationary with variance sigma^2 and autocorrelation exp(-|dh| / L), the form reference
// atmospheres give their density dispersions in (a standard deviation and a correlation length).
// The density of the perturbed atmosphere is rho(h) (1 + x(h)), x interpolated linearly between
// the grid points and held beyond them, the factor kept at 0.05 or more.

#include <random>
#include <vector>

#include "aga/atmosphere.hpp"

namespace aga {

// One altitude band of a banded process: sigma and L from the band below's top (0 for the first)
// up to `top_m` (the last band reaches the grid's top whatever its own).
struct GaussMarkovBand {
    double top_m = 0.0;
    double sigma = 0.0;
    double correlation_length_m = 0.0;
};

struct GaussMarkovDensitySettings {
    double sigma = 0.0;                 // relative, 1 sigma
    double correlation_length_m = 0.0;  // L > 0
    double step_m = 0.0;                // grid spacing > 0
    double top_m = 0.0;                 // the grid covers [0, top_m]
    // When not empty, a sigma and L per band instead of the two above: a unit-variance process
    // z(h + dh) = phi(h) z(h) + sqrt(1 - phi(h)^2) w with phi(h) = exp(-dh / L(h)) scaled by
    // x(h) = sigma(h) z(h), so each band has its own variance sigma^2 and, inside it, the
    // autocorrelation exp(-|dh| / L). Tops strictly increasing.
    std::vector<GaussMarkovBand> bands;
};

// The process on the grid h_k = k step_m, k = 0 .. ceil(top/step), drawn from `rng` (the first
// point from the stationary distribution, then upward). Throws std::invalid_argument for settings
// out of range.
std::vector<double> gauss_markov_profile(const GaussMarkovDensitySettings& s, std::mt19937_64& rng);

// `inner` with its density multiplied by max(0.05, 1 + x(h)) (x: `relative` on the grid of `step_m`).
AtmospherePtr perturbed_atmosphere(AtmospherePtr inner, double step_m, std::vector<double> relative);

}  // namespace aga
