// The DAF/SPK reader: open the bytes as a kernel and evaluate every segment across its coverage.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/spk.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // SpkFile maps a path: one scratch file per process.
    static const std::string path = "/tmp/aga_fuzz_spk_" + std::to_string(::getpid()) + ".bsp";
    {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    }
    try {
        const aga::ephemeris::SpkFile f(path);
        for (std::size_t i = 0; i < f.segments().size() && i < 64; ++i) {
            const auto& s = f.segments()[i];
            for (int k = 0; k <= 4; ++k) {
                const double et = std::isfinite(s.start_tdb_s) && std::isfinite(s.stop_tdb_s)
                                      ? s.start_tdb_s + (s.stop_tdb_s - s.start_tdb_s) * k / 4
                                      : 0.0;
                try {
                    (void)f.evaluate(i, et);
                } catch (const aga::ephemeris::EphemerisError&) {
                }
            }
        }
    } catch (const aga::ephemeris::EphemerisError&) {
    }
    return 0;
}
