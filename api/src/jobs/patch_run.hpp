#pragma once
// The patch job's run, in parts: patch.cpp resolves the arrival and flies the leg
// (core/patch/leg.hpp), patch_optimize.cpp runs the embedded optimisation, patch_result.cpp builds
// the result document and the exports. Internal to api/src/jobs.
#include <optional>
#include <string>
#include <vector>

#include "aga/api/control_spec.hpp"
#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/planning/planner.hpp"
#include "patch_spec.hpp"

namespace aga::api::patch_job {

// What one run resolves once: the spec, its ephemeris, the body and the sources used.
struct PatchRun {
    const PatchJob& job;
    const json& spec;    // job.normalized
    const PatchSpec& p;  // job.p
    const JobContext& ctx;
    const ValidationContext& vc;         // what the passes' specs are read under (the job's)
    const ephemeris::Ephemeris& e;       // what serves planet states
    const ephemeris::Ephemeris* loaded;  // the job's kernels (null: none)
    ephemeris::EphemerisMode mode;
    std::string choice;  // spec.ephemeris
    patch::LegBody body;
    State planet_at_epoch;            // the body's heliocentric J2000 state at the arrival epoch
    std::string sources;              // the ephemeris sources used, in order of first use
    std::optional<PassModels> built;  // models(), once built

    void note_source(const std::string& s);
    // A body's heliocentric J2000 state; ephemeris errors name `field`.
    State planet(int id, double et, const std::string& field);
    // SimulateSpec of a pass from `entry` (planetocentric inertial at its epoch), from the pass
    // keys read once (simulate_spec_at).
    SimulateSpec pass_spec(const patch::LegEntry& entry);
    // The passes' models (the same at every entry), built on first use.
    const PassModels& models() {
        if (!built) built = build_pass_models(job.pass, ctx.build_progress());
        return *built;
    }
    // pass_spec with its models and its control completed (prepare_pass).
    PreparedPass prepared_pass(const patch::LegEntry& entry) {
        const PassModels& m = models();
        return {complete_control(pass_spec(entry), m, vc), m};
    }
};

// The arrival as an approach, and the arrival's own outputs (result.arrival).
patch::Approach resolve_arrival(PatchRun& run, json& arrival_out);

// The embedded optimisation: the chosen entry and control, and result.optimisation.
struct Optimised {
    patch::LegEntry entry;
    ControlSpec control;
    json document;
};
// The islands as tasks. `only`: run island k alone and return its champion in
// Optimised::document ({"x", "f", "evaluations"}, nothing else filled in); `given`: the islands'
// champions computed elsewhere (in seed order), so nothing is run here. Either way the islands
// are the same SADE runs, so the chosen solution is the one the islands run together give.
struct IslandChoice {
    std::optional<std::size_t> only;
    const std::vector<planning::ScalarResult>* given = nullptr;
};
Optimised optimise_pass(PatchRun& run, const patch::LegTargeting& targeting, const patch::LegEntry& entry,
                        const IslandChoice& islands = {});

// The result document (and the exports of the AGA pass).
JobOutput patch_result(PatchRun& run, const patch::LegTargeting& targeting, const patch::LegResult& leg,
                       const json& arrival_out, json optimisation);

}  // namespace aga::api::patch_job
