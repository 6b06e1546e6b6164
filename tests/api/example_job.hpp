#pragma once
// An example job of examples/ without its name, as the API tests start from it.

#include <fstream>
#include <string>

#include "aga/api/job.hpp"

namespace aga::api::testing {

inline json example_job(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    json job = json::parse(in);
    job.erase("name");
    return job;
}

}  // namespace aga::api::testing
