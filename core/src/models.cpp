#include "aga/models.hpp"

#include <algorithm>
#include <stdexcept>
#include <type_traits>

#include "aga/constants.hpp"

namespace aga {

namespace aero {

std::string WaveriderModelSettings::cache_key() const {
    std::string k = WaveriderCache::key(settings);
    if (geometry_type == "mesh")
        k = "mesh|" + mesh_format + "|" + content_key + "|" + std::to_string(mesh_reference_area_m2) + "|" +
            std::to_string(mesh_length_m) + "|" + k;
    else if (!content_key.empty())
        k += "|files" + content_key;
    return k;
}

double WaveriderModelSettings::reference_area_m2() const {
    return geometry_type == "mesh" ? mesh_reference_area_m2 : waverider_planform_area(settings.geometry);
}

double WaveriderModelSettings::alpha_min_rad() const {
    return continuum_file ? continuum_file->alpha_rad.front()
                          : settings.grids.alpha_deg.front() * constants::deg;
}

double WaveriderModelSettings::alpha_max_rad() const {
    return continuum_file ? continuum_file->alpha_rad.back()
                          : settings.grids.alpha_deg.back() * constants::deg;
}

}  // namespace aero

namespace {

aero::WaveriderAerodynamicsPtr compute_waverider(const aero::WaveriderModelSettings& p,
                                                 const std::function<void(double)>& progress) {
    aero::WaveriderAerodynamicsPtr computed;
    const bool need_compute = !(p.continuum_file && p.free_molecular_file);
    if (need_compute) {
        if (p.geometry_type == "mesh") {
            if (!p.mesh) throw std::invalid_argument("waverider aerodynamics: the mesh is not set");
            computed = aero::build_mesh_aerodynamics(*p.mesh, p.mesh_reference_area_m2, p.mesh_length_m,
                                                     p.settings, "mesh(" + p.mesh_path + ")", progress);
        } else {
            computed = aero::build_waverider_aerodynamics(p.settings, progress);
        }
    }
    if (!p.continuum_file && !p.free_molecular_file) return computed;
    // One or both regimes from files: the properties of the geometry stay, the maximum L/D
    // follows the continuum database actually used.
    aero::WaveriderAerodynamics::Properties props;
    if (computed) {
        props = computed->properties();
    } else {
        props.reference_area_m2 = p.reference_area_m2();
        props.length_m = p.geometry_type == "mesh" ? p.mesh_length_m : p.settings.geometry.length_m;
        props.volume_m3 = p.geometry_type == "mesh" ? aero::signed_volume(*p.mesh)
                                                    : aero::waverider_volume(p.settings.geometry);
    }
    // The computed regime stays a table filled on demand.
    using Table = aero::WaveriderAerodynamics::Table;
    Table cont = p.continuum_file ? std::make_shared<const aero::LazyAeroDatabase>(*p.continuum_file)
                                  : computed->continuum_table();
    Table free = p.free_molecular_file
                     ? std::make_shared<const aero::LazyAeroDatabase>(*p.free_molecular_file)
                     : computed->free_molecular_table();
    if (!p.continuum_file) {
        // Keep the panel-refined optimum.
        return std::make_shared<const aero::WaveriderAerodynamics>(std::move(cont), std::move(free), props,
                                                                   p.settings.bridging_log10_offset,
                                                                   computed->name() + " + file databases");
    }
    return aero::assemble_aerodynamics(
        std::move(cont), std::move(free), props, p.settings.bridging_log10_offset,
        (computed ? computed->name() : std::string("waverider")) + " + file databases");
}

}  // namespace

std::optional<double> settings_alpha_at_max_lift_to_drag_rad(const AerodynamicsSettings& s) {
    const auto* t = std::get_if<TableAerodynamicsSettings>(&s);
    if (!t) return std::nullopt;
    try {
        return table_alpha_at_max_lift_to_drag_rad(t->table);
    } catch (const std::invalid_argument&) {
        return std::nullopt;
    }
}

bool knows_max_lift_to_drag(const AerodynamicsSettings& s) {
    return std::holds_alternative<TableAerodynamicsSettings>(s) ||
           std::holds_alternative<aero::WaveriderModelSettings>(s);
}

AtmospherePtr build_atmosphere(const AtmosphereSettings& s) { return make_atmosphere(s); }

aero::WaveriderAerodynamicsPtr build_waverider_model(const aero::WaveriderModelSettings& s,
                                                     const ModelBuildOptions& options) {
    if (!options.cache) return compute_waverider(s, options.progress);
    return options.cache->get_or_build(s.cache_key(), [&] { return compute_waverider(s, options.progress); });
}

AerodynamicModelPtr build_aerodynamics(const AerodynamicsSettings& s, const ModelBuildOptions& options) {
    return std::visit(
        [&](const auto& a) -> AerodynamicModelPtr {
            using T = std::decay_t<decltype(a)>;
            if constexpr (std::is_same_v<T, NoAerodynamics>)
                throw std::invalid_argument("vehicle.aerodynamics is not set");
            else if constexpr (std::is_same_v<T, ConstantAerodynamicsSettings>)
                return make_constant_aerodynamics(a.cl, a.cd, a.cs);
            else if constexpr (std::is_same_v<T, TableAerodynamicsSettings>)
                return make_table_aerodynamics(a.table);
            else
                return build_waverider_model(a, options);
        },
        s);
}

PassModels build_models(const AtmosphereSettings& atmosphere, const AerodynamicsSettings& aerodynamics,
                        const ModelBuildOptions& options) {
    return {build_atmosphere(atmosphere), build_aerodynamics(aerodynamics, options)};
}

}  // namespace aga
