#pragma once
// One pass whose steps are taken by an outside driver (the lanes of batch.cpp): the pass is set
// up as simulate() sets it up, each accepted step is handed to the part of the scalar driver that
// follows a step (the stop conditions and their location by re-stepping, the periapsis, the
// summary on the step, the limits and the cancel poll: Pass::after_step in simulator.cpp), and the
// result is made as simulate() makes it. Only a free-step pass with a constant law, no samples
// and an atmosphere (StepPolicy::pass_over_instants) is driven so.

#include <array>
#include <memory>

#include "aga/simulator.hpp"

namespace aga::lanes {

// What the outside driver computed on an accepted step, besides its end: the aerodynamic state
// at the step's end and at the summary rule's two interior fractions of the step's interpolant
// (Pass::summarise_step takes them in place of its own Dynamics::outputs there).
struct LaneStepOutputs {
    AeroState end;
    AeroState interior[2];
};

// The interior fractions of the summary's rule on a step (Pass::summarise_step).
std::array<double, 2> summary_rule_fractions();

class SteppedPass {
public:
    // `settings` and `models` must outlive the pass. The first stage of the first step (the
    // derivative at the start) is evaluated here, by the scalar equations of motion.
    SteppedPass(const SimulationSettings& settings, const PassModels& models, const ControlCommand& command);
    ~SteppedPass();
    SteppedPass(SteppedPass&&) noexcept;
    SteppedPass& operator=(SteppedPass&&) noexcept;

    // The pass can be driven from outside (StepPolicy::pass_over_instants and step_summary).
    bool free_constant() const;
    double t() const;
    const State& y() const;
    const State& k1() const;  // the first stage of the next step (the last step's end derivative)
    double h() const;         // the step size the next step tries first
    void set_h(double h);
    double next_instant() const;
    // Bookkeeping of the driver's work, as the scalar driver counts it.
    void add_evaluations(long n);
    void count_rejected();
    // True (and the pass ended with step_size_collapsed) when h_try is below the least step.
    bool collapsed(double h_try);
    // The accepted step to (t_end, y_end) with derivative k_end there; false while the pass goes
    // on, true when it ended in the step (or at its end).
    bool advance(double t_end, const State& y_end, const State& k_end, const LaneStepOutputs& out);
    SimulationResult finish();

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace aga::lanes
