#pragma once
// The `control` object of a simulate spec and the controller it makes. New control laws (node
// profiles, drag tracking) add a type here and in api/src/control_spec.cpp.

#include <memory>
#include <optional>
#include <string>

#include "aga/api/job.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/simulator.hpp"

namespace aga::api {

struct ControlSpec {
    std::string type = "constant";
    double bank_rad = 0.0;
    double alpha_rad = 0.0;
    bool alpha_max_ld = false;  // "angle_of_attack_deg": "max_ld"
};

// Reads spec.control into `c` and its normalised form into norm["control"]. `alpha_default_rad`
// is the vehicle model's default angle of attack (waverider, table), if any. Throws
// ValidationError; a missing control is an error only when `required`.
void read_control(const Reader& spec, const SimulationSettings& s, std::optional<double> alpha_default_rad,
                  ControlSpec& c, json& norm, bool required);

std::unique_ptr<Controller> make_controller(const ControlSpec& c, const SimulationSettings& s);

}  // namespace aga::api
