#pragma once
// Several constant-law passes of one model advanced in lock-step lanes (docs/performance.md,
// "Passes in lanes"). The equations of motion of the lanes' subset of the model (point mass and
// J2, the exponential or tabulated atmosphere rotating with the body, constant C_L, C_D, C_S
// turned by a constant bank, the convective heat flux) are evaluated for four passes at once (AVX2
// where the CPU has it); each lane keeps its own step size, time and error (RKF4(5) with the
// scalar pass's error and defect control), a rejected lane retries shorter while the others go
// on, and a lane whose pass ended takes the next pending case. What follows each accepted step
// (the stop conditions and their location, the periapsis, the summary on the step) is the scalar
// pass's own code, per lane. A case's result depends on its case alone (not on its lane, its
// neighbours, the batch's order or the threads), and equals simulate()'s to the integrator's
// tolerance, not to the bit (the lanes' `exp` is not the C library's).

#include <span>
#include <string>
#include <vector>

#include "aga/simulator.hpp"

namespace aga {

// One pass of a batch: its initial state and its constant command.
struct BatchCase {
    State initial_state;
    ControlCommand command;
};

enum class LaneIsa { automatic, baseline, avx2 };

struct BatchOptions {
    // Threads over blocks of `block_cases` consecutive cases (aga::parallel_for); each block fills
    // its own lanes in case order.
    unsigned threads = 1;
    std::size_t block_cases = 64;
    // The kernel's instruction set: automatic = AVX2 where the CPU has it. Both give the same bits.
    LaneIsa isa = LaneIsa::automatic;
};

// Empty when the batch's model can be flown in lanes; otherwise why not (the cases are then
// flown by simulate(), one by one). `settings` is the model: everything but the initial state.
std::string lane_support(const SimulationSettings& settings, const PassModels& models);

// The instruction set LaneIsa::automatic resolves to on this CPU.
LaneIsa lane_isa();

// Flies every case with the model of `settings` (its initial state ignored) and `models`: in
// lanes when lane_support() is empty, else by simulate(). Results in the cases' order.
std::vector<SimulationResult> simulate_batch(const SimulationSettings& settings, const PassModels& models,
                                             std::span<const BatchCase> cases,
                                             const BatchOptions& options = {});

}  // namespace aga
