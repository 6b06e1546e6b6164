#pragma once
// One island runner for every optimisation of the project: the optimize job's MOEA/D islands
// (planner.hpp), the patch job's embedded SADE islands and the Monte Carlo tuner's SADE run.
// Islands are independent runs, one per seed (no migration), evolved on a pool of threads; an
// island's outcome depends on its seed only, never on the thread count or on the other islands.
//
// pagmo2 does the evolving, but this header does not include it: the runner is built as the
// shared module libaga_pagmo.so (core/src/planning/module/), loaded with dlopen on the first
// run_islands call. libpagmo builds large tables when it is loaded (0.26-0.35 s and 37 MB for an
// empty program linked with it, docs/performance.md), which every program linking it paid at
// start-up, optimising or not.

#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace aga::planning {

// A problem as pagmo's user-defined problems have it: the fitness of a decision vector (the
// objectives to minimise, penalised), the box bounds and the number of objectives. Each island
// evolves its own copy, from its own thread: `fitness` must be safe to call concurrently on
// copies (a per-use problem struct holds what it needs by value or as shared constants).
struct Problem {
    std::function<std::vector<double>(const std::vector<double>&)> fitness;
    std::vector<double> lo, hi;
    std::size_t objectives = 1;
};

// A per-use problem struct (fitness, get_bounds, get_nobj, as pagmo's plain UDPs) as a Problem.
template <class UDP>
Problem problem_of(UDP udp) {
    Problem p;
    auto b = udp.get_bounds();
    p.lo = std::move(b.first);
    p.hi = std::move(b.second);
    p.objectives = udp.get_nobj();
    p.fitness = [u = std::move(udp)](const std::vector<double>& x) { return u.fitness(x); };
    return p;
}

// MOEA/D (pagmo::moead, Section 5.4.1): Tchebycheff decomposition with DE operators.
struct Moead {
    enum class Weights { grid, low_discrepancy };
    unsigned generations = 1;  // per step
    Weights weights = Weights::grid;
    std::size_t neighbourhood = 20;
    double cr = 0.5, f = 1.0, eta_m = 20.0, realb = 0.9;
    unsigned limit = 2;
    bool preserve_diversity = true;
};

// Self-adaptive differential evolution (pagmo::sade) for one objective.
struct Sade {
    unsigned generations = 1;  // per step
    unsigned variant = 2, variant_adptv = 1;
    double ftol = 1e-6, xtol = 1e-6;
    bool memory = false;
};

using Algorithm = std::variant<Moead, Sade>;

// An island after a step: its population and the fitness evaluations so far (its problem's).
struct Island {
    unsigned seed = 0;
    std::vector<std::vector<double>> x, f;
    long evaluations = 0;
    std::vector<double> champion_x, champion_f;  // single-objective problems only
};

struct IslandsSettings {
    Algorithm algorithm = Moead{};
    std::size_t population = 20;
    std::vector<unsigned> seeds;  // one island per seed: population and algorithm seeded by it
    // Evolve calls per island; the algorithm object (its random engine, SADE's or MOEA/D's
    // memory) is kept between them, as a pagmo island keeps it.
    std::size_t steps = 1;
    std::size_t threads = 0;  // 0: the hardware's; the outcome does not depend on it
    // On the calling thread only: `cancelled` before every step (true stops the run), `poll` about
    // every 20 ms while a step runs (progress, cancellation flags of the problem's own), and
    // `after_step` when every island has finished a step.
    std::function<bool()> cancelled;
    std::function<void()> poll;
    std::function<void(std::size_t steps_done, const std::vector<Island>&)> after_step;
};

struct IslandsResult {
    std::vector<Island> islands;  // in seed order
    std::size_t steps_done = 0;
    bool cancelled = false;
};

// Throws aga::ComputationError when the module cannot be loaded (naming the paths tried), and what
// a fitness call or pagmo throws (the first island's, in seed order).
IslandsResult run_islands(const Problem& problem, const IslandsSettings& settings);

// Where run_islands looks for libaga_pagmo.so, in order: next to the executable, the install
// layout's library folder relative to the executable's folder (bin/../lib/aga), and the build
// tree's module; $AGA_PAGMO_MODULE, when set, replaces the list.
std::vector<std::string> module_search_paths();

// The interface the module exports (C linkage, so that dlsym finds it by this name); the version
// in the name changes with any of the types above.
using RunIslandsFn = void (*)(const Problem*, const IslandsSettings*, IslandsResult*);
inline constexpr const char* run_islands_symbol = "aga_planning_run_islands_v1";

}  // namespace aga::planning
