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
#include "aga/api/spec_reader.hpp"
#include "aga/models.hpp"

namespace aga::api {

// vehicle.aerodynamics with "model": "waverider", read: the model's settings (built when the pass
// runs, aga/models.hpp) and what the spec derives from them without building.
struct WaveriderAerodynamicsRead {
    aga::aero::WaveriderModelSettings model;
    bool alpha_is_max_ld = true;     // "angle_of_attack": "max_ld" (known once the model is built)
    double alpha_deg = 0.0;          // the number given otherwise
    double reference_area_m2 = 0.0;  // Eq. (4.5) (or the mesh's given value)
    nlohmann::json normalized;       // the validated object, defaults filled in
};

// Validates `obj` and returns its settings; builds nothing (a spec reader's part).
WaveriderAerodynamicsRead read_waverider_aerodynamics(const nlohmann::json& obj,
                                                      const std::string& field_path,
                                                      const ValidationContext& ctx);

// Validates `obj` (cheap: nothing is computed) and returns it normalised.
nlohmann::json validate_waverider_aerodynamics(const nlohmann::json& obj, const std::string& field_path,
                                               const ValidationContext& ctx);

// The model of `settings` through the process-wide cache (waverider_cache); `progress` receives
// the fraction done and may throw (cancellation). A setting the build refuses is a
// ValidationError naming `field_path`.
aga::aero::WaveriderAerodynamicsPtr build_waverider(const aga::aero::WaveriderModelSettings& settings,
                                                    const std::string& field_path,
                                                    const std::function<void(double)>& progress = {});

// Read and built at once (the aerodb job, tests and benchmarks; a spec reader never builds).
struct WaveriderAerodynamicsSpec {
    aga::aero::WaveriderAerodynamicsPtr waverider;  // the model built
    aga::AerodynamicModelPtr model;                 // the same object
    double alpha_rad = 0.0;                         // "angle_of_attack": max L/D or the number given
    bool alpha_is_max_ld = true;
    double reference_area_m2 = 0.0;
    nlohmann::json normalized;  // with angle_of_attack_resolved_deg and reference_area_m2
};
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
// The model's settings and, for the vehicle form, its angle of attack.
struct ParsedAero : aga::aero::WaveriderModelSettings {
    bool alpha_is_max_ld = true;
    double alpha_deg = 0.0;
    nlohmann::json normalized;
};
aga::aero::WaveriderParameters read_geometry_parameters(const Reader& geometry);
// vehicle_form: the vehicle.aerodynamics object (with "model", "angle_of_attack", "databases");
// otherwise the aerodb spec (with "outputs").
ParsedAero read_aero(const nlohmann::json& obj, const std::string& path, bool vehicle_form,
                     const ValidationContext& ctx);
}  // namespace detail

}  // namespace aga::api
