// The life of a job as the daemon and `aga` see it, for every job type: progress only moves
// forward inside [0, 1] and ends at 1, and a cancel flipped from another thread while a long job
// is really computing (after it reported progress) stops it with Cancelled within a bounded time.
// The runners are called exactly as the daemon's workers call them (JobContext callbacks).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

#include "aga/api/job.hpp"

using aga::api::JobContext;
using aga::api::json;

namespace {

using steady = std::chrono::steady_clock;

json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    EXPECT_TRUE(in) << name;
    return json::parse(in);
}

// The Table 7.1 Mars 9 km/s arrival (examples/mars_9kms.json) as a job of `type`.
json mars(const std::string& type) {
    json j = example("mars_9kms.json");
    j["type"] = type;
    j.erase("name");
    return j;
}

json optimize_job(int population, int generations) {
    json j = mars("optimize");
    j["spec"].erase("control");
    j["spec"]["initial_state"]["flight_path_angle_deg"] = -11.5;
    j["spec"]["nodes"] = 4;
    j["spec"]["population"] = population;
    j["spec"]["generations"] = generations;
    j["spec"]["neighbourhood"] = 4;
    j["spec"]["seed"] = 7;
    j["spec"]["flight_path_angle_bounds_deg"] = {-11.8, -11.2};
    return j;
}

json montecarlo_job(int samples, std::optional<int> tune_generations = std::nullopt) {
    json j = example("montecarlo_mars_drag_tracking.json");
    j.erase("name");
    j["spec"]["samples"] = samples;
    j["spec"]["keep_samples"] = false;
    if (tune_generations)
        j["spec"]["tune"] = {
            {"population", 8}, {"generations", *tune_generations}, {"cases", 2}, {"seed", 3}};
    return j;
}

// Rosetta at Mars (seed Table 8.1, as tests/patch/test_patch_job.cpp flies it), built-in
// ephemeris; with `generations` the control is found by the embedded optimisation.
json patch_job(std::optional<int> generations = std::nullopt) {
    json j = json::parse(R"({"type": "patch", "spec": {
      "body": "Mars",
      "arrival": {"type": "entry_state", "epoch": "2007-02-25T01:54:00 UTC",
                  "initial_state": {"altitude_m": 162600.0, "latitude_deg": 45.07, "longitude_deg": -37.9,
                                    "velocity_mps": 10270.0, "flight_path_angle_deg": -13.0, "heading_deg": -78.05}},
      "vehicle": {"mass_kg": 800.0, "reference_area_m2": 6.67, "reference_area_scale": 10.0, "nose_radius_m": 1.0,
                  "aerodynamics": {"model": "constant", "cl": 0.2215, "cd": 0.63}},
      "atmosphere": {"model": "exponential"},
      "control": {"type": "constant", "bank_deg": 0.0},
      "integrator": {"max_time_s": 20000.0}
    }})");
    if (generations) {
        j["spec"].erase("control");
        j["spec"]["optimize"] = {{"objective", "min_heliocentric_speed"}, {"nodes", 3},   {"population", 8},
                                 {"generations", *generations},           {"islands", 1}, {"seed", 5}};
    }
    return j;
}

// An aerodb job on a waverider no other test builds (the model cache would answer at once), on
// `alpha` x `mach` grids.
json aerodb_job(double n, int alphas, int machs) {
    json alpha = json::array(), mach = json::array();
    for (int i = 0; i < alphas; ++i) alpha.push_back(-10.0 + 20.0 * i / std::max(1, alphas - 1));
    for (int i = 0; i < machs; ++i) mach.push_back(5.0 + 35.0 * i / std::max(1, machs - 1));
    return {{"type", "aerodb"},
            {"spec",
             {{"geometry",
               {{"type", "waverider"},
                {"width_m", 2.0},
                {"length_m", 5.0},
                {"n", n},
                {"wedge_angle_deg", 5.0},
                {"shock_angle_deg", 9.0}}},
              {"grids", {{"alpha_deg", alpha}, {"mach", mach}, {"speed_ratio", {5, 20}}}}}}};
}

// Every reported fraction, from whatever thread reports it.
struct Recorder {
    std::mutex m;
    std::vector<double> values;
    void operator()(double f) {
        std::lock_guard<std::mutex> lk(m);
        values.push_back(f);
    }
};

// `min_reports`: a job that computes reports its start and its end at least; one served from a
// cache may report its end only.
void expect_forward_progress(const std::string& what, const json& job, std::size_t min_reports = 2) {
    SCOPED_TRACE(what);
    Recorder rec;
    JobContext ctx;
    ctx.progress = [&](double f) { rec(f); };
    aga::api::run_job(job, ctx);
    const std::vector<double>& p = rec.values;
    ASSERT_GE(p.size(), min_reports);
    for (std::size_t i = 0; i < p.size(); ++i) {
        EXPECT_TRUE(std::isfinite(p[i]) && p[i] >= 0.0 && p[i] <= 1.0) << "report " << i << " = " << p[i];
        if (i > 0) {
            EXPECT_GE(p[i], p[i - 1]) << "report " << i << " goes back from " << p[i - 1] << " to " << p[i];
        }
    }
    EXPECT_DOUBLE_EQ(p.back(), 1.0);
}

}  // namespace

TEST(JobProgress, NeverGoesBackAndEndsAtOne) {
    expect_forward_progress("sleep", {{"type", "sleep"}, {"spec", {{"seconds", 0.2}}}});
    expect_forward_progress("simulate", mars("simulate"));
    expect_forward_progress("compare", mars("compare"));
    expect_forward_progress("aerodb (built)", aerodb_job(0.43, 5, 3));
    expect_forward_progress("aerodb (cached)", aerodb_job(0.43, 5, 3), 1);
    expect_forward_progress("optimize", optimize_job(8, 3));
    expect_forward_progress("montecarlo", montecarlo_job(6));
    expect_forward_progress("montecarlo with tuning", montecarlo_job(4, 2));
    expect_forward_progress("patch", patch_job());
    // The embedded optimisation reports up to 0.9 and the two passes after it must not step
    // back (they once reported 0.95 then 0.9).
    expect_forward_progress("patch with embedded optimisation", patch_job(2));
}

namespace {

// How long a runner may take to notice a cancel and return. The check points are a generation
// (optimize: 8 passes), one pass per island (patch), the 20 ms poll plus the passes in flight
// (montecarlo, whose passes poll the flag themselves) and one alpha column (aerodb): well under a
// second on an idle machine; the bound leaves room for a loaded CI machine.
constexpr double stop_bound_s = 2.0;

struct MidRun {
    bool cancelled = false;  // the runner threw Cancelled
    std::string other;       // or what else happened ("finished", another exception)
    double progress_at_cancel = 0;
    double stop_s = 0;  // from the flag flipping to the runner returning
};

// Runs `job` in a thread the way a daemon worker does, waits until it has reported progress above
// `after` (so it is computing, not starting), flips the cancel flag from this thread and times how
// long the runner takes to give up.
MidRun cancel_mid_run(const json& job, double after) {
    std::atomic<bool> cancel{false}, done{false};
    std::atomic<double> progress{0.0};
    MidRun out;
    steady::time_point returned;
    JobContext ctx;
    ctx.progress = [&](double f) { progress.store(f); };
    ctx.cancelled = [&] { return cancel.load(); };
    std::thread worker([&] {
        try {
            aga::api::run_job(job, ctx);
            out.other = "finished";
        } catch (const aga::api::Cancelled&) {
            out.cancelled = true;
        } catch (const std::exception& e) {
            out.other = e.what();
        }
        returned = steady::now();
        done = true;
    });
    const auto deadline = steady::now() + std::chrono::seconds(120);  // guards a hang only
    while (!done && progress.load() <= after && steady::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    out.progress_at_cancel = progress.load();
    const auto flipped = steady::now();
    cancel = true;
    worker.join();
    out.stop_s = std::chrono::duration<double>(returned - flipped).count();
    std::printf("cancel at progress %.4f: stopped in %.3f s\n", out.progress_at_cancel, out.stop_s);
    return out;
}

void expect_cancelled_mid_run(const std::string& what, const json& job, double after, double before = 1.0) {
    SCOPED_TRACE(what);
    const MidRun r = cancel_mid_run(job, after);
    EXPECT_TRUE(r.cancelled) << "the runner did not throw Cancelled: " << r.other;
    EXPECT_GT(r.progress_at_cancel, after);
    EXPECT_LT(r.progress_at_cancel, before) << "cancelled too late to test a run in progress";
    EXPECT_LT(r.stop_s, stop_bound_s);
}

}  // namespace

// Each job below would run for minutes: it can only pass by stopping at the cancel.
TEST(JobCancel, OptimizeStopsMidRun) { expect_cancelled_mid_run("optimize", optimize_job(8, 2000), 0.0); }

TEST(JobCancel, MonteCarloStopsWhileSampling) {
    expect_cancelled_mid_run("montecarlo", montecarlo_job(100000), 0.0);
}

TEST(JobCancel, MonteCarloStopsWhileTuning) {
    // Tuning takes progress 0 .. 0.5; cancelled inside it.
    expect_cancelled_mid_run("montecarlo tuning", montecarlo_job(10, 5000), 0.0, 0.5);
}

TEST(JobCancel, PatchStopsInItsEmbeddedOptimisation) {
    // 0.1 is reported once the arrival is targeted; above it the optimisation is running.
    expect_cancelled_mid_run("patch", patch_job(5000), 0.1, 0.9);
}

TEST(JobCancel, AerodbStopsWhileBuildingItsDatabases) {
    expect_cancelled_mid_run("aerodb", aerodb_job(0.47, 1000, 200), 0.0);
}
