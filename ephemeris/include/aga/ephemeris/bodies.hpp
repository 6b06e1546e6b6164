#pragma once
// NAIF body names <-> ids for the planets, barycentres, Sun, Moon, major moons and the
// spacecraft this project meets (NAIF IDs Required Reading).
#include <optional>
#include <string>
#include <vector>

namespace aga::ephemeris {

/// Canonical upper-case name of an id ("MARS", "MARS BARYCENTER"), or nullopt if not built in.
std::optional<std::string> builtin_body_name(int id);
/// Id of a name (case-insensitive, '_' and repeated blanks treated as one blank), or nullopt.
std::optional<int> builtin_body_id(const std::string& name);
/// Normalises a body name the way lookups compare them.
std::string normalise_body_name(const std::string& name);
/// Parses "499", "-82", or a name; nullopt if neither.
std::optional<int> parse_body(const std::string& name_or_id);

}  // namespace aga::ephemeris
