// One conformance suite for every Store kind: the same transitions, idempotency, fencing,
// leases, recovery, filters and migrations on SQLite and on a real PostgreSQL server (started
// by the pg_cluster fixture, scripts/pg-local.sh; its URI is in the file AGA_TEST_PG_URI_FILE).
// Each PostgreSQL test gets a database of its own, dropped afterwards.
#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>
#include <variant>

#include "aga/server/pg_store.hpp"
#include "aga/server/sqlite_store.hpp"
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

// The admin URI of the test cluster (its "aga" database).
std::string pg_admin_uri() {
    const char* file = std::getenv("AGA_TEST_PG_URI_FILE");
    if (!file)
        throw std::runtime_error("AGA_TEST_PG_URI_FILE is not set (run through ctest, fixture pg_cluster)");
    std::ifstream in(file);
    std::string uri;
    if (!(in >> uri)) throw std::runtime_error(std::string("no PostgreSQL URI in ") + file);
    return uri;
}

void pg_exec(const std::string& uri, const std::string& sql) {
    PGconn* c = PQconnectdb(uri.c_str());
    ASSERT_EQ(PQstatus(c), CONNECTION_OK) << PQerrorMessage(c);
    PGresult* r = PQexec(c, sql.c_str());
    const auto st = PQresultStatus(r);
    EXPECT_TRUE(st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) << PQresultErrorMessage(r);
    PQclear(r);
    PQfinish(c);
}

void sqlite_exec(const std::string& path, const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    char* err = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
    EXPECT_EQ(rc, SQLITE_OK) << (err ? err : "");
    sqlite3_free(err);
    sqlite3_close(db);
}

class StoreConformance : public ::testing::TestWithParam<std::string> {
protected:
    void SetUp() override {
        if (GetParam() == "postgresql") {
            std::mt19937_64 rng{std::random_device{}()};
            m_dbname = "t_" + std::to_string(rng() % 1000000000000ULL);
            const std::string admin = pg_admin_uri();
            pg_exec(admin, "CREATE DATABASE " + m_dbname);
            m_uri = admin.substr(0, admin.rfind('/') + 1) + m_dbname;
        } else {
            m_uri = m_dir.file("a.db");
        }
    }
    void TearDown() override {
        if (!m_dbname.empty()) pg_exec(pg_admin_uri(), "DROP DATABASE " + m_dbname + " WITH (FORCE)");
    }
    std::unique_ptr<Store> open(StoreOptions o = {}) { return open_store(m_uri, o); }
    // Raw SQL on the store's database, as an older agad or an operator would write it.
    void exec_sql(const std::string& sql) {
        if (GetParam() == "postgresql")
            pg_exec(m_uri, sql);
        else
            sqlite_exec(m_uri, sql);
    }

    TempDir m_dir;
    std::string m_dbname, m_uri;
};

TEST_P(StoreConformance, OpensAtTheLatestSchemaAndNamesItsKind) {
    auto s = open();
    EXPECT_EQ(s->schema_version(), Store::latest_schema_version());
    EXPECT_EQ(s->kind(), GetParam());
    // A second host (or restart) on a migrated store applies nothing and agrees.
    auto again = open();
    EXPECT_EQ(again->schema_version(), Store::latest_schema_version());
}

TEST_P(StoreConformance, JobLifecycle) {
    auto sp = open({.host_id = "h1"});
    Store& s = *sp;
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
    EXPECT_EQ(claimed->host_id, "h1");
    ASSERT_TRUE(claimed->lease_expires_at_ms);
    EXPECT_FALSE(s.claim_next());  // nothing else queued

    s.set_progress(id, 1, 0.5);
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);
    s.set_progress(id, 7, 0.9);  // a stale attempt does not write
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);
    s.set_progress(id, 1, 0.4);  // the store never shows progress going back within a run
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);
    s.set_progress(id, 1, std::nan(""));
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);
    s.set_progress(id, 1, 1.5);
    EXPECT_DOUBLE_EQ(s.get(id)->progress, 1.0);

    aga::api::TrajectoryTable t{{"t_s"}, {{0.0}, {1.0}}};
    const std::string blob = encode_trajectory(t);
    ASSERT_TRUE(s.finish_succeeded(id, 1, {{"summary", {{"ok", true}, {"x", 0.1}}}}, blob));
    EXPECT_FALSE(s.finish_succeeded(id, 1, {{"summary", {}}}, std::nullopt));  // once only
    rec = s.get(id);
    EXPECT_EQ(rec->status, "succeeded");
    EXPECT_DOUBLE_EQ(rec->progress, 1.0);
    EXPECT_TRUE(rec->finished_at_ms);
    EXPECT_FALSE(rec->lease_expires_at_ms);
    EXPECT_EQ(json::parse(*s.result_document(id))["summary"]["ok"], true);
    EXPECT_EQ(json::parse(*s.result_document(id))["summary"]["x"].get<double>(), 0.1);  // exact
    EXPECT_EQ(*s.trajectory_blob(id), blob);  // bytes back as stored
    EXPECT_EQ(decode_trajectory(*s.trajectory_blob(id)).rows.size(), 2u);
    const json runs = s.runs(id);
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_EQ(runs[0]["outcome"], "succeeded");
    EXPECT_EQ(runs[0]["host"], "h1");
    EXPECT_EQ(s.counts_by_host()["h1"]["succeeded"], 1);
}

TEST_P(StoreConformance, QueueLimitAndIdempotency) {
    auto sp = open();
    Store& s = *sp;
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

TEST_P(StoreConformance, CancelSemantics) {
    auto sp = open();
    Store& s = *sp;
    const std::string queued = submit(s);
    EXPECT_EQ(s.cancel(queued), CancelOutcome::cancelled);
    EXPECT_EQ(s.cancel(queued), CancelOutcome::already_cancelled);
    EXPECT_FALSE(s.claim_next());  // a cancelled job never starts

    const std::string running = submit(s);
    ASSERT_TRUE(s.claim_next());
    EXPECT_EQ(s.cancel(running), CancelOutcome::cancelled);
    // The heartbeat tells the running host to stop it.
    EXPECT_EQ(s.renew({{running, 1}}), std::vector<std::string>{running});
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

TEST_P(StoreConformance, PurgeRemovesResultTrajectoryAndRuns) {
    auto sp = open();
    Store& s = *sp;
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

TEST_P(StoreConformance, RecoveryRequeuesThenFailsAfterMaxAttempts) {
    std::string id;
    {
        auto s = open();
        id = submit(*s);
        ASSERT_TRUE(s->claim_next());  // attempt 1, then "crash": the store is dropped
    }
    {
        auto s = open();  // the same host id restarts
        EXPECT_EQ(s->recover(2), std::make_pair(1, 0));
        EXPECT_EQ(s->get(id)->status, "queued");
        ASSERT_TRUE(s->claim_next());  // attempt 2, crash again
        EXPECT_EQ(s->get(id)->attempts, 2);
    }
    {
        auto s = open();
        EXPECT_EQ(s->recover(2), std::make_pair(0, 1));
        const auto rec = s->get(id);
        EXPECT_EQ(rec->status, "failed");
        EXPECT_EQ(rec->error_code, "max_attempts");
        const json runs = s->runs(id);
        ASSERT_EQ(runs.size(), 2u);
        EXPECT_EQ(runs[0]["outcome"], "crashed");
        EXPECT_EQ(runs[1]["outcome"], "crashed");
    }
}

TEST_P(StoreConformance, ShutdownRequeueDoesNotCountAnAttempt) {
    auto sp = open();
    Store& s = *sp;
    const std::string id = submit(s);
    ASSERT_TRUE(s.claim_next());
    ASSERT_TRUE(s.requeue(id, 1));
    EXPECT_EQ(s.get(id)->status, "queued");
    EXPECT_EQ(s.get(id)->attempts, 0);
    EXPECT_FALSE(s.requeue(id, 1));  // no longer running
    EXPECT_EQ(s.claim_next()->attempts, 1);
    EXPECT_EQ(s.runs(id)[0]["outcome"], "interrupted");
}

// Host A claims and goes silent; once its lease expires host B takes the job over (attempt
// counted), and A's late writes are fenced off by the attempt number.
TEST_P(StoreConformance, AnExpiredLeaseIsTakenOverAndTheOldAttemptIsFenced) {
    auto a = open({.host_id = "a", .lease_ms = 300});
    auto b = open({.host_id = "b", .lease_ms = 60000});
    const std::string id = submit(*a);
    const std::string other = submit(*a);
    ASSERT_EQ(a->claim_next()->id, id);
    ASSERT_EQ(b->claim_next()->id, other);
    EXPECT_EQ(b->expire_leases(3), std::make_pair(0, 0));  // A's lease still holds
    EXPECT_TRUE(a->renew({{id, 1}}).empty());              // and A renews it
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    EXPECT_EQ(b->expire_leases(3), std::make_pair(1, 0));  // only A's job; B's own lease is long
    EXPECT_EQ(b->get(other)->status, "running");
    const auto taken = b->claim_next();
    ASSERT_TRUE(taken);
    EXPECT_EQ(taken->id, id);
    EXPECT_EQ(taken->attempts, 2);
    EXPECT_EQ(taken->host_id, "b");
    // A comes back: its heartbeat says the run is lost, and nothing it writes lands.
    EXPECT_EQ(a->renew({{id, 1}}), std::vector<std::string>{id});
    a->set_progress(id, 1, 0.75);
    EXPECT_DOUBLE_EQ(b->get(id)->progress, 0.0);
    EXPECT_FALSE(a->finish_succeeded(id, 1, {{"summary", {{"by", "a"}}}}, std::nullopt));
    EXPECT_FALSE(a->finish_failed(id, 1, "run_failed", "late"));
    EXPECT_FALSE(a->requeue(id, 1));
    ASSERT_TRUE(b->finish_succeeded(id, 2, {{"summary", {{"by", "b"}}}}, std::nullopt));
    EXPECT_EQ(json::parse(*b->result_document(id))["summary"]["by"], "b");
    const json runs = b->runs(id);
    ASSERT_EQ(runs.size(), 2u);
    EXPECT_EQ(runs[0]["outcome"], "lease_expired");
    EXPECT_EQ(runs[0]["host"], "a");
    EXPECT_EQ(runs[1]["outcome"], "succeeded");
    EXPECT_EQ(runs[1]["host"], "b");
    const json hosts = b->counts_by_host();
    EXPECT_EQ(hosts["a"]["lease_expired"], 1);
    EXPECT_EQ(hosts["b"]["succeeded"], 1);
    EXPECT_EQ(hosts["b"]["running"], 1);
}

TEST_P(StoreConformance, ExpiryFailsAJobAtMaxAttempts) {
    auto a = open({.host_id = "a", .lease_ms = 1});
    const std::string id = submit(*a);
    ASSERT_TRUE(a->claim_next());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(a->expire_leases(1), std::make_pair(0, 1));
    EXPECT_EQ(a->get(id)->status, "failed");
    EXPECT_EQ(a->get(id)->error_code, "max_attempts");
}

TEST_P(StoreConformance, ConcurrentClaimsNeverShareAJob) {
    auto s = open({.host_id = "x"});
    constexpr int n = 60;
    for (int i = 0; i < n; ++i) submit(*s);
    std::vector<std::unique_ptr<Store>> hosts;
    for (int h = 0; h < 3; ++h) hosts.push_back(open({.host_id = "h" + std::to_string(h)}));
    std::vector<std::vector<std::string>> got(hosts.size());
    std::vector<std::thread> threads;
    for (std::size_t h = 0; h < hosts.size(); ++h)
        threads.emplace_back([&, h] {
            while (auto rec = hosts[h]->claim_next()) {
                got[h].push_back(rec->id);
                hosts[h]->finish_succeeded(rec->id, rec->attempts, {{"summary", {}}}, std::nullopt);
            }
        });
    for (auto& t : threads) t.join();
    std::set<std::string> all;
    std::size_t total = 0;
    for (const auto& g : got) {
        total += g.size();
        all.insert(g.begin(), g.end());
    }
    EXPECT_EQ(total, static_cast<std::size_t>(n));
    EXPECT_EQ(all.size(), static_cast<std::size_t>(n));
    EXPECT_EQ(s->count_status("succeeded"), static_cast<std::size_t>(n));
}

TEST_P(StoreConformance, ListAndResultsFilters) {
    auto sp = open();
    Store& s = *sp;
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

    ResultFilter by_body;  // case-insensitive
    by_body.body = "mars";
    rows = s.results(by_body);
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_EQ(rows[0].job_id, p);
    EXPECT_DOUBLE_EQ(rows[0].columns["delta_speed_aga_mps"].get<double>(), 1000.0);
    EXPECT_DOUBLE_EQ(rows[0].columns["speed_after_aga_mps"].get<double>(), 21000.0);
    EXPECT_FALSE(rows[0].columns.contains("speed_after_ga_mps"));
    ResultFilter by_type_and_exit;
    by_type_and_exit.type = "compare";
    by_type_and_exit.exit_reason = "impact";
    EXPECT_EQ(s.results(by_type_and_exit).size(), 1u);
    ResultFilter by_name;
    by_name.name = "nobody";
    EXPECT_TRUE(s.results(by_name).empty());
}

TEST_P(StoreConformance, UpgradesAVersionOneDatabaseInPlace) {
    {
        auto old = open({.readers = 1, .migrate_to = 1});
        EXPECT_EQ(old->schema_version(), 1);
    }
    // Rows as a version-1 agad wrote them (no summary columns exist yet).
    exec_sql(R"sql(
INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts)
VALUES ('aa', 'patch', 'old', '{"type":"patch","name":"old","spec":{"body":"Earth"}}', 'succeeded', 1, 1, 1);
INSERT INTO results (job_id, type, name, body, finished_at, document)
VALUES ('aa', 'patch', 'old', 'Earth', 2,
        '{"summary":{"exit_reason":"exited_atmosphere","heliocentric":{"delta_speed_ga_mps":10.0,"delta_speed_aga_mps":20.0}}}');
INSERT INTO jobs (id, type, job, status, progress, created_at, attempts)
VALUES ('bb', 'sleep', '{"type":"sleep","spec":{"seconds":0}}', 'running', 0, 3, 1);
)sql");
    auto s = open();
    EXPECT_EQ(s->schema_version(), Store::latest_schema_version());
    const auto rows = s->results({});
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_EQ(rows[0].columns["exit_reason"], "exited_atmosphere");
    EXPECT_DOUBLE_EQ(rows[0].columns["delta_speed_aga_mps"].get<double>(), 20.0);
    EXPECT_DOUBLE_EQ(rows[0].columns["delta_speed_ga_mps"].get<double>(), 10.0);
    // A job left running by a version without leases counts as an expired lease (migration
    // 4), so any host's recovery takes it back.
    EXPECT_EQ(s->recover(3), std::make_pair(1, 0));
    EXPECT_EQ(s->claim_next()->id, "bb");
    EXPECT_EQ(s->runs("bb").size(), 1u);
}

// --- viewer: the GA pass's trajectory beside the job's own, and the outcome column.
TEST_P(StoreConformance, KeepsTheGaPassTrajectoryBesideTheJobsOwn) {
    auto sp = open();
    Store& s = *sp;
    // Raw bytes with a NUL and high bytes, as a zlib stream has: stored and read back exactly.
    const std::string aga_blob("aga\0\x01\xff trajectory", 18);
    const std::string ga_blob("ga\0\x80\x7f pass", 11);
    const std::string c = submit(s, job("compare", "c"));
    const std::string p = submit(s, job("patch", "p"));
    ASSERT_EQ(s.claim_next()->id, c);
    ASSERT_TRUE(s.finish_succeeded(c, 1, json::object(), aga_blob, ga_blob));
    ASSERT_EQ(s.claim_next()->id, p);
    ASSERT_TRUE(s.finish_succeeded(p, 1, json::object(), aga_blob));  // one pass only
    EXPECT_EQ(s.trajectory_blob(c), aga_blob);
    EXPECT_EQ(s.trajectory_blob(c, "aga"), aga_blob);
    EXPECT_EQ(s.trajectory_blob(c, "ga"), ga_blob);
    EXPECT_EQ(s.trajectory_blob(p, "aga"), aga_blob);
    EXPECT_FALSE(s.trajectory_blob(p, "ga"));
    EXPECT_FALSE(s.trajectory_blob(c, "other"));
    EXPECT_FALSE(s.trajectory_blob("nope", "ga"));
    // A fenced-out finish stores nothing, the GA pass included.
    const std::string late = submit(s, job("compare", "late"));
    ASSERT_EQ(s.claim_next()->id, late);
    ASSERT_EQ(s.cancel(late), CancelOutcome::cancelled);
    EXPECT_FALSE(s.finish_succeeded(late, 1, json::object(), aga_blob, ga_blob));
    EXPECT_FALSE(s.trajectory_blob(late, "ga"));
    // Purging a job removes its passes too.
    ASSERT_TRUE(s.purge(c));
    EXPECT_FALSE(s.trajectory_blob(c, "ga"));
    EXPECT_FALSE(s.trajectory_blob(c));
}

TEST_P(StoreConformance, ResultsCarryAndFilterTheOutcome) {
    auto sp = open();
    Store& s = *sp;
    // compare writes {"ga", "aga"}: the column is the AGA pass's.
    const json compare_result = {{"summary", {{"outcome", {{"ga", "flyby"}, {"aga", "captured"}}}}},
                                 {"aga", {{"exit_reason", "exited_atmosphere"}}}};
    const json simulate_result = {{"summary", {{"outcome", "impact"}, {"exit_reason", "impact"}}}};
    const json none_result = {{"summary", {{"velocity_bending_deg", 1.0}}}};  // no outcome to read
    const std::string c = submit(s, job("compare", "c"));
    const std::string m = submit(s, job("simulate", "m"));
    const std::string n = submit(s, job("patch", "n"));
    for (const auto& [id, doc] :
         {std::pair{c, compare_result}, std::pair{m, simulate_result}, std::pair{n, none_result}}) {
        ASSERT_EQ(s.claim_next()->id, id);
        ASSERT_TRUE(s.finish_succeeded(id, 1, doc, std::nullopt));
    }
    const auto all = s.results({});
    ASSERT_EQ(all.size(), 3u);
    EXPECT_EQ(all[0].job_id, n);
    EXPECT_FALSE(all[0].outcome);
    EXPECT_EQ(all[1].outcome, "impact");
    EXPECT_EQ(all[2].outcome, "captured");
    ResultFilter f;
    f.outcome = "captured";
    auto rows = s.results(f);
    ASSERT_EQ(rows.size(), 1u);
    EXPECT_EQ(rows[0].job_id, c);
    f.outcome = "flyby";  // the GA pass's outcome is not the column's
    EXPECT_TRUE(s.results(f).empty());
    f.outcome = "impact";
    f.type = "compare";  // combines with the other filters
    EXPECT_TRUE(s.results(f).empty());
    f.type = "simulate";
    ASSERT_EQ(s.results(f).size(), 1u);
    EXPECT_EQ(s.results(f)[0].job_id, m);
}

TEST_P(StoreConformance, ResultsByNamePrefixAndPagesByCursor) {
    auto sp = open();
    Store& s = *sp;
    // '%' and '_' are LIKE's wildcards: a prefix must match them as plain characters.
    const std::vector<std::string> names = {"run_1", "run_2", "runX", "r%n", "run_3", "other", "run_4"};
    std::vector<std::string> ids;
    for (const auto& n : names) {
        ids.push_back(submit(s, job("sleep", n)));
        ASSERT_EQ(s.claim_next()->id, ids.back());
        ASSERT_TRUE(s.finish_succeeded(ids.back(), 1, json{{"summary", json::object()}}, std::nullopt));
    }
    auto names_of = [](const std::vector<ResultRow>& rows) {
        std::vector<std::string> out;
        for (const auto& r : rows) out.push_back(r.name.value_or(""));
        return out;
    };
    ResultFilter f;
    f.name_prefix = "run_";
    EXPECT_EQ(names_of(s.results(f)), (std::vector<std::string>{"run_4", "run_3", "run_2", "run_1"}));
    f.name_prefix = "r%";
    EXPECT_EQ(names_of(s.results(f)), (std::vector<std::string>{"r%n"}));
    f.name_prefix = "";  // the empty prefix: every named row
    EXPECT_EQ(s.results(f).size(), names.size());
    // Pages of two, each after the last row of the one before: every row once, newest first.
    f.name_prefix = "run";
    f.limit = 2;
    std::vector<std::string> paged;
    for (int page = 0; page < 10; ++page) {
        const auto rows = s.results(f);
        for (const auto& r : rows) paged.push_back(r.name.value_or(""));
        for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_GT(rows[i - 1].seq, rows[i].seq);
        if (rows.size() < 2) break;
        f.before_seq = rows.back().seq;
    }
    EXPECT_EQ(paged, (std::vector<std::string>{"run_4", "run_3", "runX", "run_2", "run_1"}));
}

TEST_P(StoreConformance, MigrationFiveBackFillsTheOutcomeFromOlderDocuments) {
    {
        auto old = open({.readers = 1, .migrate_to = 4});
        EXPECT_EQ(old->schema_version(), 4);
    }
    // Documents as agad wrote them before summary.outcome existed: read from the exit reason.
    exec_sql(R"sql(
INSERT INTO jobs (id, type, job, status, progress, created_at, attempts)
VALUES ('f1', 'simulate', '{"type":"simulate","spec":{}}', 'succeeded', 1, 1, 1),
       ('f2', 'simulate', '{"type":"simulate","spec":{}}', 'succeeded', 1, 2, 1),
       ('f3', 'compare', '{"type":"compare","spec":{}}', 'succeeded', 1, 3, 1),
       ('f4', 'patch', '{"type":"patch","spec":{}}', 'succeeded', 1, 4, 1);
INSERT INTO results (job_id, type, finished_at, document) VALUES
 ('f1', 'simulate', 1, '{"summary":{"exit_reason":"exited_atmosphere","v_inf_out_mps":3000.0}}'),
 ('f2', 'simulate', 2, '{"summary":{"exit_reason":"exited_atmosphere","v_inf_out_mps":null}}'),
 ('f3', 'compare', 3, '{"ga":{"exit_reason":"exited_atmosphere"},"aga":{"exit_reason":"impact"}}'),
 ('f4', 'patch', 4, '{"summary":{"velocity_bending_deg":2.0}}');
)sql");
    auto s = open();
    EXPECT_EQ(s->schema_version(), Store::latest_schema_version());
    std::map<std::string, std::optional<std::string>> outcome;
    for (const auto& r : s->results({})) outcome[r.job_id] = r.outcome;
    ASSERT_EQ(outcome.size(), 4u);
    EXPECT_EQ(outcome["f1"], "flyby");     // left the atmosphere on a hyperbola
    EXPECT_EQ(outcome["f2"], "captured");  // left it bound (no V-infinity)
    EXPECT_EQ(outcome["f3"], "impact");    // compare: the AGA pass
    EXPECT_FALSE(outcome["f4"]);
    ResultFilter f;
    f.outcome = "flyby";
    ASSERT_EQ(s->results(f).size(), 1u);
    EXPECT_EQ(s->results(f)[0].job_id, "f1");
    // The new table exists after the upgrade: a finish with a GA pass stores it.
    const std::string id = submit(*s, job("compare"));
    ASSERT_EQ(s->claim_next()->id, id);
    ASSERT_TRUE(s->finish_succeeded(id, 1, json::object(), std::string("a"), std::string("g")));
    EXPECT_EQ(s->trajectory_blob(id, "ga"), "g");
}
// --- end viewer

TEST_P(StoreConformance, RefusesADatabaseFromANewerVersion) {
    { auto s = open(); }
    exec_sql("INSERT INTO schema_migrations VALUES (999, 'future', 0)");
    EXPECT_THROW(open(), StoreError);
}

// ---- tasks of fanned-out jobs: what any store behind this interface must do ----

TEST_P(StoreConformance, LeaseFinishAggregateAndRecoverTasks) {
    {
        auto old = open({.migrate_to = 4});
        EXPECT_EQ(old->schema_version(), 4);
        submit(*old);  // a plain job from before the tasks table
    }
    auto sp = open();
    Store& s = *sp;
    EXPECT_EQ(s.schema_version(), Store::latest_schema_version());
    SubmitRequest r;
    r.job = job("sweep", "s", {{"any", 1}});
    r.request_hash = "h2";
    for (int k = 0; k < 3; ++k) r.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
    const auto out = s.submit_many({r}, 100);
    ASSERT_EQ(out.size(), 1u);
    ASSERT_EQ(out[0].kind, SubmitOutcome::Kind::created);
    const std::string id = out[0].id;
    EXPECT_EQ(s.tasks(id, false).size(), 3u);
    EXPECT_FALSE(s.task(id, 2)->result.has_value());

    // The older plain job first, then the sweep's tasks in order; the sweep itself is never
    // claimed whole.
    auto w = s.claim_work();
    ASSERT_TRUE(w && std::holds_alternative<JobRecord>(*w));
    const auto t0 = s.claim_task();
    const auto t1 = s.claim_task();
    ASSERT_TRUE(t0 && t1);
    EXPECT_EQ(t0->job_id, id);
    EXPECT_EQ(t0->index, 0);
    EXPECT_EQ(t0->job_type, "sweep");
    EXPECT_EQ(t1->index, 1);
    EXPECT_EQ(t1->task["spec"]["seconds"], 1);
    EXPECT_EQ(s.get(id)->status, "running");
    EXPECT_EQ(s.claim_next(), std::nullopt);

    EXPECT_EQ(s.finish_task(id, 0, t0->attempt, true, R"({"summary":{"slept_s":0}})"), TaskFinish::more);
    EXPECT_EQ(s.finish_task(id, 0, t0->attempt, true, "{}"), TaskFinish::stale);  // stored once
    EXPECT_NEAR(s.get(id)->progress, 1.0 / 3.0, 1e-12);

    // A crash with task 1 leased: it goes back to the queue, task 0 stays stored.
    EXPECT_EQ(s.recover(3), std::make_pair(1, 0));  // the plain job; the sweep is not a job run
    EXPECT_EQ(s.get(id)->status, "running");
    auto tasks = s.tasks(id, true);
    EXPECT_EQ(tasks[0].status, "succeeded");
    EXPECT_EQ(json::parse(*tasks[0].result), json::parse(R"({"summary":{"slept_s":0}})"));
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
    EXPECT_EQ(s.task(id, 2)->status, "failed");
    EXPECT_EQ(s.task(id, 7), std::nullopt);
    EXPECT_TRUE(s.finish_succeeded(id, s.get(id)->attempts, {{"table", json::array()}}, std::nullopt));
    EXPECT_TRUE(s.jobs_to_aggregate().empty());
    EXPECT_TRUE(s.purge(id));
    EXPECT_TRUE(s.tasks(id, false).empty());
}

// agad --executor slurm: a job marked for an external executor is never claimed by agad's own
// workers (claim_task without a job, claim_work); its tasks are claimed by naming the job, as
// `aga task --job` does. Exactly one hand-over succeeds, and a refused hand-over fails the job.
TEST_P(StoreConformance, TasksOfAnExternalExecutorAreClaimedOnlyByJob) {
    auto sp = open();
    Store& s = *sp;
    SubmitRequest local{job("sweep", "local", {{"any", 1}}), std::nullopt, "h1", {}};
    SubmitRequest slurm{job("sweep", "slurm", {{"any", 2}}), std::nullopt, "h2", {}};
    slurm.executor = "slurm";
    for (int k = 0; k < 2; ++k) {
        local.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
        slurm.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
    }
    // The external job first: the oldest, yet skipped by agad's claims.
    const std::string sid = s.submit_many({slurm}, 100)[0].id;
    const std::string lid = s.submit_many({local}, 100)[0].id;
    EXPECT_EQ(s.get(sid)->executor, "slurm");
    EXPECT_EQ(s.get(lid)->executor, std::nullopt);
    auto w = s.claim_work();
    ASSERT_TRUE(w && std::holds_alternative<TaskRecord>(*w));
    EXPECT_EQ(std::get<TaskRecord>(*w).job_id, lid);
    EXPECT_EQ(s.claim_task()->job_id, lid);
    EXPECT_EQ(s.claim_task(), std::nullopt);
    EXPECT_EQ(s.claim_work(), std::nullopt);
    const auto t0 = s.claim_task(sid);
    ASSERT_TRUE(t0);
    EXPECT_EQ(t0->job_id, sid);
    EXPECT_EQ(t0->index, 0);
    EXPECT_EQ(s.get(sid)->status, "running");
    EXPECT_EQ(s.claim_task(sid)->index, 1);
    EXPECT_EQ(s.claim_task(sid), std::nullopt);
    EXPECT_EQ(s.claim_task(lid), std::nullopt);  // all of its tasks are leased already

    // The hand-over: only queued jobs without a Slurm job id; the claim is conditional.
    SubmitRequest next = slurm;
    next.request_hash = "h3";
    const std::string nid = s.submit_many({next}, 100)[0].id;
    auto waiting = s.jobs_to_hand_over("slurm", "submitting:me");
    ASSERT_EQ(waiting.size(), 1u);
    EXPECT_EQ(waiting[0].id, nid);
    EXPECT_TRUE(s.set_executor_ref(nid, "submitting:other", std::nullopt));
    EXPECT_FALSE(s.set_executor_ref(nid, "submitting:me", std::nullopt));  // another host's
    EXPECT_TRUE(s.jobs_to_hand_over("slurm", "submitting:me").empty());
    EXPECT_EQ(s.jobs_to_hand_over("slurm", "submitting:other").size(), 1u);  // its own, unfinished
    EXPECT_FALSE(s.set_executor_ref(nid, "42", std::string("submitting:me")));
    EXPECT_TRUE(s.set_executor_ref(nid, "42", std::string("submitting:other")));
    EXPECT_EQ(s.get(nid)->executor_ref, "42");
    EXPECT_TRUE(s.jobs_to_hand_over("slurm", "submitting:other").empty());

    // Refused by the executor: failed whatever its attempt, once.
    EXPECT_TRUE(s.fail_unfinished(nid, "executor_failed", "Slurm said no"));
    EXPECT_EQ(s.get(nid)->status, "failed");
    EXPECT_EQ(s.get(nid)->error_code, "executor_failed");
    EXPECT_EQ(s.get(nid)->error_message, "Slurm said no");
    EXPECT_FALSE(s.fail_unfinished(nid, "executor_failed", "again"));
    EXPECT_FALSE(s.fail_unfinished("nosuchjob", "executor_failed", "x"));
}

TEST_P(StoreConformance, ABatchIsAllOrNothing) {
    auto sp = open();
    Store& s = *sp;
    SubmitRequest a{job(), std::string("k1"), "h1", {}};
    SubmitRequest b{job(), std::string("k2"), "h2", {}};
    ASSERT_EQ(s.submit_many({a}, 100)[0].kind, SubmitOutcome::Kind::created);
    EXPECT_EQ(s.submit_many({a}, 100)[0].kind, SubmitOutcome::Kind::existing);
    SubmitRequest a_changed = a;
    a_changed.request_hash = "other";
    const auto out = s.submit_many({b, a_changed}, 100);
    EXPECT_EQ(out[1].kind, SubmitOutcome::Kind::key_conflict);
    EXPECT_EQ(s.list({}).size(), 1u);  // b was not committed either
    EXPECT_EQ(s.submit_many({b, b, b}, 3)[0].kind, SubmitOutcome::Kind::queue_full);  // 1 + 3 > 3
    EXPECT_EQ(s.list({}).size(), 1u);
}

// Host A leases a case and goes silent; once the case's lease expires host B takes it over
// (attempt counted) and A's late result is fenced off; A's heartbeat learns the case is lost.
TEST_P(StoreConformance, AnExpiredTaskLeaseIsTakenOverAndTheOldAttemptIsFenced) {
    auto a = open({.host_id = "a", .lease_ms = 300});
    auto b = open({.host_id = "b", .lease_ms = 60000});
    SubmitRequest r{job("sweep", "s", {{"any", 1}}), std::nullopt, "h", {}};
    for (int k = 0; k < 2; ++k) r.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
    const std::string id = a->submit_many({r}, 100)[0].id;
    const auto ta = a->claim_task();
    const auto tb = b->claim_task();
    ASSERT_TRUE(ta && tb);
    EXPECT_EQ(ta->index, 0);
    EXPECT_EQ(tb->index, 1);
    EXPECT_EQ(b->expire_task_leases(3), std::make_pair(0, 0));  // A's lease still holds
    EXPECT_TRUE(a->renew_tasks({{id, 0, ta->attempt}}).empty());
    // B cannot renew A's case (not its host), and says so.
    EXPECT_EQ(b->renew_tasks({{id, 0, ta->attempt}}), (std::vector<HeldTask>{{id, 0, ta->attempt}}));
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    EXPECT_EQ(b->expire_task_leases(3), std::make_pair(1, 0));  // only A's case
    EXPECT_EQ(b->task(id, 1)->status, "running");
    const auto taken = b->claim_task();
    ASSERT_TRUE(taken);
    EXPECT_EQ(taken->index, 0);
    EXPECT_EQ(taken->attempt, 2);
    EXPECT_EQ(a->renew_tasks({{id, 0, 1}}), (std::vector<HeldTask>{{id, 0, 1}}));
    EXPECT_EQ(a->finish_task(id, 0, 1, true, R"({"by":"a"})"), TaskFinish::stale);
    EXPECT_FALSE(a->requeue_task(id, 0, 1));
    EXPECT_EQ(b->finish_task(id, 1, tb->attempt, true, R"({"by":"b1"})"), TaskFinish::more);
    EXPECT_EQ(b->finish_task(id, 0, 2, true, R"({"by":"b0"})"), TaskFinish::last);
    EXPECT_EQ(json::parse(*b->task(id, 0)->result)["by"], "b0");
    EXPECT_EQ(b->task(id, 0)->attempt, 2);
    // A cancelled job's cases are lost to their holders.
    SubmitRequest r2{job("sweep", "s2", {{"any", 2}}), std::nullopt, "h", {job()}};
    const std::string id2 = b->submit_many({r2}, 100)[0].id;
    const auto t2 = b->claim_task();
    ASSERT_TRUE(t2);
    EXPECT_EQ(b->cancel(id2), CancelOutcome::cancelled);
    EXPECT_EQ(b->renew_tasks({{id2, 0, t2->attempt}}).size(), 1u);
    EXPECT_EQ(b->finish_task(id2, 0, t2->attempt, true, "{}"), TaskFinish::stale);
}

TEST_P(StoreConformance, TaskExpiryFailsACaseAtMaxAttemptsAndShutdownDoesNotCount) {
    auto a = open({.host_id = "a", .lease_ms = 1});
    SubmitRequest r{job("sweep", "s", {{"any", 1}}), std::nullopt, "h", {job(), job()}};
    const std::string id = a->submit_many({r}, 100)[0].id;
    const auto t0 = a->claim_task();
    ASSERT_TRUE(t0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(a->expire_task_leases(1), std::make_pair(0, 1));
    EXPECT_EQ(a->task(id, 0)->status, "failed");
    EXPECT_TRUE(a->task(id, 0)->error.has_value());
    EXPECT_NEAR(a->get(id)->progress, 0.5, 1e-12);
    const auto t1 = a->claim_task();
    ASSERT_TRUE(t1);
    EXPECT_TRUE(a->requeue_task(id, 1, t1->attempt));
    EXPECT_EQ(a->task(id, 1)->status, "queued");
    EXPECT_EQ(a->task(id, 1)->attempt, 0);
    EXPECT_TRUE(a->jobs_to_aggregate().empty());
}

// Hosts claiming cases of one sweep at once: every case is claimed by exactly one, and exactly
// one finish reports the last case (so the table is built once).
TEST_P(StoreConformance, ConcurrentTaskClaimsAndOneLastFinish) {
    const int n = 60;
    SubmitRequest r{job("sweep", "s", {{"any", 1}}), std::nullopt, "h", {}};
    for (int k = 0; k < n; ++k) r.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
    std::string id;
    {
        auto s = open();
        id = s->submit_many({r}, 100)[0].id;
    }
    std::vector<std::thread> hosts;
    std::mutex m;
    std::vector<int> seen;
    std::atomic<int> lasts{0};
    for (int h = 0; h < 4; ++h)
        hosts.emplace_back([&, h] {
            auto s = open({.host_id = "h" + std::to_string(h)});
            while (auto t = s->claim_task()) {
                {
                    std::lock_guard lock(m);
                    seen.push_back(t->index);
                }
                if (s->finish_task(t->job_id, t->index, t->attempt, true, "{}") == TaskFinish::last) ++lasts;
            }
        });
    for (auto& t : hosts) t.join();
    std::sort(seen.begin(), seen.end());
    ASSERT_EQ(seen.size(), static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) EXPECT_EQ(seen[k], k);
    EXPECT_EQ(lasts.load(), 1);
    auto s = open();
    EXPECT_EQ(s->get(id)->progress, 1.0);
    EXPECT_EQ(s->jobs_to_aggregate(), std::vector<std::string>{id});
}

INSTANTIATE_TEST_SUITE_P(Kinds, StoreConformance, ::testing::Values("sqlite", "postgresql"),
                         [](const auto& info) { return info.param; });

TEST(SqliteStoreOnly, RunsInWalMode) {
    TempDir dir;
    SqliteStore s(dir.file("a.db"));
    sqlite3* db = nullptr;
    sqlite3_open(dir.file("a.db").c_str(), &db);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, nullptr);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
    sqlite3_finalize(st);
    sqlite3_close(db);
}

// Each SQLite connection keeps its prepared statements (sqlite_store.cpp). Reads through kept
// statements see every commit; more statement texts than a connection keeps (the lease clock is
// a literal in some, so a claim or a renewal a millisecond later is a new text) push the oldest
// out; and once the calls have returned no connection holds a read transaction, so a checkpoint
// from another connection can copy and truncate the whole WAL (it reports busy otherwise).
TEST(SqliteStoreOnly, KeptStatementsSeeEveryCommitAndHoldNoSnapshot) {
    TempDir dir;
    SqliteStore s(dir.file("a.db"), {.readers = 2, .host_id = "h1"});
    for (int i = 0; i < 40; ++i) {
        SCOPED_TRACE(i);
        const std::string id = submit(s, job("sleep", "n" + std::to_string(i)));
        EXPECT_EQ(s.get(id)->status, "queued");
        const auto claimed = s.claim_next();
        ASSERT_TRUE(claimed);
        EXPECT_EQ(claimed->id, id);
        EXPECT_EQ(s.get(id)->status, "running");
        s.set_progress(id, 1, 0.5);
        EXPECT_DOUBLE_EQ(s.get(id)->progress, 0.5);
        EXPECT_TRUE(s.renew({{id, 1}}).empty());
        EXPECT_EQ(s.cancel(id), CancelOutcome::cancelled);
        EXPECT_EQ(s.get(id)->status, "cancelled");
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(dir.file("a.db").c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA wal_checkpoint(TRUNCATE)", -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    EXPECT_EQ(sqlite3_column_int(st, 0), 0);  // not busy
    EXPECT_EQ(sqlite3_column_int(st, 1), 0);  // the WAL truncated: no frame left
    sqlite3_finalize(st);
    sqlite3_close(db);
}

// Hosts started at the same moment on an empty database: the advisory lock lets one migrate
// while the others wait, then they find the schema current (without it, two would both try to
// CREATE TABLE jobs and one would fail).
TEST(PgStoreOnly, HostsStartingTogetherMigrateOnce) {
    const std::string admin = pg_admin_uri();
    const std::string name = "t_together_" + std::to_string(::getpid());
    pg_exec(admin, "DROP DATABASE IF EXISTS " + name + " WITH (FORCE)");
    pg_exec(admin, "CREATE DATABASE " + name);
    const std::string uri = admin.substr(0, admin.rfind('/') + 1) + name;
    std::vector<std::thread> hosts;
    std::atomic<int> ok{0};
    std::vector<std::string> errors(4);
    for (int h = 0; h < 4; ++h)
        hosts.emplace_back([&, h] {
            try {
                PgStore s(uri, {.host_id = "h" + std::to_string(h)});
                if (s.schema_version() == Store::latest_schema_version()) ++ok;
            } catch (const std::exception& e) {
                errors[h] = e.what();
            }
        });
    for (auto& t : hosts) t.join();
    EXPECT_EQ(ok, 4) << errors[0] << errors[1] << errors[2] << errors[3];
    {
        PgStore s(uri);
        EXPECT_EQ(s.schema_version(), Store::latest_schema_version());
    }
    PGconn* c = PQconnectdb(uri.c_str());
    // Each step once (the version is the key, so a second application would have failed), up to
    // the latest (the list may have gaps: one branch's step can land after another's).
    PGresult* r = PQexec(c, "SELECT MAX(version) FROM schema_migrations");
    EXPECT_EQ(std::atoi(PQgetvalue(r, 0, 0)), Store::latest_schema_version());
    PQclear(r);
    PQfinish(c);
    pg_exec(admin, "DROP DATABASE " + name + " WITH (FORCE)");
}

TEST(StoreOpen, TellsAUriFromAPath) {
    EXPECT_TRUE(is_postgres_uri("postgresql://aga@db:5432/aga"));
    EXPECT_TRUE(is_postgres_uri("postgres://db/aga"));
    EXPECT_FALSE(is_postgres_uri("./aga.db"));
    EXPECT_FALSE(is_postgres_uri("postgresql.db"));
}

}  // namespace

// The tasks of several jobs (a sweep's cases, Monte Carlo chunks, islands) claimed and
// finished by three store instances at once: every task runs once, each job's first claim starts
// exactly one run (attempt 1), and exactly one finish per job reports it `last`.
TEST_P(StoreConformance, ConcurrentTaskClaimsAndFinishesCountEachJobOnce) {
    auto s = open({.host_id = "x"});
    constexpr int jobs = 4, per_job = 15;
    std::set<std::string> ids;
    for (int j = 0; j < jobs; ++j) {
        SubmitRequest r;
        r.job = job(j % 2 ? "montecarlo" : "sweep", std::nullopt, {{"j", j}});
        r.request_hash = "h" + std::to_string(j);
        for (int k = 0; k < per_job; ++k) r.tasks.push_back(job("sleep", std::nullopt, {{"seconds", k}}));
        const auto out = s->submit_many({r}, 1000);
        ASSERT_EQ(out.at(0).kind, SubmitOutcome::Kind::created);
        ids.insert(out[0].id);
    }
    std::vector<std::unique_ptr<Store>> hosts;
    for (int h = 0; h < 3; ++h) hosts.push_back(open({.host_id = "h" + std::to_string(h)}));
    std::mutex m;
    std::map<std::pair<std::string, int>, int> runs;
    std::map<std::string, int> lasts;
    std::vector<std::thread> threads;
    for (std::size_t h = 0; h < hosts.size(); ++h)
        threads.emplace_back([&, h] {
            while (auto w = hosts[h]->claim_work()) {
                ASSERT_TRUE(std::holds_alternative<TaskRecord>(*w));
                const TaskRecord t = std::get<TaskRecord>(*w);
                const TaskFinish f = hosts[h]->finish_task(t.job_id, t.index, t.attempt, true, "{}");
                std::lock_guard lock(m);
                ++runs[{t.job_id, t.index}];
                EXPECT_NE(f, TaskFinish::stale);
                if (f == TaskFinish::last) ++lasts[t.job_id];
            }
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(runs.size(), static_cast<std::size_t>(jobs * per_job));
    for (const auto& [key, n] : runs) EXPECT_EQ(n, 1) << key.first << " " << key.second;
    for (const auto& id : ids) {
        EXPECT_EQ(lasts[id], 1) << id;
        const auto rec = s->get(id);
        ASSERT_TRUE(rec);
        EXPECT_EQ(rec->status, "running");  // until its aggregate stores the result
        EXPECT_EQ(rec->attempts, 1);
        EXPECT_EQ(s->runs(id).size(), 1u) << s->runs(id).dump();
        EXPECT_DOUBLE_EQ(rec->progress, 1.0);
    }
    EXPECT_EQ(s->jobs_to_aggregate().size(), static_cast<std::size_t>(jobs));
}
