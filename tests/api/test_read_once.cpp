// A run reads its spec once: the settings read when a job is parsed are the ones it flies.
// Counted with the readers' own counters (aga/api/simulate_spec.hpp, spec_reads).
#include <gtest/gtest.h>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "example_job.hpp"

namespace {

using aga::api::json;
using aga::api::testing::example_job;

struct Reads {
    std::size_t simulate, patch;
};

Reads now() { return {aga::api::spec_reads().simulate.load(), aga::api::spec_reads().patch.load()}; }

Reads since(const Reads& before) {
    const Reads n = now();
    return {n.simulate - before.simulate, n.patch - before.patch};
}

json small_patch_sweep(std::size_t cases) {
    json job = example_job("patch_rosetta_mars.json");
    json values = json::array();
    for (std::size_t k = 0; k < cases; ++k) values.push_back(60.0 + 5.0 * static_cast<double>(k));
    return {{"type", "sweep"},
            {"spec",
             {{"base", job},
              {"axes", {{{"path", "control.bank_deg"}, {"values", values}}}},
              {"outputs", {"summary.outcome"}}}}};
}

}  // namespace

// `aga run` of a patch job: the patch spec is read once and its pass keys once (an entry_state
// arrival's initial state on its own, against the pass's body); the passes are made from those
// settings (simulate_spec_at), not written out and read back.
TEST(ReadOnce, PatchRunReadsItsSpecOnce) {
    const json job = example_job("patch_rosetta_mars.json");
    aga::api::run_job(job);  // the waverider database, built once per process
    const Reads before = now();
    const aga::api::JobOutput out = aga::api::run_job(job);
    const Reads r = since(before);
    EXPECT_EQ(r.patch, 1u);
    EXPECT_EQ(r.simulate, 1u);  // the pass keys (the arrival's initial state against their body)
    EXPECT_EQ(out.result.at("summary").at("aga").at("outcome"), "flyby");
}

// The daemon's path: the POST reads the spec (a reader builds no model), the worker reads the
// stored normalised spec once more and runs what it read.
TEST(ReadOnce, PatchWorkerReadsTheStoredSpecOnce) {
    const json job = example_job("patch_rosetta_mars_vinf.json");
    const json stored = aga::api::validate_job(job);
    const aga::api::JobType* type = aga::api::find_job_type("patch");
    aga::api::JobContext ctx;
    const Reads before = now();
    const aga::api::ParsedSpec spec = type->read(stored.at("spec"), ctx.validation());
    type->run(spec, ctx);
    const Reads r = since(before);
    EXPECT_EQ(r.patch, 1u);
    EXPECT_EQ(r.simulate, 1u);  // a v_infinity arrival has no initial state of its own
}

// A sweep: each case is read once when it runs, and the aggregate reads the sweep (its base
// once), not every case again.
TEST(ReadOnce, SweepCaseReadOnceAndAggregateReadsNoCase) {
    const std::size_t cases = 3;
    const aga::api::ParsedJob parsed = aga::api::parse_job(small_patch_sweep(cases), {});
    const std::vector<json> tasks = parsed.type->tasks(parsed.spec, {});
    ASSERT_EQ(tasks.size(), cases);
    std::vector<aga::api::TaskResult> results;
    Reads before = now();
    for (const auto& t : tasks) results.push_back(aga::api::run_task(t));
    Reads r = since(before);
    EXPECT_EQ(r.patch, cases);
    EXPECT_EQ(r.simulate, cases);  // each case: its pass keys
    for (const auto& res : results) EXPECT_TRUE(res.succeeded) << res.error;

    before = now();
    aga::api::JobContext ctx;
    const aga::api::ParsedSpec stored = parsed.type->read(parsed.job.at("spec"), ctx.validation());
    const json table = parsed.type->aggregate(stored, results, ctx).result.at("table");
    r = since(before);
    EXPECT_EQ(r.patch, 1u);  // the base, once
    EXPECT_EQ(table.at("rows").size(), cases);
}
