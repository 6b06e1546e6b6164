// Nothing heavy runs in agad's HTTP threads (docs/reliability.md, "HTTP: slow clients and oversized
// bodies"): agad validates a POST with deferred model builds (ValidationContext::models =
// ModelBuilds::defer), so a waverider that is not cached is not built in the HTTP thread; a job that
// fans out into tasks (sweep, Monte Carlo chunks, optimize and patch islands) gets its tasks from
// that validation (server/src/job_routes.cpp, submit_request). These tests hold the promise that
// makes this safe: the tasks made without the model are, once each is validated with the model
// built (as every task is before it runs), the tasks made with it -- so they fly the same passes --
// and making them built nothing. The waverider flies at its maximum L/D, the one value only the
// built model knows, so a deferred task that carried a stand-in angle there would fly a different
// pass.
#include <gtest/gtest.h>

#include "aga/api/aero_json.hpp"
#include "aga/api/job.hpp"
#include "example_job.hpp"

using aga::api::json;

namespace {

json example(const std::string& name) { return aga::api::testing::example_job(name); }

// A small waverider at maximum L/D (no "angle_of_attack"), with a mesh no other test builds, so
// that it is not in the process-wide cache when the test starts.
json fresh_waverider(int stations) {
    return {{"model", "waverider"},
            {"geometry",
             {{"type", "waverider"},
              {"width_m", 2.0},
              {"length_m", 5.0},
              {"n", 0.5},
              {"wedge_angle_deg", 5.0},
              {"shock_angle_deg", 9.0}}},
            {"mesh", {{"streamwise_stations", stations}, {"spanwise_intervals", 5}}},
            {"grids", {{"alpha_deg", {0, 4, 8, 12, 16}}, {"mach", {2, 10, 30}}, {"speed_ratio", {1, 10}}}}};
}

struct Made {
    json validated;
    std::vector<json> tasks;
};

aga::api::ValidationContext deferring() {
    aga::api::ValidationContext ctx;
    ctx.models = aga::api::ModelBuilds::defer;
    return ctx;
}

Made validate_and_expand(const json& job, const aga::api::ValidationContext& ctx = {}) {
    Made m;
    const aga::api::ParsedJob parsed = aga::api::parse_job(job, ctx);
    m.validated = parsed.job;
    m.tasks = parsed.type->tasks(parsed.spec, ctx);
    return m;
}

// What the daemon's HTTP thread does (deferred), then what a worker does with the model built.
void expect_tasks_independent_of_the_build(const json& job, std::size_t expected_tasks) {
    auto& cache = aga::api::waverider_cache();
    const std::size_t builds_before = cache.builds();
    const Made deferred = validate_and_expand(job, deferring());
    EXPECT_EQ(cache.builds(), builds_before) << "the deferred validation built a model";
    ASSERT_EQ(deferred.tasks.size(), expected_tasks);

    const Made built = validate_and_expand(job);
    // One build: the model was not cached before (else the test proves nothing).
    EXPECT_EQ(cache.builds(), builds_before + 1);
    ASSERT_EQ(built.tasks.size(), expected_tasks);
    for (std::size_t k = 0; k < expected_tasks; ++k) {
        SCOPED_TRACE("task " + std::to_string(k));
        EXPECT_EQ(aga::api::validate_job(deferred.tasks[k]), aga::api::validate_job(built.tasks[k]));
    }
    // What the worker validates before it aggregates: the job as posted (a deferred build stores
    // it so) gives the spec of the job validated with the model.
    EXPECT_EQ(aga::api::validate_job(job), built.validated);
}

// Every waverider object in `j` (a vehicle's, a sweep base's) replaced by a fresh one.
int replace_waveriders(json& j, int& stations) {
    int replaced = 0;
    if (j.is_object()) {
        for (auto it = j.begin(); it != j.end(); ++it) {
            if (it.key() == "aerodynamics" && it.value().is_object() &&
                it.value().value("model", "") == "waverider") {
                it.value() = fresh_waverider(stations++);
                ++replaced;
            } else {
                replaced += replace_waveriders(it.value(), stations);
            }
        }
    } else if (j.is_array()) {
        for (auto& e : j) replaced += replace_waveriders(e, stations);
    }
    return replaced;
}

// What agad stores for a POST whose model build was deferred is that validation's normalised
// job: read again with the model built (as the worker does before it runs the job), it must be
// the job validated with the model. For every example that flies a waverider, at its maximum L/D.
TEST(DeferredBuilds, TheDeferredNormalisedJobIsTheJobValidatedWithTheModel) {
    const char* names[] = {"corridor_chart_mars.json",
                           "corridor_rosetta_mars.json",
                           "mars_waverider.json",
                           "montecarlo_mars_hold_tracking.json",
                           "optimize_jupiter_72kms_waverider_hold.json",
                           "optimize_mars_9kms_waverider_hold.json",
                           "patch_rosetta_mars.json",
                           "patch_rosetta_mars_aga.json",
                           "patch_rosetta_mars_optimize.json",
                           "patch_rosetta_mars_vinf.json",
                           "patch_ulysses_jupiter.json",
                           "patch_ulysses_jupiter_aga.json",
                           "patch_ulysses_jupiter_optimize.json",
                           "sweep_window_earth_jupiter.json",
                           "sweep_window_earth_mars.json"};
    int stations = 20;
    for (const char* name : names) {
        SCOPED_TRACE(name);
        json job = example(name);
        ASSERT_GE(replace_waveriders(job, stations), 1);
        auto& cache = aga::api::waverider_cache();
        const std::size_t builds_before = cache.builds();
        const json deferred = aga::api::validate_job(job, deferring());
        EXPECT_EQ(cache.builds(), builds_before) << "the deferred validation built a model";
        EXPECT_EQ(aga::api::validate_job(deferred), aga::api::validate_job(job));
        EXPECT_GT(cache.builds(), builds_before) << "the model was cached already: the test proves nothing";
    }
}

TEST(DeferredBuilds, MonteCarloChunksAreTheChunksMadeWithTheModel) {
    json job = example("montecarlo_mars_hold_tracking.json");
    job["spec"]["samples"] = 4;
    job["spec"]["chunk_samples"] = 2;
    job["spec"]["vehicle"]["aerodynamics"] = fresh_waverider(11);
    // The reference law's angle of attack defaults to the model's (its maximum L/D).
    job["spec"]["control"]["reference"].erase("angle_of_attack_deg");
    expect_tasks_independent_of_the_build(job, 2);

    // And a chunk flies the same samples either way (bit for bit).
    const Made deferred = validate_and_expand(job, deferring());
    const Made built = validate_and_expand(job);
    const aga::api::JobContext ctx;
    const aga::api::TaskResult a = aga::api::run_task(deferred.tasks[1], ctx);
    const aga::api::TaskResult b = aga::api::run_task(built.tasks[1], ctx);
    ASSERT_TRUE(a.succeeded) << a.error;
    ASSERT_TRUE(b.succeeded) << b.error;
    json ra = a.result, rb = b.result;
    ra.erase("wall_s");
    rb.erase("wall_s");
    EXPECT_EQ(ra, rb);
}

TEST(DeferredBuilds, OptimizeIslandsAreTheIslandsMadeWithTheModel) {
    json job = example("optimize_mars_9kms_waverider_hold.json");
    job["spec"].update(json{{"population", 8},
                            {"neighbourhood", 3},
                            {"generations", 2},
                            {"seeds", {3, 5}},
                            {"island_tasks", true}});
    job["spec"]["vehicle"]["aerodynamics"] = fresh_waverider(12);
    expect_tasks_independent_of_the_build(job, 2);
}

TEST(DeferredBuilds, PatchIslandsAreTheIslandsMadeWithTheModel) {
    json job = example("patch_rosetta_mars_optimize.json");
    job["spec"]["optimize"]["island_tasks"] = true;
    job["spec"]["vehicle"]["aerodynamics"] = fresh_waverider(13);
    const std::size_t islands = aga::api::validate_job(example("patch_rosetta_mars_optimize.json"))["spec"]
                                    .at("optimize")
                                    .at("islands")
                                    .get<std::size_t>();
    expect_tasks_independent_of_the_build(job, islands);
}

TEST(DeferredBuilds, SweepCasesAreTheCasesMadeWithTheModel) {
    json job = example("sweep_window_earth_mars.json");
    job["spec"]["base"]["spec"]["vehicle"]["aerodynamics"] = fresh_waverider(14);
    job["spec"]["base"]["spec"]["control"].erase("angle_of_attack_deg");
    const aga::api::ParsedJob v = aga::api::parse_job(example("sweep_window_earth_mars.json"), {});
    const std::size_t cases = v.type->tasks(v.spec, {}).size();
    expect_tasks_independent_of_the_build(job, cases);
}

}  // namespace
