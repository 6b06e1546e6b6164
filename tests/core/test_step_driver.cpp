// The one step driver of a pass (core/src/simulator.cpp, Pass::drive) under both step policies
// (StepMode): however a pass ends, its samples and its heat-load trapezoid are written once and in
// the same way. Steps that end on every instant (guidance_instants) and free steps across them
// (free, a constant command) differ only in where a step may end.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "aga/constants.hpp"
#include "aga/simulator.hpp"
#include "mars_pass.hpp"

using namespace aga;
constexpr double deg = constants::deg;

namespace {

// A Mars pass (the vehicle of Section 7.1's Mars cases, constant coefficients) from the top of the
// atmosphere; one guidance and output interval, so that in free steps the nodes of the heat-load
// trapezoid are exactly the samples.
SimulationSettings mars_pass(double speed, double fpa_deg) {
    SimulationSettings s = aga::testing::mars_constant_pass(speed, fpa_deg);
    s.heating.leading_edge_radius_m = 0.1;
    s.integrator.guidance_interval_s = 0.5;
    s.integrator.output_interval_s = 0.5;
    s.integrator.max_time_s = 5000.0;
    return s;
}

SimulationResult fly(const SimulationSettings& s, StepMode mode, double bank_deg = 0.0) {
    return aga::testing::fly_constant_bank(s, mode, bank_deg);
}

const char* name(StepMode m) { return m == StepMode::free ? "free" : "guidance_instants"; }

// What every pass's samples are, whatever ended it: from t = 0, in increasing time, one on each
// output instant before the end and one at the end (the final state), none twice.
void expect_samples_of_the_pass(const SimulationSettings& s, const SimulationResult& r,
                                const std::string& what) {
    SCOPED_TRACE(what);
    ASSERT_GE(r.samples.size(), 1u);
    EXPECT_EQ(r.samples.front().time_s, 0.0);
    EXPECT_EQ(r.samples.front().state, s.initial_state);
    EXPECT_EQ(r.samples.back().time_s, r.summary.duration_s);
    EXPECT_EQ(r.samples.back().state, r.final_state);
    for (std::size_t i = 1; i < r.samples.size(); ++i) {
        EXPECT_LT(r.samples[i - 1].time_s, r.samples[i].time_s) << i;
        // Every sample but the last is on an output instant, k times the interval.
        if (i + 1 < r.samples.size()) {
            EXPECT_EQ(r.samples[i].time_s, static_cast<double>(i) * s.integrator.output_interval_s) << i;
        }
    }
    const double instants = std::ceil(r.summary.duration_s / s.integrator.output_interval_s);
    EXPECT_EQ(static_cast<double>(r.samples.size()), instants + 1.0);
}

// The heat loads as the trapezoid over the samples, in their order (Section 4.3's time integral of
// the stagnation heat flux).
void expect_heat_loads_over_the_samples(const SimulationResult& r, const std::string& what) {
    SCOPED_TRACE(what);
    double q_load = 0.0, le_load = 0.0;
    for (std::size_t i = 1; i < r.samples.size(); ++i) {
        const AeroState &a = r.samples[i - 1].aero, &b = r.samples[i].aero;
        const double dt = r.samples[i].time_s - r.samples[i - 1].time_s;
        q_load +=
            0.5 * ((a.convective_w_m2 + a.radiative_w_m2) + (b.convective_w_m2 + b.radiative_w_m2)) * dt;
        le_load += 0.5 * (a.leading_edge_w_m2 + b.leading_edge_w_m2) * dt;
    }
    EXPECT_GT(r.summary.heat_load_j_m2, 0.0);
    EXPECT_EQ(r.summary.heat_load_j_m2, q_load);
    EXPECT_EQ(r.summary.leading_edge_heat_load_j_m2, le_load);
}

struct Ending {
    std::string what;
    SimulationSettings settings;
    ExitReason reason;
};

std::vector<Ending> endings() {
    std::vector<Ending> out;
    out.push_back({"exit", mars_pass(6000.0, -10.5), ExitReason::exited_atmosphere});
    SimulationSettings impact = mars_pass(6000.0, -30.0);
    impact.stop_when_trapped = false;  // trapped long before the ground
    out.push_back({"impact", impact, ExitReason::impact});
    out.push_back({"captured", mars_pass(4200.0, -8.0), ExitReason::captured});
    SimulationSettings time_limit = mars_pass(6000.0, -10.5);
    time_limit.integrator.max_time_s = 100.3;  // not on an instant
    out.push_back({"time_limit", time_limit, ExitReason::time_limit});
    SimulationSettings step_limit = mars_pass(6000.0, -10.5);
    step_limit.integrator.max_steps = 40;
    out.push_back({"step_limit", step_limit, ExitReason::step_limit});
    return out;
}

}  // namespace

TEST(StepDriver, EveryEndingRecordsEachInstantAndTheEndOnceInBothPolicies) {
    for (const Ending& e : endings()) {
        for (StepMode mode : {StepMode::guidance_instants, StepMode::free}) {
            const std::string what = e.what + " / " + name(mode);
            const SimulationResult r = fly(e.settings, mode);
            EXPECT_EQ(r.summary.exit_reason, e.reason)
                << what << ": " << exit_reason_name(r.summary.exit_reason);
            expect_samples_of_the_pass(e.settings, r, what);
        }
    }
}

TEST(StepDriver, FreeStepsTakeTheHeatLoadTrapezoidOnTheInstantsAndTheEnd) {
    // In free steps the nodes of the trapezoid are the instants and the end: with one guidance
    // and output interval, exactly the samples, so the loads are their trapezoid to the bit.
    for (const Ending& e : endings()) {
        if (e.reason == ExitReason::step_limit) continue;  // 40 free steps stay above the atmosphere
        const SimulationResult r = fly(e.settings, StepMode::free);
        expect_heat_loads_over_the_samples(r, e.what);
    }
}

TEST(StepDriver, BothPoliciesEndTheSameWay) {
    // The same pass, each ending, under the two policies: the same exit at the same time to the
    // tolerance's order. Free steps locate the periapsis between the instants, so their least
    // altitude is at or below that of the step ends (and within a metre of it here). Their heat
    // loads differ by the trapezoid's nodes (instants against step ends), not compared here.
    for (const Ending& e : endings()) {
        if (e.reason == ExitReason::step_limit) continue;  // a count of steps, not a time
        const SimulationResult fixed = fly(e.settings, StepMode::guidance_instants);
        const SimulationResult free = fly(e.settings, StepMode::free);
        SCOPED_TRACE(e.what);
        EXPECT_EQ(free.summary.exit_reason, fixed.summary.exit_reason);
        EXPECT_NEAR(free.summary.duration_s, fixed.summary.duration_s, 1e-6 * fixed.summary.duration_s);
        EXPECT_LE(free.summary.min_altitude_m, fixed.summary.min_altitude_m + 1e-6);
        EXPECT_GT(free.summary.min_altitude_m, fixed.summary.min_altitude_m - 1.0);
    }
}

TEST(StepDriver, ACancelAtAGuidanceInstantStopsThereInBothPolicies) {
    // The cancel is polled at every guidance call: the sixth poll (after t = 0.5, ..., 2.5 s) is
    // at t = 3 s, where both policies stop, with the samples before it and the end, once.
    for (StepMode mode : {StepMode::guidance_instants, StepMode::free}) {
        SimulationSettings s = mars_pass(6000.0, -10.5);
        int polls = 0;
        s.cancelled = [&] { return ++polls > 5; };
        const SimulationResult r = fly(s, mode);
        SCOPED_TRACE(name(mode));
        EXPECT_EQ(r.summary.exit_reason, ExitReason::cancelled);
        EXPECT_EQ(r.summary.duration_s, 3.0);
        EXPECT_EQ(polls, 6);
        expect_samples_of_the_pass(s, r, name(mode));
    }
}

TEST(StepDriver, AStepLimitCountsAcceptedSteps) {
    for (StepMode mode : {StepMode::guidance_instants, StepMode::free}) {
        SimulationSettings s = mars_pass(6000.0, -10.5);
        s.integrator.max_steps = 40;
        const SimulationResult r = fly(s, mode);
        SCOPED_TRACE(name(mode));
        EXPECT_EQ(r.summary.exit_reason, ExitReason::step_limit);
        EXPECT_EQ(r.summary.steps, 40);
    }
}
