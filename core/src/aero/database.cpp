#include "aga/aero/database.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <numbers>
#include <sstream>

namespace aga::aero {

namespace {

constexpr double rad_per_deg = std::numbers::pi / 180.0;

// Bracket of v in the ascending grid g: index i and weight t in [0, 1] between g[i] and g[i+1].
struct Bracket {
    std::size_t i = 0;
    double t = 0.0;
    bool clamped = false;
};

Bracket bracket(const std::vector<double>& g, double v) {
    Bracket b;
    if (g.size() == 1) {
        b.clamped = v != g.front();
        return b;
    }
    if (!(v >= g.front())) {  // also catches NaN
        b.clamped = true;
        return b;
    }
    if (v >= g.back()) {
        b.clamped = v > g.back();
        b.i = g.size() - 2;
        b.t = 1.0;
        return b;
    }
    const auto it = std::upper_bound(g.begin(), g.end(), v);
    b.i = static_cast<std::size_t>(it - g.begin()) - 1;
    b.t = (v - g[b.i]) / (g[b.i + 1] - g[b.i]);
    return b;
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return "";
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) out.push_back(trim(cell));
    if (!line.empty() && line.back() == ',') out.emplace_back();
    return out;
}

}  // namespace

const char* axis_column_name(DatabaseAxis axis) {
    switch (axis) {
        case DatabaseAxis::mach:
            return "mach";
        case DatabaseAxis::speed_ratio:
            return "speed_ratio";
        case DatabaseAxis::velocity_mps:
            return "velocity_mps";
    }
    return "mach";
}

void AeroDatabase::check() const {
    if (alpha_rad.empty() || x.empty()) throw std::invalid_argument("aerodynamic database: empty grid");
    for (std::size_t i = 1; i < alpha_rad.size(); ++i)
        if (!(alpha_rad[i] > alpha_rad[i - 1]))
            throw std::invalid_argument("aerodynamic database: alpha grid not ascending");
    for (std::size_t i = 1; i < x.size(); ++i)
        if (!(x[i] > x[i - 1])) throw std::invalid_argument("aerodynamic database: flow grid not ascending");
    const std::size_t n = alpha_rad.size() * x.size();
    if (cl.size() != n || cd.size() != n || (!cs.empty() && cs.size() != n))
        throw std::invalid_argument("aerodynamic database: coefficient arrays do not match the grid");
}

AeroStencil AeroDatabase::stencil(double alpha, double xv) const {
    const Bracket ba = bracket(alpha_rad, alpha);
    const Bracket bx = bracket(x, xv);
    const std::size_t ia1 = alpha_rad.size() > 1 ? ba.i + 1 : ba.i;
    const std::size_t ix1 = x.size() > 1 ? bx.i + 1 : bx.i;
    AeroStencil s;
    s.w00 = (1 - ba.t) * (1 - bx.t);
    s.w01 = (1 - ba.t) * bx.t;
    s.w10 = ba.t * (1 - bx.t);
    s.w11 = ba.t * bx.t;
    s.k00 = index(ba.i, bx.i);
    s.k01 = index(ba.i, ix1);
    s.k10 = index(ia1, bx.i);
    s.k11 = index(ia1, ix1);
    s.clamped = ba.clamped || bx.clamped;
    return s;
}

AeroLookup AeroDatabase::interpolate(const AeroStencil& s) const {
    auto mix = [&](const std::vector<double>& v) {
        return s.w00 * v[s.k00] + s.w01 * v[s.k01] + s.w10 * v[s.k10] + s.w11 * v[s.k11];
    };
    AeroLookup out;
    out.coefficients.cl = mix(cl);
    out.coefficients.cd = mix(cd);
    out.coefficients.cs = cs.empty() ? 0.0 : mix(cs);
    out.clamped = s.clamped;
    return out;
}

void write_database_csv(std::ostream& os, const AeroDatabase& db) {
    db.check();
    os << std::setprecision(15);
    os << "# aga aerodynamic database (angles in degrees, coefficients in the aerodynamic frame, beta = 0)\n";
    os << "# regime: " << db.regime << '\n';
    if (db.reference_area_m2 > 0.0) os << "# reference_area_m2: " << db.reference_area_m2 << '\n';
    os << "alpha_deg," << axis_column_name(db.axis) << ",cl,cd,cs\n";
    for (std::size_t i = 0; i < db.alpha_rad.size(); ++i)
        for (std::size_t j = 0; j < db.x.size(); ++j) {
            const std::size_t k = db.index(i, j);
            os << db.alpha_rad[i] / rad_per_deg << ',' << db.x[j] << ',' << db.cl[k] << ',' << db.cd[k] << ','
               << (db.cs.empty() ? 0.0 : db.cs[k]) << '\n';
        }
}

AeroDatabase read_database_csv(std::istream& is) {
    AeroDatabase db;
    std::string line;
    std::vector<std::string> header;
    int line_no = 0;
    int c_alpha = -1, c_x = -1, c_cl = -1, c_cd = -1, c_cs = -1;
    // Points keyed by the values as written so that a row-order-free file still forms a grid.
    std::map<std::pair<double, double>, AeroCoefficients> points;
    while (std::getline(is, line)) {
        ++line_no;
        const std::string t = trim(line);
        if (t.empty()) continue;
        if (t[0] == '#') {
            const auto colon = t.find(':');
            if (colon != std::string::npos) {
                const std::string key = trim(t.substr(1, colon - 1));
                const std::string value = trim(t.substr(colon + 1));
                if (key == "regime") db.regime = value;
                if (key == "reference_area_m2") {
                    try {
                        db.reference_area_m2 = std::stod(value);
                    } catch (const std::exception&) {
                        throw DatabaseFormatError(
                            "reference_area_m2",
                            "line " + std::to_string(line_no) + ": reference_area_m2 is not a number");
                    }
                }
            }
            continue;
        }
        if (header.empty()) {
            header = split_csv(t);
            for (std::size_t k = 0; k < header.size(); ++k) {
                const std::string& h = header[k];
                const int ki = static_cast<int>(k);
                if (h == "alpha_deg")
                    c_alpha = ki;
                else if (h == "mach") {
                    c_x = ki;
                    db.axis = DatabaseAxis::mach;
                } else if (h == "speed_ratio") {
                    c_x = ki;
                    db.axis = DatabaseAxis::speed_ratio;
                } else if (h == "velocity_mps") {
                    c_x = ki;
                    db.axis = DatabaseAxis::velocity_mps;
                } else if (h == "cl")
                    c_cl = ki;
                else if (h == "cd")
                    c_cd = ki;
                else if (h == "cs")
                    c_cs = ki;
            }
            if (c_alpha < 0) throw DatabaseFormatError("alpha_deg", "the database has no 'alpha_deg' column");
            if (c_x < 0)
                throw DatabaseFormatError(
                    "mach", "the database has no flow column ('mach', 'speed_ratio' or 'velocity_mps')");
            if (c_cl < 0) throw DatabaseFormatError("cl", "the database has no 'cl' column");
            if (c_cd < 0) throw DatabaseFormatError("cd", "the database has no 'cd' column");
            continue;
        }
        const auto cells = split_csv(t);
        auto number = [&](int c, const char* name) {
            if (c >= static_cast<int>(cells.size()) || cells[static_cast<std::size_t>(c)].empty())
                throw DatabaseFormatError(
                    name, "line " + std::to_string(line_no) + ": missing value in column '" + name + "'");
            try {
                std::size_t used = 0;
                const double v = std::stod(cells[static_cast<std::size_t>(c)], &used);
                if (used != cells[static_cast<std::size_t>(c)].size() || !std::isfinite(v))
                    throw std::invalid_argument("");
                return v;
            } catch (const std::exception&) {
                throw DatabaseFormatError(name, "line " + std::to_string(line_no) + ": column '" + name +
                                                    "' is not a finite number");
            }
        };
        const double a = number(c_alpha, "alpha_deg");
        const double xv = number(c_x, axis_column_name(db.axis));
        AeroCoefficients c{number(c_cl, "cl"), number(c_cd, "cd"), c_cs >= 0 ? number(c_cs, "cs") : 0.0};
        if (!points.emplace(std::make_pair(a, xv), c).second)
            throw DatabaseFormatError("alpha_deg",
                                      "line " + std::to_string(line_no) + ": the grid point appears twice");
    }
    if (header.empty()) throw DatabaseFormatError("alpha_deg", "the database file has no header line");
    if (points.empty()) throw DatabaseFormatError("alpha_deg", "the database file has no rows");
    std::vector<double> alphas, xs;
    for (const auto& [k, c] : points) {
        alphas.push_back(k.first);
        xs.push_back(k.second);
    }
    std::sort(alphas.begin(), alphas.end());
    alphas.erase(std::unique(alphas.begin(), alphas.end()), alphas.end());
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    if (alphas.size() * xs.size() != points.size())
        throw DatabaseFormatError(
            "alpha_deg", "the rows do not form a full grid: " + std::to_string(alphas.size()) + " angles x " +
                             std::to_string(xs.size()) + " flow values need " +
                             std::to_string(alphas.size() * xs.size()) + " rows, the file has " +
                             std::to_string(points.size()));
    db.x = xs;
    for (double a : alphas) db.alpha_rad.push_back(a * rad_per_deg);
    const std::size_t n = alphas.size() * xs.size();
    db.cl.resize(n);
    db.cd.resize(n);
    db.cs.resize(n);
    for (std::size_t i = 0; i < alphas.size(); ++i)
        for (std::size_t j = 0; j < xs.size(); ++j) {
            const auto& c = points.at({alphas[i], xs[j]});
            const std::size_t k = db.index(i, j);
            db.cl[k] = c.cl;
            db.cd[k] = c.cd;
            db.cs[k] = c.cs;
        }
    return db;
}

MaxLiftToDrag max_lift_to_drag(const AeroDatabase& db, double x_value) {
    return max_lift_to_drag(db.alpha_rad, x_value, [&](double a, double x) { return db.lookup(a, x); });
}

}  // namespace aga::aero
