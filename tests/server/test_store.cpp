// The store class directly: transitions, idempotency, recovery, migrations, and the codecs.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>
#include <sstream>

#include "aga/api/job.hpp"
#include "aga/server/service.hpp"
#include "aga/server/store.hpp"
#include "aga/server/trajectory_codec.hpp"
#include "daemon_process.hpp"

using namespace aga::server;
using aga::test::TempDir;

namespace {

json job(const std::string& type = "sleep", std::optional<std::string> name = std::nullopt,
         json spec = {{"seconds", 0}}) {
    json j = {{"type", type}, {"spec", spec}};
    if (name) j["name"] = *name;
    return j;
}

std::string submit(Store& s, const json& j = job()) {
    const auto out = s.submit(j, std::nullopt, "h", 100);
    EXPECT_EQ(out.kind, SubmitOutcome::Kind::created);
    return out.id;
}

void exec_sql(const std::string& path, const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
    EXPECT_EQ(rc, SQLITE_OK) << (err ? err : "");
    sqlite3_free(err);
    sqlite3_close(db);
}

TEST(ServerStore, FreshDatabaseIsAtTheLatestSchemaInWalMode) {
    TempDir dir;
    Store s(dir.file("a.db"));
    EXPECT_EQ(s.schema_version(), Store::latest_schema_version());
    sqlite3* db = nullptr;
    sqlite3_open(dir.file("a.db").c_str(), &db);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
    sqlite3_finalize(st);
    sqlite3_close(db);
}

TEST(ServerStore, JobLifecycle) {
    TempDir dir;
    Store s(dir.file("a.db"));
    const std::string id = submit(s, job("sleep", "x"));
    auto rec = s.get(id);
    ASSERT_TRUE(rec);
    EXPECT_EQ(rec->status, "queued");
    EXPECT_EQ(rec->name, "x");
    EXPECT_EQ(rec->job["spec"]["seconds"], 0);

    auto claimed = s.claim_next();
    ASSERT_TRUE(claimed);
    EXPECT_EQ(claimed->id, id);
    EXPECT_EQ(claimed->status, "running");
    EXPECT_EQ(claimed->attempts, 1);
    EXPECT_FALSE(s.claim_next());  // nothing else queued

    s.set_progress(id, 1, 0.5);
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);
    s.set_progress(id, 7, 0.9);  // a stale attempt does not write
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);

    aga::api::TrajectoryTable t{{"t_s"}, {{0.0}, {1.0}}};
    ASSERT_TRUE(s.finish_succeeded(id, 1, {{"summary", {{"ok", true}}}}, encode_trajectory(t)));
    EXPECT_FALSE(s.finish_succeeded(id, 1, {{"summary", {}}}, std::nullopt));  // once only
    rec = s.get(id);
    EXPECT_EQ(rec->status, "succeeded");
    EXPECT_DOUBLE_EQ(rec->progress, 1.0);
    EXPECT_TRUE(rec->finished_at_ms);
    EXPECT_EQ(json::parse(*s.result_document(id))["summary"]["ok"], true);
    EXPECT_EQ(decode_trajectory(*s.trajectory_blob(id)).rows.size(), 2u);
    const json runs = s.runs(id);
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_EQ(runs[0]["outcome"], "succeeded");
}

TEST(ServerStore, QueueLimitAndIdempotency) {
    TempDir dir;
    Store s(dir.file("a.db"));
    const auto a = s.submit(job(), std::string("k1"), "h1", 2);
    ASSERT_EQ(a.kind, SubmitOutcome::Kind::created);
    const auto again = s.submit(job(), std::string("k1"), "h1", 2);
    EXPECT_EQ(again.kind, SubmitOutcome::Kind::existing);
    EXPECT_EQ(again.id, a.id);
    EXPECT_EQ(s.submit(job(), std::string("k1"), "other", 2).kind, SubmitOutcome::Kind::key_conflict);
    EXPECT_EQ(s.submit(job(), std::nullopt, "h", 2).kind, SubmitOutcome::Kind::created);
    EXPECT_EQ(s.submit(job(), std::nullopt, "h", 2).kind, SubmitOutcome::Kind::queue_full);
    // A replay of a known key is answered even when the queue is full.
    EXPECT_EQ(s.submit(job(), std::string("k1"), "h1", 2).kind, SubmitOutcome::Kind::existing);
    EXPECT_EQ(s.count_status("queued"), 2u);
}

TEST(ServerStore, CancelSemantics) {
    TempDir dir;
    Store s(dir.file("a.db"));
    const std::string queued = submit(s);
    EXPECT_EQ(s.cancel(queued), CancelOutcome::cancelled);
    EXPECT_EQ(s.cancel(queued), CancelOutcome::already_cancelled);
    EXPECT_FALSE(s.claim_next());  // a cancelled job never starts

    const std::string running = submit(s);
    ASSERT_TRUE(s.claim_next());
    EXPECT_EQ(s.cancel(running), CancelOutcome::cancelled);
    // The runner's late success is discarded: the job stays cancelled, no result appears.
    EXPECT_FALSE(s.finish_succeeded(running, 1, {{"summary", {}}}, std::nullopt));
    EXPECT_EQ(s.get(running)->status, "cancelled");
    EXPECT_FALSE(s.result_document(running));

    const std::string done = submit(s);
    ASSERT_TRUE(s.claim_next());
    ASSERT_TRUE(s.finish_failed(done, 1, "run_failed", "boom"));
    EXPECT_EQ(s.cancel(done), CancelOutcome::finished);
    EXPECT_EQ(s.get(done)->error_message, "boom");
    EXPECT_EQ(s.cancel("ffffffffffffffffffffffffffffffff"), CancelOutcome::not_found);
}

TEST(ServerStore, PurgeRemovesResultTrajectoryAndRuns) {
    TempDir dir;
    Store s(dir.file("a.db"));
    const std::string id = submit(s);
    ASSERT_TRUE(s.claim_next());
    ASSERT_TRUE(s.finish_succeeded(id, 1, {{"summary", {}}}, encode_trajectory({{"a"}, {{1.0}}})));
    EXPECT_TRUE(s.purge(id));
    EXPECT_FALSE(s.get(id));
    EXPECT_FALSE(s.result_document(id));
    EXPECT_FALSE(s.trajectory_blob(id));
    EXPECT_TRUE(s.runs(id).empty());
    EXPECT_FALSE(s.purge(id));
}

TEST(ServerStore, RecoveryRequeuesThenFailsAfterMaxAttempts) {
    TempDir dir;
    const std::string path = dir.file("a.db");
    std::string id;
    {
        Store s(path);
        id = submit(s);
        ASSERT_TRUE(s.claim_next());  // attempt 1, then "crash": the store is dropped
    }
    {
        Store s(path);
        EXPECT_EQ(s.recover(2), std::make_pair(1, 0));
        EXPECT_EQ(s.get(id)->status, "queued");
        ASSERT_TRUE(s.claim_next());  // attempt 2, crash again
        EXPECT_EQ(s.get(id)->attempts, 2);
    }
    {
        Store s(path);
        EXPECT_EQ(s.recover(2), std::make_pair(0, 1));
        const auto rec = s.get(id);
        EXPECT_EQ(rec->status, "failed");
        EXPECT_EQ(rec->error_code, "max_attempts");
        const json runs = s.runs(id);
        ASSERT_EQ(runs.size(), 2u);
        EXPECT_EQ(runs[0]["outcome"], "crashed");
        EXPECT_EQ(runs[1]["outcome"], "crashed");
    }
}

TEST(ServerStore, ShutdownRequeueDoesNotCountAnAttempt) {
    TempDir dir;
    Store s(dir.file("a.db"));
    const std::string id = submit(s);
    ASSERT_TRUE(s.claim_next());
    ASSERT_TRUE(s.requeue(id, 1));
    EXPECT_EQ(s.get(id)->status, "queued");
    EXPECT_EQ(s.get(id)->attempts, 0);
    EXPECT_FALSE(s.requeue(id, 1));  // no longer running
    EXPECT_EQ(s.claim_next()->attempts, 1);
    EXPECT_EQ(s.runs(id)[0]["outcome"], "interrupted");
}

TEST(ServerStore, ListAndResultsFilters) {
    TempDir dir;
    Store s(dir.file("a.db"));
    const json patch_result = {{"summary",
                                {{"velocity_bending_deg", 12.5},
                                 {"heliocentric",
                                  {{"before", {{"speed_mps", 20000.0}}},
                                   {"after_aga", {{"speed_mps", 21000.0}}},
                                   {"delta_speed_ga_mps", 500.0},
                                   {"delta_speed_aga_mps", 1000.0}}}}}};
    const json compare_result = {
        {"ga", {{"exit_reason", "exited_atmosphere"}, {"v_inf_out_mps", 1.0}}},
        {"aga", {{"exit_reason", "impact"}, {"v_inf_out_mps", 2.0}, {"max_g_load", 3.0}}}};
    const std::string p = submit(s, job("patch", "p", {{"body", "Mars"}}));
    const std::string c = submit(s, job("compare", "c", {{"body", {{"name", "Venus"}, {"radius_m", 6e6}}}}));
    const std::string q = submit(s, job("sleep", "q"));
    ASSERT_EQ(s.claim_next()->id, p);
    ASSERT_TRUE(s.finish_succeeded(p, 1, patch_result, std::nullopt));
    ASSERT_EQ(s.claim_next()->id, c);
    ASSERT_TRUE(s.finish_succeeded(c, 1, compare_result, std::nullopt));

    EXPECT_EQ(s.list({}).front().id, q);  // newest first
    EXPECT_EQ(s.list({std::string("succeeded"), std::nullopt, 100}).size(), 2u);
    EXPECT_EQ(s.list({std::nullopt, std::string("patch"), 100}).size(), 1u);
    EXPECT_EQ(s.list({std::nullopt, std::nullopt, 1}).size(), 1u);

    auto rows = s.results({});
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0].job_id, c);
    EXPECT_EQ(rows[0].body, "Venus");                     // a body object's name
    EXPECT_EQ(rows[0].columns["exit_reason"], "impact");  // compare's columns describe the AGA pass
    EXPECT_DOUBLE_EQ(rows[0].columns["max_g_load"].get<double>(), 3.0);
    EXPECT_EQ(rows[0].summary["ga"]["v_inf_out_mps"], 1.0);

    rows = s.results({std::nullopt, std::string("mars"), std::nullopt, std::nullopt, 100});
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_EQ(rows[0].job_id, p);
    EXPECT_DOUBLE_EQ(rows[0].columns["delta_speed_aga_mps"].get<double>(), 1000.0);
    EXPECT_DOUBLE_EQ(rows[0].columns["speed_after_aga_mps"].get<double>(), 21000.0);
    EXPECT_FALSE(rows[0].columns.contains("speed_after_ga_mps"));
    EXPECT_EQ(
        s.results({std::string("compare"), std::nullopt, std::nullopt, std::string("impact"), 100}).size(),
        1u);
    EXPECT_TRUE(s.results({std::nullopt, std::nullopt, std::string("nobody"), std::nullopt, 100}).empty());
}

TEST(ServerStoreMigrations, UpgradesAVersionOneDatabaseInPlace) {
    TempDir dir;
    const std::string path = dir.file("a.db");
    {
        Store old(path, {.busy_timeout_ms = 1000, .readers = 1, .migrate_to = 1});
        EXPECT_EQ(old.schema_version(), 1);
    }
    // Rows as a version-1 agad wrote them (no summary columns exist yet).
    exec_sql(path, R"sql(
INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts)
VALUES ('aa', 'patch', 'old', '{"type":"patch","name":"old","spec":{"body":"Earth"}}', 'succeeded', 1, 1, 1);
INSERT INTO results (job_id, type, name, body, finished_at, document)
VALUES ('aa', 'patch', 'old', 'Earth', 2,
        '{"summary":{"exit_reason":"exited_atmosphere","heliocentric":{"delta_speed_ga_mps":10.0,"delta_speed_aga_mps":20.0}}}');
INSERT INTO jobs (id, type, job, status, progress, created_at, attempts)
VALUES ('bb', 'sleep', '{"type":"sleep","spec":{"seconds":0}}', 'running', 0, 3, 1);
)sql");
    Store s(path);
    EXPECT_EQ(s.schema_version(), 4);
    const auto rows = s.results({});
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_EQ(rows[0].columns["exit_reason"], "exited_atmosphere");
    EXPECT_DOUBLE_EQ(rows[0].columns["delta_speed_aga_mps"].get<double>(), 20.0);
    EXPECT_DOUBLE_EQ(rows[0].columns["delta_speed_ga_mps"].get<double>(), 10.0);
    // The running job from the old version is recovered with the new job_runs table in place.
    EXPECT_EQ(s.recover(3), std::make_pair(1, 0));
    EXPECT_EQ(s.claim_next()->id, "bb");
    EXPECT_EQ(s.runs("bb").size(), 1u);
}

TEST(ServerStoreMigrations, RefusesADatabaseFromANewerVersion) {
    TempDir dir;
    const std::string path = dir.file("a.db");
    { Store s(path); }
    exec_sql(path, "INSERT INTO schema_migrations VALUES (999, 'future', 0)");
    EXPECT_THROW(Store s(path), StoreError);
}

TEST(ServerTrajectoryCodec, RoundTripsExactlyAndRejectsGarbage) {
    aga::api::TrajectoryTable t;
    t.columns = {"t_s", "altitude_m", "speed_mps"};
    for (int i = 0; i < 1000; ++i) t.rows.push_back({i * 0.1, 1e5 - i * 3.3, 9000.0 + 1.0 / (i + 1)});
    t.rows[5][1] = std::numeric_limits<double>::quiet_NaN();
    const std::string blob = encode_trajectory(t);
    EXPECT_LT(blob.size(), 1000 * 3 * 8u);  // compressed
    const auto back = decode_trajectory(blob);
    EXPECT_EQ(back.columns, t.columns);
    ASSERT_EQ(back.rows.size(), t.rows.size());
    EXPECT_EQ(back.rows[999][2], t.rows[999][2]);
    EXPECT_TRUE(std::isnan(back.rows[5][1]));
    EXPECT_THROW(decode_trajectory("nonsense"), std::runtime_error);
    EXPECT_THROW(decode_trajectory(blob.substr(0, blob.size() / 2)), std::runtime_error);
}

TEST(ServerTrajectoryCodec, DecimationKeepsEndsAndTheLimit) {
    aga::api::TrajectoryTable t{{"i"}, {}};
    for (int i = 0; i < 1001; ++i) t.rows.push_back({double(i)});
    decimate(t, 11);
    ASSERT_EQ(t.rows.size(), 11u);
    EXPECT_EQ(t.rows.front()[0], 0.0);
    EXPECT_EQ(t.rows[1][0], 100.0);
    EXPECT_EQ(t.rows.back()[0], 1000.0);
    decimate(t, 100);  // under the limit: unchanged
    EXPECT_EQ(t.rows.size(), 11u);
}

TEST(ServerBoundary, InternalErrorsNeverLeakExceptionText) {
    const HttpError e = error_for(std::make_exception_ptr(std::runtime_error("secret /etc/passwd detail")));
    EXPECT_EQ(e.status, 500);
    EXPECT_EQ(e.code, "internal_error");
    EXPECT_EQ(error_document(e.code, e.message).dump().find("secret"), std::string::npos);
    const HttpError bad = error_for(std::make_exception_ptr(std::logic_error("vector::at")));
    EXPECT_EQ(bad.message.find("vector"), std::string::npos);
    const HttpError v = error_for(std::make_exception_ptr(aga::api::ValidationError("spec.x", "x is wrong")));
    EXPECT_EQ(v.status, 400);
    EXPECT_EQ(v.field, "spec.x");
    EXPECT_EQ(error_document(v.code, v.message, v.field)["error"]["field"], "spec.x");
}

TEST(ServerBoundary, FindsNonFiniteNumbersByPath) {
    json j = {{"spec", {{"a", 1.0}, {"list", {1.0, std::numeric_limits<double>::infinity()}}}}};
    EXPECT_EQ(find_non_finite(j), "spec.list[1]");
    EXPECT_FALSE(find_non_finite(json{{"x", 1}}));
}

TEST(ServerConfig, ParsesFlagsAndRejectsBadOnes) {
    const auto c = parse_args({"--listen", "0.0.0.0:0", "--db", "x.db", "--workers", "3", "--kernels", "k.tm",
                               "--token=t", "--max-queue", "7", "--max-attempts", "2"});
    ASSERT_TRUE(c);
    EXPECT_EQ(c->host, "0.0.0.0");
    EXPECT_EQ(c->port, 0);
    EXPECT_EQ(c->workers, 3u);
    EXPECT_EQ(c->kernels_path, "k.tm");
    EXPECT_EQ(c->token, "t");
    EXPECT_EQ(c->max_queue, 7u);
    EXPECT_EQ(parse_args({})->port, 8470);
    EXPECT_THROW(parse_args({"--listen", "nohost"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--listen", "h:99999"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--workers", "0"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--workers"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--frobnicate"}), std::invalid_argument);
}

}  // namespace

// ---- tasks of fanned-out jobs (issue 14): what any store behind this interface must do ----

TEST(ServerStoreTasks, LeaseFinishAggregateAndRecoverTasks) {
    TempDir dir;
    const std::string path = dir.file("a.db");
    {
        Store old(path, {.busy_timeout_ms = 1000, .readers = 1, .migrate_to = 3});
        EXPECT_EQ(old.schema_version(), 3);
        submit(old);  // a plain job from before the tasks table
    }
    Store s(path);
    EXPECT_EQ(s.schema_version(), 4);
    SubmitRequest r;
    r.job = job("sweep", "s", {{"any", 1}});
    r.request_hash = "h2";
    for (int k = 0; k < 3; ++k) r.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
    const auto out = s.submit_many({r}, 100);
    ASSERT_EQ(out.size(), 1u);
    ASSERT_EQ(out[0].kind, SubmitOutcome::Kind::created);
    const std::string id = out[0].id;
    EXPECT_EQ(s.tasks(id, false).size(), 3u);

    // The older plain job first, then the sweep's tasks in order; the sweep itself is never
    // claimed whole.
    auto w = s.claim_work();
    ASSERT_TRUE(w && std::holds_alternative<JobRecord>(*w));
    const auto t0 = s.claim_task();
    const auto t1 = s.claim_task();
    ASSERT_TRUE(t0 && t1);
    EXPECT_EQ(t0->job_id, id);
    EXPECT_EQ(t0->index, 0);
    EXPECT_EQ(t1->index, 1);
    EXPECT_EQ(t1->task["spec"]["seconds"], 1);
    EXPECT_EQ(s.get(id)->status, "running");
    EXPECT_EQ(s.claim_next(), std::nullopt);

    EXPECT_EQ(s.finish_task(id, 0, t0->attempt, true, R"({"summary":{"slept_s":0}})"), TaskFinish::more);
    EXPECT_EQ(s.finish_task(id, 0, t0->attempt, true, "{}"), TaskFinish::stale);  // stored once
    EXPECT_NEAR(s.get(id)->progress, 1.0 / 3.0, 1e-12);

    // A crash with task 1 leased: it goes back to the queue, task 0 stays stored.
    EXPECT_EQ(s.recover(3), std::make_pair(1, 0));  // the plain job; the sweep is not a job run
    auto tasks = s.tasks(id, true);
    EXPECT_EQ(tasks[0].status, "succeeded");
    EXPECT_EQ(*tasks[0].result, R"({"summary":{"slept_s":0}})");
    EXPECT_EQ(tasks[1].status, "queued");
    EXPECT_EQ(tasks[1].attempt, 1);  // the interrupted run counts
    EXPECT_EQ(s.finish_task(id, 1, t1->attempt, true, "{}"), TaskFinish::stale);  // the old lease is void

    const auto t1b = s.claim_task();
    const auto t2 = s.claim_task();
    ASSERT_TRUE(t1b && t2);
    EXPECT_EQ(t1b->index, 1);
    EXPECT_EQ(t1b->attempt, 2);
    EXPECT_EQ(s.claim_task(), std::nullopt);
    EXPECT_EQ(s.finish_task(id, 2, t2->attempt, false, "boom"), TaskFinish::more);
    EXPECT_TRUE(s.jobs_to_aggregate().empty());
    EXPECT_EQ(s.finish_task(id, 1, t1b->attempt, true, "{}"), TaskFinish::last);
    EXPECT_EQ(s.jobs_to_aggregate(), std::vector<std::string>{id});
    EXPECT_EQ(s.task(id, 2)->error, "boom");
    EXPECT_TRUE(s.finish_succeeded(id, s.get(id)->attempts, {{"table", {}}}, std::nullopt));
    EXPECT_TRUE(s.jobs_to_aggregate().empty());
    EXPECT_TRUE(s.purge(id));
    EXPECT_TRUE(s.tasks(id, false).empty());
}

TEST(ServerStoreTasks, ABatchIsAllOrNothing) {
    TempDir dir;
    Store s(dir.file("a.db"));
    SubmitRequest a{job(), std::string("k1"), "h1", {}};
    SubmitRequest b{job(), std::string("k2"), "h2", {}};
    ASSERT_EQ(s.submit_many({a}, 100)[0].kind, SubmitOutcome::Kind::created);
    SubmitRequest a_changed = a;
    a_changed.request_hash = "other";
    const auto out = s.submit_many({b, a_changed}, 100);
    EXPECT_EQ(out[1].kind, SubmitOutcome::Kind::key_conflict);
    EXPECT_EQ(s.list({}).size(), 1u);  // b was not committed either
    EXPECT_EQ(s.submit_many({b, b, b}, 3)[0].kind, SubmitOutcome::Kind::queue_full);  // 1 + 3 > 3
    EXPECT_EQ(s.list({}).size(), 1u);
}
