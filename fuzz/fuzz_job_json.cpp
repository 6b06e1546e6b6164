// Job JSON -> the settings readers of every job type (validate_job), as agad's handler runs them:
// nesting checked first, no model built (a reader never builds one), no files.
#include <nlohmann/json.hpp>

#include "aga/api/job.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text = fuzz_text(data, size);
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception&) {
        return 0;
    }
    try {
        aga::api::ValidationContext ctx;
        (void)aga::api::validate_job(j, ctx);
    } catch (const aga::api::ValidationError&) {
    }
    return 0;
}
