// Sweeps through a real agad (docs/studies.md, "Sweep"): cases stored as tasks and run on all
// workers, the table routes, a SIGKILL mid-sweep resumed without re-running finished cases, and the
// batch submission. The `sleep` job stands in for slow cases; no assertion depends on wall time.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>

#include "aga/api/job.hpp"
#include "aga/server/store.hpp"
#include "daemon_process.hpp"

using aga::test::Daemon;
using aga::test::json;
using aga::test::Reply;
using aga::test::TempDir;

namespace {

json sleep_sweep(std::size_t cases, double seconds) {
    json values = json::array();
    for (std::size_t k = 0; k < cases; ++k) values.push_back(seconds + 0.001 * static_cast<double>(k));
    return {{"type", "sweep"},
            {"spec",
             {{"base", {{"type", "sleep"}, {"spec", {{"seconds", seconds}}}}},
              {"axes", {{{"path", "seconds"}, {"values", values}}}},
              {"outputs", {"summary.slept_s"}}}}};
}

json mars_sweep() {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    json base = json::parse(in);
    base["type"] = "simulate";
    base.erase("name");
    base["spec"]["integrator"]["tolerance"] = 1e-8;
    base["spec"]["integrator"]["output_interval_s"] = 10.0;
    return {{"type", "sweep"},
            {"spec",
             {{"base", base},
              {"axes",
               {{{"path", "initial_state.velocity_mps"}, {"values", {8000.0, 10000.0}}},
                {{"path", "control.bank_deg"}, {"values", {0.0, 180.0}}}}},
              {"outputs", {"summary.exit_reason", "summary.velocity_bending_deg", "summary.max_g_load"}}}}};
}

struct SweepDaemon : ::testing::Test {
    TempDir dir;
    std::unique_ptr<Daemon> agad;
    void start(std::vector<std::string> args = {"--workers", "2"}) {
        agad = std::make_unique<Daemon>(dir.file("aga.db"), dir.file("agad.log"), std::move(args));
        agad->start();
    }
    json cases(const std::string& id) { return agad->get("/v1/jobs/" + id + "/cases").doc()["cases"]; }
    void TearDown() override {
        if (HasFailure() && agad)
            std::cerr << "---- agad log ----\n" << agad->log() << "------------------\n";
    }
};

}  // namespace

TEST_F(SweepDaemon, TableEqualsTheInProcessRunAndEachCaseIsServed) {
    start();
    const json job = mars_sweep();
    const std::string id = agad->submit(job);
    const json done = agad->wait_finished(id, 300);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    EXPECT_EQ(done["progress"], 1.0);
    const json table = agad->get("/v1/jobs/" + id + "/table").doc();
    const auto local = aga::api::run_job(job);
    EXPECT_EQ(table, local.result["table"]);
    ASSERT_EQ(table["rows"].size(), 4u);

    const Reply csv = agad->get("/v1/jobs/" + id + "/table?format=csv");
    EXPECT_EQ(csv.status, 200);
    EXPECT_EQ(csv.header("Content-Type"), "text/csv");
    EXPECT_EQ(csv.body, aga::api::table_to_csv(local.result["table"]));

    // Case 3 is (10000 m/s, bank 180): its full result is that job's result.
    json single = job["spec"]["base"];
    single["spec"]["initial_state"]["velocity_mps"] = 10000.0;
    single["spec"]["control"]["bank_deg"] = 180.0;
    const Reply c3 = agad->get("/v1/jobs/" + id + "/cases/3/result");
    ASSERT_EQ(c3.status, 200);
    EXPECT_EQ(c3.doc()["summary"], aga::api::run_job(single).result["summary"]);
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/cases/4/result").status, 404);
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/table?format=xml").status, 400);
}

TEST_F(SweepDaemon, CasesRunOnAllWorkersAndAFailingCaseIsARow) {
    start();
    json job = sleep_sweep(6, 0.3);
    job["spec"]["axes"].push_back({{"path", "fail"}, {"values", {false, true}}});  // 12 cases
    job["spec"]["axes"][0]["values"] = {0.3, 0.31, 0.32};                          // 6 cases
    const std::string id = agad->submit(job);
    std::size_t most_running = 0;
    json doc;
    double last_progress = 0.0;
    do {
        std::size_t running = 0;
        for (const auto& c : cases(id)) running += c["status"] == "running";
        most_running = std::max(most_running, running);
        doc = agad->get("/v1/jobs/" + id).doc();
        EXPECT_GE(doc["progress"].get<double>(), last_progress);  // cases done / cases, never back
        last_progress = doc["progress"].get<double>();
    } while (!aga::test::is_finished(doc));
    EXPECT_EQ(doc["status"], "succeeded");
    EXPECT_EQ(most_running, 2u);  // two workers, both on the one sweep
    const json rows = agad->get("/v1/jobs/" + id + "/table").doc()["rows"];
    ASSERT_EQ(rows.size(), 6u);
    for (std::size_t k = 0; k < 6; ++k) {
        EXPECT_EQ(rows[k][3], k % 2 ? "failed" : "succeeded");
        if (k % 2) {
            EXPECT_EQ(rows[k][4], "sleep job asked to fail");
        }
    }
    const Reply failed = agad->get("/v1/jobs/" + id + "/cases/1/result");
    EXPECT_EQ(failed.status, 409);
    EXPECT_EQ(failed.doc()["error"]["code"], "case_failed");
}

TEST_F(SweepDaemon, KilledMidSweepResumesWithTheUnfinishedCasesOnly) {
    start();
    const std::string id = agad->submit(sleep_sweep(10, 0.4));
    // Wait until some cases are stored and some are not.
    json before;
    agad->wait_for(id, [&](const json&) {
        before = cases(id);
        std::size_t done = 0;
        for (const auto& c : before) done += c["status"] == "succeeded";
        return done >= 3;
    });
    agad->kill9();
    std::map<int, json> finished;
    for (const auto& c : before)
        if (c["status"] == "succeeded") finished[c["index"].get<int>()] = c;
    ASSERT_LT(finished.size(), 10u) << "the sweep finished before the kill";
    // Cases stored before the kill (a few more may have finished after the snapshot), read from
    // the store itself: the daemon is dead, so its file is final. The log is no witness for this,
    // since a case's "task.succeeded" line is written after its commit and a kill between the two
    // leaves a stored case with no line (seen under load).
    std::set<int> stored_before;
    {
        const auto store = aga::server::open_store(dir.file("aga.db"));
        for (const auto& t : store->tasks(id, false))
            if (t.status == "succeeded") stored_before.insert(t.index);
    }
    const std::size_t events_before = agad->log_events("task.succeeded").size();
    for (const auto& [k, c] : finished) EXPECT_EQ(stored_before.count(k), 1u) << k;

    start();
    const json done = agad->wait_finished(id, 120);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    const json after = cases(id);
    ASSERT_EQ(after.size(), 10u);
    for (const auto& c : after) {
        EXPECT_EQ(c["status"], "succeeded");
        const int k = c["index"].get<int>();
        if (finished.count(k)) {
            // Stored before the kill: never run again.
            EXPECT_EQ(c["attempt"], 1) << k;
            EXPECT_EQ(c["finished_at"], finished[k]["finished_at"]) << k;
        }
    }
    // After the restart only the cases not stored before ran, each once.
    const auto events = agad->log_events("task.succeeded");
    std::set<int> rerun;
    for (std::size_t i = events_before; i < events.size(); ++i) {
        const int k = events[i]["task"].get<int>();
        EXPECT_EQ(stored_before.count(k), 0u) << "case " << k << " ran again";
        EXPECT_TRUE(rerun.insert(k).second) << "case " << k << " ran twice";
    }
    EXPECT_EQ(rerun.size() + stored_before.size(), 10u);
    const json rows = agad->get("/v1/jobs/" + id + "/table").doc()["rows"];
    for (std::size_t k = 0; k < rows.size(); ++k) EXPECT_DOUBLE_EQ(rows[k][1].get<double>(), 0.4 + 0.001 * k);
}

TEST_F(SweepDaemon, InvalidSweepsAreRefusedNamingTheField) {
    start({"--workers", "1", "--max-sweep-cases", "8"});
    EXPECT_EQ(agad->get("/v1/version").doc()["limits"]["max_sweep_cases"], 8);
    const auto expect_field = [&](const json& job, const std::string& field, const std::string& words) {
        const Reply r = agad->post_json("/v1/jobs", job);
        EXPECT_EQ(r.status, 400) << r.body;
        EXPECT_EQ(r.doc()["error"].value("field", ""), field) << r.body;
        EXPECT_NE(r.doc()["error"].value("message", "").find(words), std::string::npos) << r.body;
    };
    json grid = sleep_sweep(3, 0.1);
    grid["spec"]["axes"].push_back({{"path", "fail"}, {"values", {false, true, false}}});
    expect_field(grid, "spec.axes", "9 cases; this agad allows at most 8");
    expect_field(sleep_sweep(9, 0.1), "spec.axes[0].values", "at most 8");
    json unknown = sleep_sweep(2, 0.1);
    unknown["spec"]["axes"][0]["path"] = "duration";
    expect_field(unknown, "spec.axes[0].path", "not a key");
    json empty = sleep_sweep(2, 0.1);
    empty["spec"]["axes"][0]["values"] = json::array();
    expect_field(empty, "spec.axes[0].values", "empty");
    json count0 = sleep_sweep(2, 0.1);
    count0["spec"]["axes"][0] = {{"path", "seconds"}, {"from", 0}, {"to", 1}, {"count", 0}};
    expect_field(count0, "spec.axes[0].count", "count");
    json range = sleep_sweep(2, 0.1);
    range["spec"]["axes"][0]["values"] = {0.1, 0.2, 601.0};
    expect_field(range, "spec.base.spec.seconds", "case 2 of 3");
    EXPECT_EQ(agad->get("/v1/jobs").doc()["jobs"].size(), 0u);
}

TEST_F(SweepDaemon, BatchSubmitsAllOrNothingWithIdempotencyKeys) {
    start({"--workers", "1"});
    json batch = json::array();
    for (int i = 0; i < 3; ++i)
        batch.push_back({{"job", {{"type", "sleep"}, {"spec", {{"seconds", 0.01 * i}}}}},
                         {"idempotency_key", "k" + std::to_string(i)}});
    json bad = batch;
    bad[1]["job"]["spec"]["seconds"] = -1;
    const Reply refused = agad->post_json("/v1/jobs:batch", bad);
    EXPECT_EQ(refused.status, 400) << refused.body;
    EXPECT_EQ(refused.doc()["error"]["field"], "[1].job.spec.seconds");
    EXPECT_EQ(agad->get("/v1/jobs").doc()["jobs"].size(), 0u);  // nothing accepted

    const Reply first = agad->post_json("/v1/jobs:batch", batch);
    ASSERT_EQ(first.status, 202) << first.body;
    const json jobs = first.doc()["jobs"];
    ASSERT_EQ(jobs.size(), 3u);
    for (const auto& j : jobs) EXPECT_EQ(j["replayed"], false);
    const Reply again = agad->post_json("/v1/jobs:batch", batch);
    ASSERT_EQ(again.status, 202);
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(again.doc()["jobs"][i]["id"], jobs[i]["id"]);
        EXPECT_EQ(again.doc()["jobs"][i]["replayed"], true);
    }
    json conflict = batch;
    conflict[2]["job"]["spec"]["seconds"] = 0.5;
    const Reply c = agad->post_json("/v1/jobs:batch", conflict);
    EXPECT_EQ(c.status, 409);
    EXPECT_EQ(c.doc()["error"]["field"], "[2].idempotency_key");
    for (const auto& j : jobs) EXPECT_EQ(agad->wait_finished(j["id"])["status"], "succeeded");
    EXPECT_EQ(agad->get("/v1/jobs").doc()["jobs"].size(), 3u);
}

// A montecarlo with chunk_samples (docs/scale.md, "Fan-out") runs as tasks (chunks of samples) on
// every worker; killed mid-run it resumes with the unfinished chunks, and the result equals, key
// for key, the same spec run whole in-process (no chunks), except the run time.
TEST_F(SweepDaemon, MonteCarloChunksEqualTheWholeRunAcrossAKill) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_hold_tracking.json");
    json whole = json::parse(in);
    whole["spec"]["samples"] = 50;
    whole["spec"]["threads"] = 1;
    json chunked = whole;
    chunked["spec"]["chunk_samples"] = 3;  // 17 chunks, the last one of 2 samples
    start();
    const std::string id = agad->submit(chunked);
    std::size_t done_before = 0;
    agad->wait_for(id, [&](const json&) {
        done_before = 0;
        for (const auto& c : cases(id)) done_before += c["status"] == "succeeded";
        return done_before >= 2;
    });
    agad->kill9();
    ASSERT_LT(done_before, 17u) << "the run finished before the kill";
    start();
    const json done = agad->wait_finished(id, 300);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    EXPECT_EQ(done["progress"], 1.0);
    const json chunks = cases(id);
    ASSERT_EQ(chunks.size(), 17u);
    for (const auto& c : chunks) EXPECT_EQ(c["status"], "succeeded");

    json fanned = agad->get("/v1/jobs/" + id + "/result").doc();
    json local = aga::api::run_job(whole).result;
    ASSERT_TRUE(fanned["summary"]["wall_s"].is_number());
    for (json* r : {&fanned, &local}) r->at("summary").erase("wall_s");
    EXPECT_EQ(fanned["spec"]["chunk_samples"], 3);
    fanned["spec"].erase("chunk_samples");
    EXPECT_EQ(fanned["samples"].size(), 50u);
    EXPECT_EQ(fanned, local);  // bit for bit: JSON numbers round-trip exactly
}

// An optimize with island_tasks (docs/scale.md, "Fan-out") runs one task per seed on every worker;
// the aggregate joins the islands as the planner does, and the result (Pareto front, islands,
// chosen solution and its pass) equals the islands run together in-process, the run times aside.
TEST_F(SweepDaemon, OptimizeIslandsAsTasksEqualTheArchipelagoRun) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/optimize_mars_9kms.json");
    json whole = json::parse(in);
    whole.erase("name");
    whole["spec"]["population"] = 20;
    whole["spec"]["neighbourhood"] = 4;
    whole["spec"]["generations"] = 6;
    whole["spec"]["seeds"] = {3, 1, 4};
    json fanned_job = whole;
    fanned_job["spec"]["island_tasks"] = true;
    start();
    const std::string id = agad->submit(fanned_job);
    const json done = agad->wait_finished(id, 300);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    const json islands = cases(id);
    ASSERT_EQ(islands.size(), 3u);
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/trajectory").status, 200);
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/trajectory?pass=ga").status, 200);

    json fanned = agad->get("/v1/jobs/" + id + "/result").doc();
    json local = aga::api::run_job(whole).result;
    for (json* r : {&fanned, &local}) {
        ASSERT_TRUE(r->at("summary")["wall_s"].is_number());
        r->at("summary").erase("wall_s");
        r->at("summary").erase("evaluations_per_s");  // evaluations over wall_s
    }
    EXPECT_EQ(fanned["spec"]["island_tasks"], true);
    fanned["spec"].erase("island_tasks");
    EXPECT_EQ(fanned["islands"].size(), 3u);
    EXPECT_EQ(fanned, local);
}

// A patch with optimize.island_tasks (docs/scale.md, "Fan-out") runs each island of its embedded
// optimisation as a task; the aggregate flies the leg with the best champion, and the result equals
// the islands run together in-process.
TEST_F(SweepDaemon, PatchIslandsAsTasksEqualTheWholeRun) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/patch_rosetta_mars_optimize.json");
    json whole = json::parse(in);
    whole.erase("name");
    whole["spec"]["optimize"]["population"] = 8;
    whole["spec"]["optimize"]["generations"] = 3;
    whole["spec"]["optimize"]["islands"] = 3;
    json fanned_job = whole;
    fanned_job["spec"]["optimize"]["island_tasks"] = true;
    start();
    const std::string id = agad->submit(fanned_job);
    const json done = agad->wait_finished(id, 300);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    ASSERT_EQ(cases(id).size(), 3u);
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/trajectory").status, 200);

    json fanned = agad->get("/v1/jobs/" + id + "/result").doc();
    json local = aga::api::run_job(whole).result;
    EXPECT_EQ(fanned["spec"]["optimize"]["island_tasks"], true);
    fanned["spec"]["optimize"].erase("island_tasks");
    ASSERT_EQ(fanned["optimisation"]["islands"].size(), 3u) << fanned["optimisation"].dump();
    EXPECT_EQ(fanned, local);
}
