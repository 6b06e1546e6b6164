#pragma once
// libFuzzer entry points of agad's parsers (docs/reliability.md, "Fuzzing"). Each target's
// LLVMFuzzerTestOneInput accepts the errors its parser documents (a clear refusal) and lets
// anything else escape: an unexpected exception type, a crash or a sanitizer report is a finding.
// Built with clang and -DAGA_FUZZ=ON (libFuzzer + ASan + UBSan); with any compiler, driver.cpp
// feeds saved inputs to the same function (the regression ctests under fuzz/regressions/).
#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

inline std::string fuzz_text(const std::uint8_t* data, std::size_t size) {
    return std::string(reinterpret_cast<const char*>(data), size);
}
