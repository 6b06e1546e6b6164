#include "aga/aero/waverider_aerodynamics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace aga::aero {

namespace {

constexpr double rad_per_deg = std::numbers::pi / 180.0;

std::vector<double> to_rad(const std::vector<double>& deg) {
    std::vector<double> r;
    r.reserve(deg.size());
    for (double d : deg) r.push_back(d * rad_per_deg);
    return r;
}

// The axes and metadata of a table, no values (LazyAeroDatabase fills them).
AeroDatabase grid_only(const std::vector<double>& alpha_deg, const std::vector<double>& xs, double s_ref,
                       DatabaseAxis axis, const std::string& regime) {
    AeroDatabase db;
    db.regime = regime;
    db.axis = axis;
    db.alpha_rad = to_rad(alpha_deg);
    db.x = xs;
    db.reference_area_m2 = s_ref;
    return db;
}

template <class Evaluate>
AeroDatabase tabulate(const std::vector<double>& alpha_deg, const std::vector<double>& xs, double s_ref,
                      DatabaseAxis axis, const std::string& regime, Evaluate&& evaluate,
                      const std::function<void(double)>& progress) {
    AeroDatabase db = grid_only(alpha_deg, xs, s_ref, axis, regime);
    const std::size_t n = db.alpha_rad.size() * xs.size();
    db.cl.resize(n);
    db.cd.resize(n);
    db.cs.resize(n);
    db.check();
    for (std::size_t i = 0; i < db.alpha_rad.size(); ++i) {
        for (std::size_t j = 0; j < xs.size(); ++j) {
            const AeroCoefficients c = evaluate(db.alpha_rad[i], xs[j]);
            const std::size_t k = db.index(i, j);
            db.cl[k] = c.cl;
            db.cd[k] = c.cd;
            db.cs[k] = c.cs;
        }
        if (progress) progress(static_cast<double>(i + 1) / static_cast<double>(db.alpha_rad.size()));
    }
    return db;
}

}  // namespace

DatabaseGrids default_grids() {
    DatabaseGrids g;
    for (int a = -10; a <= 30; ++a) g.alpha_deg.push_back(a);
    g.mach = {1.5,  2.0,  2.5,  3.0,  3.5,  4.0,  5.0,  6.0,  7.0,  8.0,
              10.0, 12.0, 15.0, 18.0, 20.0, 25.0, 30.0, 33.0, 36.0, 40.0};
    g.speed_ratio = {1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0};
    return g;
}

AeroDatabase make_continuum_database(const std::vector<Panel>& panels, double s_ref,
                                     const std::vector<double>& alpha_deg, const std::vector<double>& mach,
                                     const NewtonianSettings& settings,
                                     const std::function<void(double)>& progress) {
    return tabulate(
        alpha_deg, mach, s_ref, DatabaseAxis::mach, "continuum",
        [&](double a, double m) { return newtonian_coefficients(panels, a, 0.0, m, s_ref, settings); },
        progress);
}

AeroDatabase make_free_molecular_database(const std::vector<Panel>& panels, double s_ref,
                                          const std::vector<double>& alpha_deg,
                                          const std::vector<double>& speed_ratio,
                                          const FreeMolecularSettings& settings,
                                          const std::function<void(double)>& progress) {
    return tabulate(
        alpha_deg, speed_ratio, s_ref, DatabaseAxis::speed_ratio, "free_molecular",
        [&](double a, double s) { return free_molecular_coefficients(panels, a, 0.0, s, s_ref, settings); },
        progress);
}

double flow_speed_ratio(const FlowConditions& flow) {
    if (std::isfinite(flow.temperature_k) && flow.temperature_k > 0.0 && flow.gas_constant_j_kg_k > 0.0 &&
        flow.airspeed_mps >= 0.0)
        return flow.airspeed_mps / std::sqrt(2.0 * flow.gas_constant_j_kg_k * flow.temperature_k);
    if (std::isfinite(flow.mach))
        return speed_ratio_from_mach(flow.mach, flow.ratio_of_specific_heats);  // Eq. (4.12)
    return std::numeric_limits<double>::quiet_NaN();
}

double flow_mach(const FlowConditions& flow) {
    if (std::isfinite(flow.mach)) return flow.mach;
    if (std::isfinite(flow.temperature_k) && flow.temperature_k > 0.0 && flow.gas_constant_j_kg_k > 0.0)
        return flow.airspeed_mps /
               std::sqrt(flow.ratio_of_specific_heats * flow.gas_constant_j_kg_k * flow.temperature_k);
    return std::numeric_limits<double>::quiet_NaN();
}

WaveriderAerodynamics::WaveriderAerodynamics(AeroDatabase continuum, AeroDatabase free_molecular,
                                             Properties properties, double bridging_log10_offset,
                                             std::string name)
    : WaveriderAerodynamics(std::make_shared<const LazyAeroDatabase>(std::move(continuum)),
                            std::make_shared<const LazyAeroDatabase>(std::move(free_molecular)), properties,
                            bridging_log10_offset, std::move(name)) {}

WaveriderAerodynamics::WaveriderAerodynamics(Table continuum, Table free_molecular, Properties properties,
                                             double bridging_log10_offset, std::string name)
    : m_continuum(std::move(continuum)),
      m_free_molecular(std::move(free_molecular)),
      m_properties(properties),
      m_bridging_offset(bridging_log10_offset),
      m_knudsen_low(std::pow(10.0, -bridging_log10_offset)),
      m_knudsen_high(std::pow(10.0, 4.0 - bridging_log10_offset)),
      m_name(std::move(name)) {
    if (!m_continuum || !m_free_molecular)
        throw std::invalid_argument("WaveriderAerodynamics: both databases are needed");
    if (!(m_properties.length_m > 0.0))
        throw std::invalid_argument("WaveriderAerodynamics: the length must be positive");
}

WaveriderAerodynamics::Evaluation WaveriderAerodynamics::evaluate(double alpha_rad, double /*beta_rad*/,
                                                                  const FlowConditions& flow) const {
    Evaluation e;
    // A zero or unknown mean free path means the simulator has no rarefaction information:
    // continuum; an infinite one (vacuum) is free molecular.
    const double lambda = flow.mean_free_path_m;
    e.knudsen = std::isnan(lambda) ? 0.0 : knudsen_number(lambda, m_properties.length_m);  // Eq. (4.1)
    // The band edges are compared first so that the continuum and free-molecular parts of a
    // trajectory (most of it) do not pay for the logarithm and the sine.
    e.bridging = !(e.knudsen > m_knudsen_low) ? 0.0
                 : e.knudsen >= m_knudsen_high
                     ? 1.0
                     : bridging_function(e.knudsen, m_bridging_offset);  // Eq. (4.13)
    AeroCoefficients cont{}, free{};
    if (e.bridging < 1.0) {
        // Unknown Mach: the hypersonic end of the grid, where the Newtonian method belongs.
        const AeroDatabase& g = m_continuum->grid();
        double m = g.axis == DatabaseAxis::mach           ? flow_mach(flow)
                   : g.axis == DatabaseAxis::velocity_mps ? flow.airspeed_mps
                                                          : flow_speed_ratio(flow);
        if (std::isnan(m)) m = g.x.back();
        const AeroLookup l = m_continuum->lookup(alpha_rad, m);
        cont = l.coefficients;
        e.continuum_clamped = l.clamped;
    }
    if (e.bridging > 0.0) {
        // A database over velocity (as the seed's SPARTA one) is read at the airspeed itself.
        const AeroDatabase& g = m_free_molecular->grid();
        double s = g.axis == DatabaseAxis::velocity_mps ? flow.airspeed_mps : flow_speed_ratio(flow);
        if (std::isnan(s)) s = g.x.back();
        const AeroLookup l = m_free_molecular->lookup(alpha_rad, s);
        free = l.coefficients;
        e.free_molecular_clamped = l.clamped;
    }
    e.coefficients = e.bridging <= 0.0   ? cont
                     : e.bridging >= 1.0 ? free
                                         : bridge(cont, free, e.bridging);  // Eq. (4.14)
    return e;
}

AeroCoefficients WaveriderAerodynamics::coefficients(double alpha_rad, double beta_rad,
                                                     const FlowConditions& flow) const {
    return evaluate(alpha_rad, beta_rad, flow).coefficients;
}

void WaveriderAerodynamics::complete_tables(const std::function<void(double)>& progress) const {
    const double nc = static_cast<double>(m_continuum->cells());
    const double split = nc / (nc + static_cast<double>(m_free_molecular->cells()));
    m_continuum->complete([&](double f) {
        if (progress) progress(split * f);
    });
    m_free_molecular->complete([&](double f) {
        if (progress) progress(split + (1.0 - split) * f);
    });
}

MaxLiftToDrag refine_max_lift_to_drag(const std::vector<Panel>& panels, double s_ref,
                                      const AeroDatabase& continuum, double mach,
                                      const NewtonianSettings& settings) {
    return refine_max_lift_to_drag(panels, s_ref, continuum.alpha_rad, max_lift_to_drag(continuum, mach),
                                   mach, settings);
}

MaxLiftToDrag refine_max_lift_to_drag(const std::vector<Panel>& panels, double s_ref,
                                      const std::vector<double>& g, const MaxLiftToDrag& coarse, double mach,
                                      const NewtonianSettings& settings) {
    auto ld = [&](double a) {
        const auto c = newtonian_coefficients(panels, a, 0.0, mach, s_ref, settings);
        return c.cd != 0.0 ? c.cl / c.cd : -std::numeric_limits<double>::infinity();
    };
    // Bracket: the grid neighbours of the best node.
    std::size_t best = 0;
    for (std::size_t i = 0; i < g.size(); ++i)
        if (std::abs(g[i] - coarse.alpha_rad) < std::abs(g[best] - coarse.alpha_rad)) best = i;
    double lo = g[best > 0 ? best - 1 : 0], hi = g[std::min(best + 1, g.size() - 1)];
    const double phi = (std::sqrt(5.0) - 1.0) / 2.0;
    double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
    double f1 = ld(x1), f2 = ld(x2);
    for (int it = 0; it < 40 && hi - lo > 1e-7; ++it) {
        if (f1 < f2) {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + phi * (hi - lo);
            f2 = ld(x2);
        } else {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - phi * (hi - lo);
            f1 = ld(x1);
        }
    }
    MaxLiftToDrag out;
    out.alpha_rad = 0.5 * (lo + hi);
    const auto c = newtonian_coefficients(panels, out.alpha_rad, 0.0, mach, s_ref, settings);
    out.cl = c.cl;
    out.cd = c.cd;
    out.lift_to_drag = c.cl / c.cd;
    return out;
}

WaveriderAerodynamicsPtr build_mesh_aerodynamics(const TriangleMesh& mesh, double s_ref, double length_m,
                                                 const WaveriderSettings& settings, const std::string& name,
                                                 const std::function<void(double)>& progress) {
    auto panels = std::make_shared<const std::vector<Panel>>(make_panels(mesh));
    const DatabaseGrids& grids = settings.grids;
    if (grids.alpha_deg.empty() || grids.mach.empty() || grids.speed_ratio.empty())
        throw std::invalid_argument("aerodynamic databases need non-empty alpha, Mach and speed-ratio grids");
    if (!(s_ref > 0.0) || !(length_m > 0.0))
        throw std::invalid_argument("reference area and length must be positive");
    // The cells are what make_continuum_database and make_free_molecular_database tabulate,
    // computed when first read.
    auto cont = std::make_shared<const LazyAeroDatabase>(
        grid_only(grids.alpha_deg, grids.mach, s_ref, DatabaseAxis::mach, "continuum"),
        [panels, s_ref, st = settings.continuum](double a, double m) {
            return newtonian_coefficients(*panels, a, 0.0, m, s_ref, st);
        });
    auto free = std::make_shared<const LazyAeroDatabase>(
        grid_only(grids.alpha_deg, grids.speed_ratio, s_ref, DatabaseAxis::speed_ratio, "free_molecular"),
        [panels, s_ref, st = settings.free_molecular](double a, double s) {
            return free_molecular_coefficients(*panels, a, 0.0, s, s_ref, st);
        });
    WaveriderAerodynamics::Properties props;
    props.reference_area_m2 = s_ref;
    props.volume_m3 = signed_volume(mesh);
    props.length_m = length_m;
    props.panels = panels->size();
    // The grid maximum reads the two highest-Mach columns (one per alpha: the progress unit).
    const double mach = grids.mach.back(), n_alpha = static_cast<double>(grids.alpha_deg.size());
    std::size_t looked_up = 0;
    const MaxLiftToDrag coarse = max_lift_to_drag(cont->grid().alpha_rad, mach, [&](double a, double x) {
        if (progress) progress(0.9 * std::min(1.0, static_cast<double>(looked_up++) / n_alpha));
        return cont->lookup(a, x);
    });
    const MaxLiftToDrag best =
        refine_max_lift_to_drag(*panels, s_ref, cont->grid().alpha_rad, coarse, mach, settings.continuum);
    props.max_lift_to_drag = best.lift_to_drag;
    props.alpha_at_max_lift_to_drag_rad = best.alpha_rad;
    props.cl_at_max_lift_to_drag = best.cl;
    props.cd_at_max_lift_to_drag = best.cd;
    if (progress) progress(1.0);
    return std::make_shared<const WaveriderAerodynamics>(std::move(cont), std::move(free), props,
                                                         settings.bridging_log10_offset, name);
}

WaveriderAerodynamicsPtr build_waverider_aerodynamics(const WaveriderSettings& settings,
                                                      const std::function<void(double)>& progress) {
    const TriangleMesh mesh = make_waverider_mesh(settings.geometry, settings.mesh);
    char name[160];
    std::snprintf(name, sizeof name, "waverider(w=%g m, l=%g m, n=%g, theta=%g deg, delta=%g deg)",
                  settings.geometry.width_m, settings.geometry.length_m, settings.geometry.n,
                  settings.geometry.wedge_angle_rad / rad_per_deg,
                  settings.geometry.shock_angle_rad / rad_per_deg);
    // Eq. (4.5) for the reference area; the vehicle length for Kn (Eq. 4.1).
    return build_mesh_aerodynamics(mesh, waverider_planform_area(settings.geometry),
                                   settings.geometry.length_m, settings, name, progress);
}

WaveriderAerodynamicsPtr assemble_aerodynamics(AeroDatabase continuum, AeroDatabase free_molecular,
                                               WaveriderAerodynamics::Properties props,
                                               double bridging_log10_offset, const std::string& name) {
    continuum.check();
    free_molecular.check();
    return assemble_aerodynamics(std::make_shared<const LazyAeroDatabase>(std::move(continuum)),
                                 std::make_shared<const LazyAeroDatabase>(std::move(free_molecular)), props,
                                 bridging_log10_offset, name);
}

WaveriderAerodynamicsPtr assemble_aerodynamics(WaveriderAerodynamics::Table continuum,
                                               WaveriderAerodynamics::Table free_molecular,
                                               WaveriderAerodynamics::Properties props,
                                               double bridging_log10_offset, const std::string& name) {
    if (!continuum || !free_molecular)
        throw std::invalid_argument("assemble_aerodynamics: a database is missing");
    const MaxLiftToDrag best = max_lift_to_drag(continuum->grid().alpha_rad, continuum->grid().x.back(),
                                                [&](double a, double x) { return continuum->lookup(a, x); });
    props.max_lift_to_drag = best.lift_to_drag;
    props.alpha_at_max_lift_to_drag_rad = best.alpha_rad;
    props.cl_at_max_lift_to_drag = best.cl;
    props.cd_at_max_lift_to_drag = best.cd;
    return std::make_shared<const WaveriderAerodynamics>(std::move(continuum), std::move(free_molecular),
                                                         props, bridging_log10_offset, name);
}

std::string WaveriderCache::key(const WaveriderSettings& s) {
    std::ostringstream os;
    os.precision(17);
    const auto& g = s.geometry;
    os << g.width_m << ',' << g.length_m << ',' << g.n << ',' << g.wedge_angle_rad << ',' << g.shock_angle_rad
       << '|' << s.mesh.streamwise_stations << ',' << s.mesh.spanwise_intervals << ',' << s.mesh.clustering
       << '|' << s.continuum.gamma << ',' << s.continuum.base_pressure << ','
       << s.continuum.skin_friction_coefficient << '|' << s.free_molecular.sigma_n << ','
       << s.free_molecular.sigma_t << ',' << s.free_molecular.wall_to_freestream_temperature << ','
       << s.free_molecular.shadow_lee_panels << '|' << s.bridging_log10_offset;
    for (const auto* v : {&s.grids.alpha_deg, &s.grids.mach, &s.grids.speed_ratio}) {
        os << '|';
        for (double x : *v) os << x << ',';
    }
    return os.str();
}

WaveriderAerodynamicsPtr WaveriderCache::get_or_build(const WaveriderSettings& settings,
                                                      const std::function<void(double)>& progress) {
    const auto model =
        get_or_build(key(settings), [&] { return build_waverider_aerodynamics(settings, progress); });
    if (progress) progress(1.0);
    return model;
}

bool WaveriderCache::contains(const std::string& k) const {
    std::lock_guard lock(m_mutex);
    return m_models.count(k) > 0;
}

WaveriderAerodynamicsPtr WaveriderCache::get_or_build(
    const std::string& k, const std::function<WaveriderAerodynamicsPtr()>& build) {
    {
        std::lock_guard lock(m_mutex);
        const auto it = m_models.find(k);
        if (it != m_models.end()) return it->second;
    }
    // Built outside the lock: two threads asking for the same new model may both build it (the
    // result is identical); others are not held up by a build.
    WaveriderAerodynamicsPtr model = build();
    std::lock_guard lock(m_mutex);
    ++m_builds;
    const auto [it, inserted] = m_models.emplace(k, model);
    if (inserted) {
        m_order.push_back(k);
        while (m_order.size() > m_capacity && !m_order.empty()) {
            m_models.erase(m_order.front());
            m_order.erase(m_order.begin());
        }
    }
    return it->second;
}

std::size_t WaveriderCache::size() const {
    std::lock_guard lock(m_mutex);
    return m_models.size();
}

std::size_t WaveriderCache::builds() const {
    std::lock_guard lock(m_mutex);
    return m_builds;
}

void WaveriderCache::clear() {
    std::lock_guard lock(m_mutex);
    m_models.clear();
    m_order.clear();
}

AerodynamicModelPtr make_waverider_aerodynamics(const WaveriderSettings& settings, WaveriderCache* cache) {
    if (cache) return cache->get_or_build(settings);
    return build_waverider_aerodynamics(settings);
}

}  // namespace aga::aero
