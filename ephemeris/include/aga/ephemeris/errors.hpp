#pragma once
// Exception types of aga_ephemeris. Every message names the file, body or epoch at fault so a
// user can act on it without a debugger.
#include <stdexcept>
#include <string>

namespace aga::ephemeris {

/// Base class of every error thrown by aga_ephemeris.
class EphemerisError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A kernel file is missing, truncated or malformed (message names the file and the problem).
class KernelFormatError : public EphemerisError {
public:
    using EphemerisError::EphemerisError;
};

/// No loaded segment covers the requested body at the requested epoch.
class CoverageError : public EphemerisError {
public:
    using EphemerisError::EphemerisError;
};

/// A body name or id that no loaded kernel (or the built-in tables) knows.
class UnknownBodyError : public EphemerisError {
public:
    using EphemerisError::EphemerisError;
};

/// Malformed user input: an epoch string, a frame name, a command-line argument.
class InvalidInputError : public EphemerisError {
public:
    using EphemerisError::EphemerisError;
};

}  // namespace aga::ephemeris
