#pragma once
// Atmospheres of Section 3.2: none, exponential (Eq. 3.13) and tabulated (the seed's
// tabulatedAtmosphereFile). Each gives density, temperature, pressure and the gas properties
// needed for Mach and Knudsen numbers.

#include <memory>
#include <string>
#include <vector>

#include "aga/body.hpp"

namespace aga {

struct AtmosphereProperties {
    double density_kg_m3 = 0.0;
    double temperature_k = 0.0;
    double pressure_pa = 0.0;
    double speed_of_sound_mps = 0.0;
    double mean_free_path_m = 0.0;  // numerator of Eq. (4.1); +inf in vacuum
};

// The gas: mean molar mass, mean collision diameter, ratio of specific heats.
struct GasProperties {
    double molar_mass_kg_mol = 0.0;
    double collision_diameter_m = 0.0;
    double ratio_of_specific_heats = 1.4;
    double gas_constant_j_kg_k() const;  // Eq. (3.9)
    bool operator==(const GasProperties&) const = default;
};

GasProperties gas_properties(const std::vector<CompositionEntry>& composition,
                             double ratio_of_specific_heats);

class Atmosphere {
public:
    virtual ~Atmosphere() = default;
    virtual AtmosphereProperties properties(double altitude_m) const = 0;
    // The same, given density(altitude_m) already computed (the equations of motion have it):
    // the result is properties(altitude_m) bit for bit, without computing the density again.
    virtual AtmosphereProperties properties_with_density(double altitude_m, double density_kg_m3) const {
        (void)density_kg_m3;
        return properties(altitude_m);
    }
    // Density only (the hot path of the equations of motion).
    virtual double density(double altitude_m) const = 0;
    virtual const GasProperties& gas() const = 0;
    virtual std::string name() const = 0;
};

using AtmospherePtr = std::shared_ptr<const Atmosphere>;

struct TabulatedAtmosphere {
    std::vector<double> altitude_m;     // strictly increasing
    std::vector<double> density_kg_m3;  // > 0
    std::vector<double> temperature_k;  // > 0
    std::vector<double> pressure_pa;    // optional: empty -> p = rho R T, Eq. (3.8)
    bool operator==(const TabulatedAtmosphere&) const = default;
};

struct AtmosphereSettings {
    enum class Model { none, exponential, tabulated } model = Model::exponential;
    ExponentialAtmosphereConstants exponential;  // filled from the body by default
    TabulatedAtmosphere table;
    double density_scale = 1.0;  // dispersion factor on the density
    GasProperties gas;
    bool operator==(const AtmosphereSettings&) const = default;
};

// Throws std::invalid_argument naming the offending value for inconsistent settings.
void check_atmosphere_settings(const AtmosphereSettings& settings);
// check_atmosphere_settings, then the model.
AtmospherePtr make_atmosphere(const AtmosphereSettings& settings);

// Parses CSV with a header naming altitude_m, density_kg_m3, temperature_k and optionally
// pressure_pa (any order, '#' comments). Throws std::invalid_argument naming the missing column
// or bad line.
TabulatedAtmosphere parse_tabulated_atmosphere_csv(const std::string& text);

// The columns of a density profile exported by another tool (docs/guidance.md, "Density profiles
// from tables"): header names, the altitude column's unit in metres, and a row limit.
struct ProfileColumns {
    std::string altitude = "altitude_m", density = "density_kg_m3";
    std::string temperature = "temperature_k";  // empty: none; `temperature_k` is then left empty
    double altitude_scale_m = 1.0;              // metres per unit of the altitude column (km: 1000)
    std::size_t max_rows = 0;                   // 0: no limit
    bool temperature_required = false;          // a missing temperature column is an error
};

// Parses CSV with a header naming the columns of `c` (any order, other columns ignored, '#'
// comments). Throws std::invalid_argument naming the missing column, a bad line (a cell that is
// not a finite number), too many rows, or an altitude that does not increase (with its line).
TabulatedAtmosphere parse_density_profile_csv(const std::string& text, const ProfileColumns& c);

}  // namespace aga
