// Text kernels and meta-kernels (the KPL parser of LSKs, PCKs, FKs and KERNELS_TO_LOAD).
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/text_kernel.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        aga::ephemeris::KernelPool pool;
        pool.load_text(fuzz_text(data, size), "fuzz");
    } catch (const aga::ephemeris::EphemerisError&) {
    }
    return 0;
}
