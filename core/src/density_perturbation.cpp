#include "aga/density_perturbation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace aga {

namespace {

std::vector<double> banded_profile(const GaussMarkovDensitySettings& s, std::size_t n, std::mt19937_64& rng) {
    for (std::size_t b = 0; b < s.bands.size(); ++b) {
        const GaussMarkovBand& band = s.bands[b];
        if (!(band.sigma >= 0.0) || !(band.correlation_length_m > 0.0) ||
            !std::isfinite(band.sigma + band.correlation_length_m + band.top_m) ||
            (b > 0 && !(band.top_m > s.bands[b - 1].top_m)))
            throw std::invalid_argument(
                "Gauss-Markov density perturbation: each band's sigma >= 0, correlation length > 0, "
                "tops increasing");
    }
    // The band of altitude h: the first whose top lies above it, else the last.
    std::size_t b = 0;
    const auto band_at = [&](double h) -> const GaussMarkovBand& {
        while (b + 1 < s.bands.size() && h >= s.bands[b].top_m) ++b;
        return s.bands[b];
    };
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<double> x(n);
    double z = normal(rng);
    x[0] = band_at(0.0).sigma * z;
    for (std::size_t k = 1; k < n; ++k) {
        const GaussMarkovBand& band = band_at(static_cast<double>(k) * s.step_m);
        const double phi = std::exp(-s.step_m / band.correlation_length_m);
        z = phi * z + std::sqrt(1.0 - phi * phi) * normal(rng);
        x[k] = band.sigma * z;
    }
    return x;
}

}  // namespace

std::vector<double> gauss_markov_profile(const GaussMarkovDensitySettings& s, std::mt19937_64& rng) {
    const bool one_band_ok = !s.bands.empty() || (s.sigma >= 0.0 && s.correlation_length_m > 0.0 &&
                                                  std::isfinite(s.sigma + s.correlation_length_m));
    if (!one_band_ok || !(s.step_m > 0.0) || !(s.top_m > 0.0) || !std::isfinite(s.step_m + s.top_m))
        throw std::invalid_argument(
            "Gauss-Markov density perturbation: sigma >= 0, correlation length, step "
            "and top > 0 and finite");
    const std::size_t n = static_cast<std::size_t>(std::ceil(s.top_m / s.step_m)) + 1;
    if (!s.bands.empty()) return banded_profile(s, n, rng);
    const double phi = std::exp(-s.step_m / s.correlation_length_m);
    const double drive = s.sigma * std::sqrt(1.0 - phi * phi);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<double> x(n);
    x[0] = s.sigma * normal(rng);
    for (std::size_t k = 1; k < n; ++k) x[k] = phi * x[k - 1] + drive * normal(rng);
    return x;
}

namespace {

class PerturbedAtmosphere final : public Atmosphere {
public:
    PerturbedAtmosphere(AtmospherePtr inner, double step_m, std::vector<double> x)
        : m_inner(std::move(inner)), m_step(step_m), m_x(std::move(x)) {}
    double factor(double h) const {
        const double u = std::clamp(h / m_step, 0.0, static_cast<double>(m_x.size() - 1));
        const std::size_t k = std::min(static_cast<std::size_t>(u), m_x.size() - 2);
        const double f = u - static_cast<double>(k);
        return std::max(0.05, 1.0 + m_x[k] + f * (m_x[k + 1] - m_x[k]));
    }
    AtmosphereProperties properties(double h) const override {
        AtmosphereProperties p = m_inner->properties(h);
        const double k = factor(h);
        p.density_kg_m3 *= k;
        p.mean_free_path_m /= k;  // inversely proportional to the density (Eq. 4.1)
        return p;
    }
    double density(double h) const override { return factor(h) * m_inner->density(h); }
    const GasProperties& gas() const override { return m_inner->gas(); }
    std::string name() const override { return m_inner->name() + " with Gauss-Markov density perturbations"; }

private:
    AtmospherePtr m_inner;
    double m_step;
    std::vector<double> m_x;
};

}  // namespace

AtmospherePtr perturbed_atmosphere(AtmospherePtr inner, double step_m, std::vector<double> relative) {
    if (!inner || !(step_m > 0.0) || relative.size() < 2)
        throw std::invalid_argument("perturbed atmosphere: an atmosphere, a step > 0 and at least 2 points");
    return std::make_shared<PerturbedAtmosphere>(std::move(inner), step_m, std::move(relative));
}

}  // namespace aga
