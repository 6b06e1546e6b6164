#pragma once
// (Kept apart from aero_json.hpp so that agad's HTTP layer can use it without Eigen.)

#include <functional>

namespace aga::api {

// Validation without building (issue 13: agad built a 1000 x 348 waverider mesh inside its HTTP
// handler, 56 s to the 202). While a DeferModelBuilds lives on this thread,
// parse_waverider_aerodynamics builds nothing that is not cached already: it checks the inputs
// (all of read_aero: ranges, limits, mesh topology) and returns a stand-in model, so values
// derived from the built model (the max-L/D angle of attack) are placeholders and the normalised
// spec must not be stored; deferred() tells whether that happened. The worker validates again,
// for real, before running.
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
