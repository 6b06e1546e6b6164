#pragma once
// What a pass flies through and with, as settings (plain values: cheap to copy, comparable) and
// the factory that turns them into models when the pass runs. A spec reader fills the settings and
// never builds a model (a waverider's panel-method database takes seconds to a minute); the
// runner builds them once (build_models) and hands them to simulate() beside the settings.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>

#include "aga/aero/database.hpp"
#include "aga/aero/mesh.hpp"
#include "aga/aero/waverider_aerodynamics.hpp"
#include "aga/aerodynamics.hpp"
#include "aga/atmosphere.hpp"

namespace aga {

// C_L, C_D, C_S independent of attitude and flow (make_constant_aerodynamics).
struct ConstantAerodynamicsSettings {
    double cl = 0.0, cd = 0.0, cs = 0.0;
    bool operator==(const ConstantAerodynamicsSettings&) const = default;
};

// A table over angle of attack and optionally Mach (make_table_aerodynamics).
struct TableAerodynamicsSettings {
    AeroTable table;
    bool operator==(const TableAerodynamicsSettings&) const = default;
};

namespace aero {

// The panel-method aerodynamics of chapter 4 as inputs: a waverider geometry or a closed mesh,
// the databases' grids and regimes, and databases given in place of the computed ones. The mesh
// and the given databases are shared, not copied, so the settings stay cheap to copy.
struct WaveriderModelSettings {
    std::string geometry_type = "waverider";  // "waverider" or "mesh"
    WaveriderSettings settings;
    std::string mesh_format, mesh_path;
    double mesh_reference_area_m2 = 0.0, mesh_length_m = 0.0;
    std::shared_ptr<const TriangleMesh> mesh;  // imported, checked watertight and oriented outward
    std::string content_key;                   // hashes of the files read, for the cache key
    std::shared_ptr<const AeroDatabase> continuum_file, free_molecular_file;

    // Every input that changes the built model (the key of WaveriderCache).
    std::string cache_key() const;
    // The reference area the model will have (Eq. 4.5, or the mesh's given value), known
    // without building it.
    double reference_area_m2() const;
    // The angle-of-attack range the model's continuum database covers (rad).
    double alpha_min_rad() const;
    double alpha_max_rad() const;
    bool operator==(const WaveriderModelSettings& o) const { return cache_key() == o.cache_key(); }
};

}  // namespace aero

// No model (a default-constructed VehicleSettings): simulate() refuses it.
struct NoAerodynamics {
    bool operator==(const NoAerodynamics&) const = default;
};

using AerodynamicsSettings = std::variant<NoAerodynamics, ConstantAerodynamicsSettings,
                                          TableAerodynamicsSettings, aero::WaveriderModelSettings>;

// The angle of attack of maximum L/D where the settings alone give it (a table: its best grid
// node at the highest Mach, as the built model's); nullopt for constant coefficients and for a
// waverider, whose angle is refined on the panel method when the model is built.
std::optional<double> settings_alpha_at_max_lift_to_drag_rad(const AerodynamicsSettings& s);
// True when the built model will know its maximum L/D angle (a table or a waverider).
bool knows_max_lift_to_drag(const AerodynamicsSettings& s);

// The built models of one pass. A runner may replace one by a wrapper of itself (a scaled or
// perturbed atmosphere), never by a model of other settings.
struct PassModels {
    AtmospherePtr atmosphere;
    AerodynamicModelPtr aerodynamics;
};

// How a build runs: where waveriders are cached (null: built every time) and where the fraction
// done is reported; `progress` may throw to stop the build (a run's cancellation).
struct ModelBuildOptions {
    aero::WaveriderCache* cache = nullptr;
    std::function<void(double)> progress;
};

// The factory. Throws std::invalid_argument for settings no model can be built from.
AtmospherePtr build_atmosphere(const AtmosphereSettings& s);
AerodynamicModelPtr build_aerodynamics(const AerodynamicsSettings& s, const ModelBuildOptions& options = {});
aero::WaveriderAerodynamicsPtr build_waverider_model(const aero::WaveriderModelSettings& s,
                                                     const ModelBuildOptions& options = {});
PassModels build_models(const AtmosphereSettings& atmosphere, const AerodynamicsSettings& aerodynamics,
                        const ModelBuildOptions& options = {});

}  // namespace aga
