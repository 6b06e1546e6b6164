// Aerodynamic database CSV tables (read_database_csv + check), as inline `*_csv` specs give them.
#include <sstream>
#include <stdexcept>

#include "aga/aero/database.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::istringstream is(fuzz_text(data, size));
    try {
        aga::aero::AeroDatabase db = aga::aero::read_database_csv(is);
        db.check();
    } catch (const aga::aero::DatabaseFormatError&) {
    } catch (const std::invalid_argument&) {  // check(): documented refusal of inconsistent tables
    }
    return 0;
}
