#pragma once
// JSON glue for the panel-method aerodynamics: the `geometry` object shared by the
// `aerodb` job and `vehicle.aerodynamics` with "model": "waverider".
//
//   {"model": "waverider",
//    "geometry": {"type": "waverider", "width_m": 2, "length_m": 5, "n": 0.5,
//                 "wedge_angle_deg": 5, "shock_angle_deg": 9}
//              | {"type": "mesh", "format": "stl" | "sparta", "path": "...", "reference_area_m2",
//              "length_m"},
//    "angle_of_attack": "max_ld" | <deg>,                     (default "max_ld")
//    "grids": {"alpha_deg": [...], "mach": [...], "speed_ratio": [...]},         (optional)
//    "mesh": {"streamwise_stations": 40, "spanwise_intervals": 24},              (optional)
//    "continuum": {"gamma": 1.4, "base_pressure": true},                        (optional)
//    "free_molecular": {"sigma_n": 1, "sigma_t": 1, "wall_temperature_ratio": 1,
//                       "shadow_lee_panels": false},                            (optional)
//    "bridging_log10_offset": 2,                                                 (optional, Eq. 4.13)
//    "databases": {"continuum_file": "c.csv", "free_molecular_file": "f.csv"}}  (optional: use files)
//
// Every error is an aga::api::ValidationError naming the field (e.g. "<path>.geometry.n").

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "aga/aero/waverider_aerodynamics.hpp"
#include "aga/aerodynamics.hpp"
#include "aga/api/defer_builds.hpp"
#include "aga/api/spec_reader.hpp"

namespace aga::api {

struct WaveriderAerodynamicsSpec {
    aga::AerodynamicModelPtr model;                 // what the simulator flies
    aga::aero::WaveriderAerodynamicsPtr waverider;  // the same object, with its databases
    double alpha_rad = 0.0;                         // "angle_of_attack": max L/D or the number given
    bool alpha_is_max_ld = true;
    double reference_area_m2 = 0.0;  // Eq. (4.5) (or the mesh's given value)
    nlohmann::json normalized;       // the validated object, defaults filled in
};

// Validates `obj` (cheap: nothing is computed) and returns it normalised. Use in `validate`.
nlohmann::json validate_waverider_aerodynamics(const nlohmann::json& obj, const std::string& field_path,
                                               const ValidationContext& ctx);

// Validates and builds (or takes from the process-wide cache) the model; with ctx.models = defer
// only validates and returns a stand-in (defer_builds.hpp). `progress` (else ctx.build_progress)
// receives the fraction done and may throw (cancellation). The simulate spec reader calls this
// when vehicle.aerodynamics.model == "waverider".
WaveriderAerodynamicsSpec parse_waverider_aerodynamics(const nlohmann::json& obj,
                                                       const std::string& field_path,
                                                       const ValidationContext& ctx,
                                                       const std::function<void(double)>& progress = {});

// The `geometry` object alone (type "waverider"), in radians; throws ValidationError.
aga::aero::WaveriderParameters parse_waverider_geometry(const nlohmann::json& geometry,
                                                        const std::string& field_path,
                                                        const ValidationContext& ctx);

// The process-wide model cache shared by `aerodb` and `simulate`.
aga::aero::WaveriderCache& waverider_cache();

// Shared by aero_json.cpp and the aerodb job; not for other callers.
namespace detail {
struct ParsedAero {
    std::string geometry_type = "waverider";  // "waverider" or "mesh"
    aga::aero::WaveriderSettings settings;
    std::string mesh_format, mesh_path;
    double mesh_reference_area_m2 = 0.0, mesh_length_m = 0.0;
    aga::aero::TriangleMesh mesh;  // imported, checked watertight and oriented outward
    std::string content_key;       // hashes of the files read, for the cache key
    std::optional<aga::aero::AeroDatabase> continuum_file, free_molecular_file;
    bool alpha_is_max_ld = true;
    double alpha_deg = 0.0;
    nlohmann::json normalized;
};
aga::aero::WaveriderParameters read_geometry_parameters(const Reader& geometry);
// vehicle_form: the vehicle.aerodynamics object (with "model", "angle_of_attack", "databases");
// otherwise the aerodb spec (with "outputs").
ParsedAero read_aero(const nlohmann::json& obj, const std::string& path, bool vehicle_form,
                     const ValidationContext& ctx);
std::string cache_key(const ParsedAero& parsed);
aga::aero::WaveriderAerodynamicsPtr build(const ParsedAero& parsed,
                                          const std::function<void(double)>& progress);
}  // namespace detail

}  // namespace aga::api
