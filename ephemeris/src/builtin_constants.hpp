#pragma once
namespace aga::ephemeris::detail {
/// Text-kernel source of the built-in IAU 2009 constants (see builtin_constants.cpp).
const char* builtin_constants_kernel();
}  // namespace aga::ephemeris::detail
