#pragma once
// `aga state` and `aga kernels`: command-line glue over aga_ephemeris (docs/api.md, "Programs").
// Exit codes: 0 ok, 2 invalid input, 1 failure (message on `err`).
#include <ostream>
#include <string>
#include <vector>

/// aga state --target NAME|ID --observer NAME|ID --epoch EPOCH --frame J2000|ECLIPJ2000
///           [--kernels PATH]... [--builtin]
/// `args` are the arguments after "state". Prints
/// {"target","observer","frame","epoch_tdb_s","position_m","velocity_mps","source"}.
int aga_state_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// aga kernels FILE...  prints each SPK's segments (target, centre, frame, type, coverage) as JSON:
/// one object for a single SPK, a list for several (a folder or meta-kernel stands for the SPKs
/// it loads).
int aga_kernels_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
