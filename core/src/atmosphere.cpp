#include "aga/atmosphere.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "aga/constants.hpp"

namespace aga {

double GasProperties::gas_constant_j_kg_k() const {
    return molar_mass_kg_mol > 0.0 ? constants::universal_gas_constant / molar_mass_kg_mol : 0.0;
}

GasProperties gas_properties(const std::vector<CompositionEntry>& composition, double gamma) {
    GasProperties g;
    g.ratio_of_specific_heats = gamma;
    g.molar_mass_kg_mol = mean_molar_mass_kg_mol(composition);
    double sum_x = 0.0, sum_xd = 0.0;
    for (const auto& c : composition) {
        if (auto s = species_by_name(c.species)) {
            sum_x += c.mole_fraction;
            sum_xd += c.mole_fraction * s->collision_diameter_angstrom * 1e-10;
        }
    }
    g.collision_diameter_m = sum_x > 0.0 ? sum_xd / sum_x : 0.0;
    return g;
}

namespace {

AtmosphereProperties complete(double rho, double temperature, double pressure, const GasProperties& gas) {
    AtmosphereProperties p;
    p.density_kg_m3 = rho;
    p.temperature_k = temperature;
    const double r_gas = gas.gas_constant_j_kg_k();
    p.pressure_pa = std::isnan(pressure) ? rho * r_gas * temperature : pressure;  // Eq. (3.8)
    p.speed_of_sound_mps = std::sqrt(gas.ratio_of_specific_heats * r_gas * temperature);
    // Eq. (4.1): lambda = m_p / (sqrt(2) pi sigma^2 rho), m_p the mass of one particle.
    const double m_p = gas.molar_mass_kg_mol / constants::avogadro;
    const double sigma = gas.collision_diameter_m;
    p.mean_free_path_m = (rho > 0.0 && sigma > 0.0)
                             ? m_p / (std::sqrt(2.0) * constants::pi * sigma * sigma * rho)
                             : std::numeric_limits<double>::infinity();
    return p;
}

class NoAtmosphere final : public Atmosphere {
public:
    explicit NoAtmosphere(GasProperties gas) : m_gas(gas) {}
    AtmosphereProperties properties(double) const override {
        AtmosphereProperties p;
        p.mean_free_path_m = std::numeric_limits<double>::infinity();
        p.temperature_k = std::numeric_limits<double>::quiet_NaN();
        p.speed_of_sound_mps = std::numeric_limits<double>::quiet_NaN();
        return p;
    }
    double density(double) const override { return 0.0; }
    const GasProperties& gas() const override { return m_gas; }
    std::string name() const override { return "none"; }

private:
    GasProperties m_gas;
};

class ExponentialAtmosphere final : public Atmosphere {
public:
    ExponentialAtmosphere(ExponentialAtmosphereConstants c, double scale, GasProperties gas)
        : m_c(c), m_scale(scale), m_gas(gas) {}
    double density(double h) const override {
        return m_scale * m_c.rho0_kg_m3 * std::exp(-(h - m_c.h0_m) / m_c.scale_height_m);  // Eq. (3.13)
    }
    AtmosphereProperties properties(double h) const override {
        return properties_with_density(h, density(h));
    }
    AtmosphereProperties properties_with_density(double, double rho) const override {
        return complete(rho, m_c.temperature_k, std::numeric_limits<double>::quiet_NaN(), m_gas);
    }
    const GasProperties& gas() const override { return m_gas; }
    std::string name() const override { return "exponential"; }

private:
    ExponentialAtmosphereConstants m_c;
    double m_scale;
    GasProperties m_gas;
};

class TableAtmosphere final : public Atmosphere {
public:
    TableAtmosphere(TabulatedAtmosphere t, double scale, GasProperties gas)
        : m_t(std::move(t)), m_scale(scale), m_gas(gas) {
        for (double r : m_t.density_kg_m3) m_log_rho.push_back(std::log(r));
        for (double p : m_t.pressure_pa) m_log_p.push_back(std::log(p));
    }
    double density(double h) const override {
        const auto [i, f] = locate(h);
        return m_scale * std::exp(m_log_rho[i] + f * (m_log_rho[i + 1] - m_log_rho[i]));
    }
    AtmosphereProperties properties(double h) const override {
        return properties_with_density(h, density(h));
    }
    AtmosphereProperties properties_with_density(double h, double rho) const override {
        const auto [i, f] = locate(h);
        // Temperature is interpolated linearly and held constant outside the table.
        const double fc = std::clamp(f, 0.0, 1.0);
        const double t = m_t.temperature_k[i] + fc * (m_t.temperature_k[i + 1] - m_t.temperature_k[i]);
        double p = std::numeric_limits<double>::quiet_NaN();
        if (!m_log_p.empty()) p = m_scale * std::exp(m_log_p[i] + f * (m_log_p[i + 1] - m_log_p[i]));
        return complete(rho, t, p, m_gas);
    }
    const GasProperties& gas() const override { return m_gas; }
    std::string name() const override { return "tabulated"; }

private:
    // Interval index and fraction. Log-linear interpolation inside the table; outside it, the
    // first/last interval's local scale height extends the profile exponentially.
    std::pair<std::size_t, double> locate(double h) const {
        const auto& a = m_t.altitude_m;
        std::size_t i;
        if (h <= a.front())
            i = 0;
        else if (h >= a.back())
            i = a.size() - 2;
        else
            i = static_cast<std::size_t>(std::upper_bound(a.begin(), a.end(), h) - a.begin()) - 1;
        return {i, (h - a[i]) / (a[i + 1] - a[i])};
    }
    TabulatedAtmosphere m_t;
    double m_scale;
    GasProperties m_gas;
    std::vector<double> m_log_rho, m_log_p;
};

}  // namespace

void check_atmosphere_settings(const AtmosphereSettings& s) {
    if (!(s.density_scale > 0.0) || !std::isfinite(s.density_scale))
        throw std::invalid_argument("density_scale must be a positive number, got " +
                                    std::to_string(s.density_scale));
    switch (s.model) {
        case AtmosphereSettings::Model::none:
            return;
        case AtmosphereSettings::Model::exponential: {
            const auto& c = s.exponential;
            if (!(c.scale_height_m > 0.0)) throw std::invalid_argument("scale_height_m must be positive");
            if (!(c.rho0_kg_m3 >= 0.0)) throw std::invalid_argument("rho0_kg_m3 must be non-negative");
            if (!(c.temperature_k > 0.0)) throw std::invalid_argument("temperature_k must be positive");
            return;
        }
        case AtmosphereSettings::Model::tabulated: {
            const auto& t = s.table;
            if (t.altitude_m.size() < 2)
                throw std::invalid_argument("a tabulated atmosphere needs at least 2 rows");
            if (t.density_kg_m3.size() != t.altitude_m.size() ||
                t.temperature_k.size() != t.altitude_m.size() ||
                (!t.pressure_pa.empty() && t.pressure_pa.size() != t.altitude_m.size()))
                throw std::invalid_argument("tabulated atmosphere columns have different lengths");
            for (std::size_t i = 0; i < t.altitude_m.size(); ++i) {
                if (i && !(t.altitude_m[i] > t.altitude_m[i - 1]))
                    throw std::invalid_argument("altitude_m must increase strictly (row " +
                                                std::to_string(i + 1) + ")");
                if (!(t.density_kg_m3[i] > 0.0))
                    throw std::invalid_argument("density_kg_m3 must be positive (row " +
                                                std::to_string(i + 1) + ")");
                if (!(t.temperature_k[i] > 0.0))
                    throw std::invalid_argument("temperature_k must be positive (row " +
                                                std::to_string(i + 1) + ")");
                if (!t.pressure_pa.empty() && !(t.pressure_pa[i] > 0.0))
                    throw std::invalid_argument("pressure_pa must be positive (row " + std::to_string(i + 1) +
                                                ")");
            }
            return;
        }
    }
    throw std::invalid_argument("unknown atmosphere model");
}

AtmospherePtr make_atmosphere(const AtmosphereSettings& s) {
    check_atmosphere_settings(s);
    switch (s.model) {
        case AtmosphereSettings::Model::none:
            return std::make_shared<NoAtmosphere>(s.gas);
        case AtmosphereSettings::Model::exponential:
            return std::make_shared<ExponentialAtmosphere>(s.exponential, s.density_scale, s.gas);
        case AtmosphereSettings::Model::tabulated:
            return std::make_shared<TableAtmosphere>(s.table, s.density_scale, s.gas);
    }
    throw std::invalid_argument("unknown atmosphere model");
}

namespace {

// The CSV reader behind both parsers: the columns named in `c` (pressure_pa as well when `pressure`
// is not empty), with the checks `c` asks for.
TabulatedAtmosphere parse_csv(const std::string& text, const ProfileColumns& c, const std::string& pressure,
                              bool check_rows) {
    std::istringstream in(text);
    std::string line;
    std::vector<std::string> header;
    TabulatedAtmosphere t;
    int col_h = -1, col_rho = -1, col_t = -1, col_p = -1;
    std::size_t line_no = 0;
    auto split = [](const std::string& l) {
        std::vector<std::string> out;
        std::string cell;
        std::istringstream ls(l);
        while (std::getline(ls, cell, ',')) {
            const auto b = cell.find_first_not_of(" \t\r");
            const auto e = cell.find_last_not_of(" \t\r");
            out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
        }
        return out;
    };
    while (std::getline(in, line)) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") == std::string::npos ||
            line[line.find_first_not_of(" \t")] == '#')
            continue;
        auto cells = split(line);
        if (header.empty()) {
            header = cells;
            for (std::size_t i = 0; i < header.size(); ++i) {
                if (header[i] == c.altitude)
                    col_h = static_cast<int>(i);
                else if (header[i] == c.density)
                    col_rho = static_cast<int>(i);
                else if (!c.temperature.empty() && header[i] == c.temperature)
                    col_t = static_cast<int>(i);
                else if (!pressure.empty() && header[i] == pressure)
                    col_p = static_cast<int>(i);
            }
            if (col_h < 0) throw std::invalid_argument("tabulated atmosphere: missing column " + c.altitude);
            if (col_rho < 0) throw std::invalid_argument("tabulated atmosphere: missing column " + c.density);
            if (col_t < 0 && c.temperature_required)
                throw std::invalid_argument("tabulated atmosphere: missing column " + c.temperature);
            continue;
        }
        if (cells.size() < header.size())
            throw std::invalid_argument("tabulated atmosphere: line " + std::to_string(line_no) + " has " +
                                        std::to_string(cells.size()) + " cells, the header has " +
                                        std::to_string(header.size()));
        auto num = [&](int col) {
            try {
                std::size_t pos = 0;
                const double v = std::stod(cells[static_cast<std::size_t>(col)], &pos);
                if (pos != cells[static_cast<std::size_t>(col)].size() || !std::isfinite(v))
                    throw std::invalid_argument("");
                return v;
            } catch (const std::exception&) {
                throw std::invalid_argument("tabulated atmosphere: line " + std::to_string(line_no) +
                                            ", column " + header[static_cast<std::size_t>(col)] +
                                            ": not a number");
            }
        };
        if (check_rows && c.max_rows > 0 && t.altitude_m.size() == c.max_rows)
            throw std::invalid_argument("tabulated atmosphere: more than " + std::to_string(c.max_rows) +
                                        " rows (line " + std::to_string(line_no) + ")");
        const double h = num(col_h) * c.altitude_scale_m;
        if (check_rows && !t.altitude_m.empty() && !(h > t.altitude_m.back()))
            throw std::invalid_argument("tabulated atmosphere: line " + std::to_string(line_no) +
                                        ", column " + c.altitude +
                                        ": the altitude must increase from row to row");
        t.altitude_m.push_back(h);
        t.density_kg_m3.push_back(num(col_rho));
        if (col_t >= 0) t.temperature_k.push_back(num(col_t));
        if (col_p >= 0) t.pressure_pa.push_back(num(col_p));
    }
    return t;
}

}  // namespace

TabulatedAtmosphere parse_tabulated_atmosphere_csv(const std::string& text) {
    ProfileColumns c;
    c.temperature_required = true;
    return parse_csv(text, c, "pressure_pa", false);
}

TabulatedAtmosphere parse_density_profile_csv(const std::string& text, const ProfileColumns& c) {
    if (c.altitude.empty() || c.density.empty() || !(c.altitude_scale_m > 0.0))
        throw std::invalid_argument(
            "density profile: altitude and density columns and a positive unit needed");
    return parse_csv(text, c, "", true);
}

}  // namespace aga
