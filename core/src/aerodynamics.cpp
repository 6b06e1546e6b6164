#include "aga/aerodynamics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace aga {

namespace {

class ConstantAerodynamics final : public AerodynamicModel {
public:
    ConstantAerodynamics(double cl, double cd, double cs) : m_c{cl, cd, cs} {}
    AeroCoefficients coefficients(double, double, const FlowConditions&) const override { return m_c; }
    bool reads_flow_conditions() const override { return false; }
    std::string name() const override { return "constant"; }

private:
    AeroCoefficients m_c;
};

// Index and fraction of x in a strictly increasing grid, clamped to the grid.
std::pair<std::size_t, double> bracket(const std::vector<double>& g, double x) {
    if (g.size() == 1 || x <= g.front()) return {0, 0.0};
    if (x >= g.back()) return {g.size() - 2, 1.0};
    const std::size_t i = static_cast<std::size_t>(std::upper_bound(g.begin(), g.end(), x) - g.begin()) - 1;
    return {i, (x - g[i]) / (g[i + 1] - g[i])};
}

class TableAerodynamics final : public AerodynamicModel {
public:
    explicit TableAerodynamics(AeroTable t) : m_t(std::move(t)) {
        check_aero_table(m_t);
        m_alpha_max_ld = table_alpha_at_max_lift_to_drag_rad(m_t);
    }
    AeroCoefficients coefficients(double alpha, double, const FlowConditions& flow) const override {
        const std::size_t nm = std::max<std::size_t>(1, m_t.mach.size());
        // Plain variables, not a structured binding: the lambda below captures them, which
        // clang before 16 refuses (the fuzz builds use Debian's clang 14).
        std::size_t i = 0;
        double fa = 0.0;
        std::tie(i, fa) = bracket(m_t.alpha_rad, alpha);
        std::size_t j = 0;
        double fm = 0.0;
        if (m_t.mach.size() > 1)
            std::tie(j, fm) = bracket(m_t.mach, std::isfinite(flow.mach) ? flow.mach : m_t.mach.back());
        const std::size_t i1 = std::min(i + 1, m_t.alpha_rad.size() - 1);
        const std::size_t j1 = std::min(j + 1, nm - 1);
        auto bilinear = [&](const std::vector<double>& g) {
            if (g.empty()) return 0.0;
            const double a = g[i * nm + j] + fm * (g[i * nm + j1] - g[i * nm + j]);
            const double b = g[i1 * nm + j] + fm * (g[i1 * nm + j1] - g[i1 * nm + j]);
            return a + fa * (b - a);
        };
        return {bilinear(m_t.cl), bilinear(m_t.cd), bilinear(m_t.cs)};
    }
    std::optional<double> alpha_at_max_lift_to_drag_rad() const override { return m_alpha_max_ld; }
    // Only the Mach axis reads the flow (coefficients() above).
    bool reads_flow_conditions() const override { return m_t.mach.size() > 1; }
    std::string name() const override { return "table"; }

private:
    AeroTable m_t;
    double m_alpha_max_ld = 0.0;
};

}  // namespace

void check_aero_table(const AeroTable& t) {
    const std::size_t na = t.alpha_rad.size();
    const std::size_t nm = std::max<std::size_t>(1, t.mach.size());
    if (na == 0) throw std::invalid_argument("aerodynamic table: no angle-of-attack rows");
    auto increasing = [](const std::vector<double>& v) {
        for (std::size_t i = 1; i < v.size(); ++i)
            if (!(v[i] > v[i - 1])) return false;
        return true;
    };
    if (!increasing(t.alpha_rad))
        throw std::invalid_argument("aerodynamic table: angle of attack must increase strictly");
    if (!increasing(t.mach)) throw std::invalid_argument("aerodynamic table: Mach must increase strictly");
    if (t.cl.size() != na * nm || t.cd.size() != na * nm || (!t.cs.empty() && t.cs.size() != na * nm))
        throw std::invalid_argument(
            "aerodynamic table: coefficient grids do not match the alpha x Mach grid");
}

double table_alpha_at_max_lift_to_drag_rad(const AeroTable& t) {
    check_aero_table(t);
    // Maximum L/D on the grid nodes of the highest Mach column.
    const std::size_t na = t.alpha_rad.size();
    const std::size_t nm = std::max<std::size_t>(1, t.mach.size());
    const std::size_t j = nm - 1;
    std::size_t best = 0;
    auto ld = [&](std::size_t i) {
        return t.cd[i * nm + j] > 0 ? t.cl[i * nm + j] / t.cd[i * nm + j] : -1e300;
    };
    for (std::size_t i = 1; i < na; ++i)
        if (ld(i) > ld(best)) best = i;
    return t.alpha_rad[best];
}

AerodynamicModelPtr make_constant_aerodynamics(double cl, double cd, double cs) {
    if (!std::isfinite(cl) || !std::isfinite(cd) || !std::isfinite(cs))
        throw std::invalid_argument("aerodynamic coefficients must be finite");
    if (cd < 0.0) throw std::invalid_argument("cd must be non-negative");
    return std::make_shared<ConstantAerodynamics>(cl, cd, cs);
}

AerodynamicModelPtr make_table_aerodynamics(AeroTable table) {
    return std::make_shared<TableAerodynamics>(std::move(table));
}

}  // namespace aga
