#pragma once
// (Kept apart from aero_json.hpp so that agad's HTTP layer can use it without Eigen.)

#include <functional>

namespace aga {
class AerodynamicModel;
}

namespace aga::api {

// Validation without building (issue 13: agad built a 1000 x 348 waverider mesh inside its HTTP
// handler, 56 s to the 202). While a DeferModelBuilds lives on this thread,
// parse_waverider_aerodynamics builds nothing and takes nothing from the cache (so the outcome
// does not depend on what this process built before): it checks the inputs (all of read_aero:
// ranges, limits, mesh topology) and returns a stand-in model. Values only the built model knows
// (the max-L/D angle of attack) are left out of the normalised spec rather than guessed (see
// max_ld_angle_is_placeholder), so that spec validates again, with the model, exactly as the spec
// posted does; deferred() tells whether a stand-in was used. The worker validates again, for
// real, before running.
class DeferModelBuilds {
public:
    DeferModelBuilds();
    ~DeferModelBuilds();
    DeferModelBuilds(const DeferModelBuilds&) = delete;
    DeferModelBuilds& operator=(const DeferModelBuilds&) = delete;
    bool deferred() const;  // a build was skipped in this scope

private:
    bool m_outer;
    int m_count_before;
};

// True for the stand-in of a deferred waverider whose angle of attack is its maximum L/D (not
// known until the model is built). The spec readers then write "max_ld" where they would write
// the angle, and no resolved angle, so that a normalised spec made under DeferModelBuilds holds
// no placeholder: it reads again, with the model built, exactly as the spec posted. (A fan-out
// job's tasks are made from it in the HTTP thread; see Service::Impl::validate_cheaply.)
bool max_ld_angle_is_placeholder(const AerodynamicModel& model);

// Model builds started on this thread without a progress callback of their own (the simulate
// spec reader builds its waverider before the job has a context to report to) report to, and can
// be cancelled through, `progress` while this scope lives. run_job installs it, so DELETE and
// SIGTERM stop a run still building its model.
class BuildProgressScope {
public:
    explicit BuildProgressScope(std::function<void(double)> progress);
    ~BuildProgressScope();
    BuildProgressScope(const BuildProgressScope&) = delete;
    BuildProgressScope& operator=(const BuildProgressScope&) = delete;
    static const std::function<void(double)>* current();

private:
    std::function<void(double)> m_progress;
    const std::function<void(double)>* m_outer;
};

}  // namespace aga::api
