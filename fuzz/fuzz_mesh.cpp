// STL (ASCII and binary) and SPARTA surface readers, then the topology check the spec reader runs.
#include <sstream>

#include "aga/aero/mesh.hpp"
#include "aga/aero/mesh_io.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text = fuzz_text(data, size);
    for (int kind = 0; kind < 2; ++kind) {
        std::istringstream is(text);
        try {
            const aga::aero::TriangleMesh m =
                kind == 0 ? aga::aero::read_stl(is) : aga::aero::read_sparta_surface(is);
            (void)aga::aero::check_watertight(m);
        } catch (const aga::aero::MeshFormatError&) {
        }
    }
    return 0;
}
