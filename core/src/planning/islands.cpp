// run_islands: loads the pagmo module (libaga_pagmo.so, module/pagmo_islands.cpp) on first use and
// calls it. Loading it is the only thing here that touches the file system; nothing is read.
#include "aga/planning/islands.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>
#include <stdexcept>

#include "aga/computation_error.hpp"

namespace aga::planning {

namespace {

constexpr const char* module_name = "libaga_pagmo.so";

std::string executable_dir() {
    std::string buf(4096, '\0');
    const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
    if (n <= 0) return {};
    buf.resize(static_cast<std::size_t>(n));
    const auto slash = buf.rfind('/');
    return slash == std::string::npos ? std::string{} : buf.substr(0, slash);
}

struct Loaded {
    RunIslandsFn fn = nullptr;
    std::string error;
};

Loaded load() {
    Loaded l;
    std::string tried;
    for (const std::string& path : module_search_paths()) {
        // RTLD_LOCAL: pagmo's symbols stay the module's. Never closed: libpagmo and TBB keep
        // threads and static state for the life of the process.
        void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!h) {
            const char* e = ::dlerror();
            tried += "\n  " + path + ": " + (e ? e : "cannot be loaded");
            continue;
        }
        if (void* sym = ::dlsym(h, run_islands_symbol)) {
            l.fn = reinterpret_cast<RunIslandsFn>(sym);
            return l;
        }
        tried += "\n  " + path + ": has no " + run_islands_symbol + " (a module of another version)";
    }
    l.error = std::string("the optimisation module ") + module_name +
              " (pagmo2's island runner, needed by optimize, the patch job's optimize block and the "
              "montecarlo tuner) could not be loaded; tried:" +
              tried + "\nset AGA_PAGMO_MODULE to its path, or install it with aga";
    return l;
}

}  // namespace

std::vector<std::string> module_search_paths() {
    std::vector<std::string> paths;
    // An explicit path is the only one tried (so that a wrong one is an error, not a fallback).
    if (const char* env = std::getenv("AGA_PAGMO_MODULE"); env && *env) return {env};
    const std::string dir = executable_dir();
    if (!dir.empty()) {
        paths.push_back(dir + "/" + module_name);
#ifdef AGA_PAGMO_INSTALL_RELDIR
        // bin/aga -> lib/aga/libaga_pagmo.so (CMAKE_INSTALL_BINDIR to CMAKE_INSTALL_LIBDIR/aga).
        paths.push_back(dir + "/" AGA_PAGMO_INSTALL_RELDIR "/" + module_name);
#endif
    }
#ifdef AGA_PAGMO_BUILD_MODULE
    paths.emplace_back(AGA_PAGMO_BUILD_MODULE);  // the build tree's, for tests and benchmarks
#endif
    return paths;
}

IslandsResult run_islands(const Problem& problem, const IslandsSettings& settings) {
    static std::once_flag once;
    static Loaded loaded;
    std::call_once(once, [] { loaded = load(); });
    if (!loaded.fn) throw ComputationError(loaded.error);
    if (settings.seeds.empty()) throw std::invalid_argument("seeds: at least one island");
    IslandsResult out;
    loaded.fn(&problem, &settings, &out);
    return out;
}

}  // namespace aga::planning
