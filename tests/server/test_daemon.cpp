// End-to-end tests against a real agad on an ephemeral port with a temporary database
// (ARCHITECTURE habit 8). The `sleep` job type stands in for real work wherever a test needs a
// job that is slow, fails, or reports progress; no assertion depends on wall time.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <thread>

#include "aga/api/job.hpp"
#include "aga/server/sqlite_store.hpp"
#include "aga/server/trajectory_codec.hpp"
#include "daemon_process.hpp"

using aga::test::Daemon;
using aga::test::json;
using aga::test::Reply;
using aga::test::TempDir;

namespace {

json sleep_job(double seconds, std::optional<std::string> name = std::nullopt, bool fail = false) {
    json j = {{"type", "sleep"}, {"spec", {{"seconds", seconds}}}};
    if (fail) j["spec"]["fail"] = true;
    if (name) j["name"] = *name;
    return j;
}

// prefix + i, appended rather than `"literal" + std::string`, which trips GCC 12's -Wrestrict
// false positive (GCC bug 105329).
std::string numbered(const std::string& prefix, int i) {
    std::string s = prefix;
    s += std::to_string(i);
    return s;
}

// Every 4xx/5xx carries {"error": {"code", "message", "field"?}}.
void expect_error(const Reply& r, int status, const std::string& code,
                  const std::optional<std::string>& field = std::nullopt) {
    EXPECT_EQ(r.status, status) << r.body;
    const json d = r.doc();
    ASSERT_TRUE(d.is_object() && d.contains("error") && d["error"].is_object()) << r.body;
    EXPECT_EQ(d["error"].value("code", ""), code) << r.body;
    EXPECT_TRUE(d["error"].contains("message") && d["error"]["message"].is_string()) << r.body;
    if (field) {
        EXPECT_EQ(d["error"].value("field", "<none>"), *field) << r.body;
    }
    EXPECT_EQ(r.header("Content-Type"), "application/json");
}

struct Fixture : ::testing::Test {
    TempDir dir;
    std::unique_ptr<Daemon> agad;
    void start(std::vector<std::string> args = {"--workers", "2"}) {
        agad = std::make_unique<Daemon>(dir.file("aga.db"), dir.file("agad.log"), std::move(args));
        agad->start();
    }
    void TearDown() override {
        if (HasFailure() && agad)
            std::cerr << "---- agad log ----\n" << agad->log() << "------------------\n";
    }
};

using ServerHttp = Fixture;

TEST_F(ServerHttp, HealthVersionAndMetrics) {
    start();
    const Reply h = agad->get("/v1/health");
    ASSERT_EQ(h.status, 200);
    EXPECT_EQ(h.header("Content-Type"), "application/json");
    EXPECT_TRUE(h.doc()["version"].is_string());
    // A working store's health document, written once at start-up: every field, and only those.
    EXPECT_EQ(h.doc(), (json{{"status", "ok"},
                             {"version", h.doc()["version"]},
                             {"auth_required", false},
                             {"store", {{"status", "ok"}}}}));
    const json v = agad->get("/v1/version").doc();
    EXPECT_EQ(h.doc()["version"], v["version"]);
    EXPECT_EQ(v["api"], "v1");
    const auto& types = v["job_types"];
    for (const char* t : {"simulate", "compare", "sleep"})
        EXPECT_NE(std::find(types.begin(), types.end(), t), types.end()) << t;
    // A request is counted when its log line is written, once cpp-httplib has written the
    // response: agad sends a small one after that, but one beyond 16 KB as it is written, so a
    // count may trail its reply by a moment on a loaded machine: read the metrics until it is
    // there, for up to 5 s.
    const std::string counted =
        "aga_http_requests_total{method=\"GET\",route=\"/v1/health\",status=\"200\"} 1";
    Reply m = agad->get("/metrics");
    for (int i = 0; i < 100 && m.status == 200 && m.body.find(counted) == std::string::npos; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        m = agad->get("/metrics");
    }
    ASSERT_EQ(m.status, 200);
    EXPECT_NE(m.header("Content-Type").find("text/plain"), std::string::npos);
    EXPECT_NE(m.body.find("aga_queue_depth 0"), std::string::npos) << m.body;
    EXPECT_NE(m.body.find(counted), std::string::npos) << m.body;
}

TEST_F(ServerHttp, SubmitPollResultAndTrajectory) {
    start();
    const Reply r = agad->post_json("/v1/jobs", sleep_job(0.2, "first"));
    ASSERT_EQ(r.status, 202) << r.body;
    const json d = r.doc();
    EXPECT_EQ(d["status"], "queued");
    const std::string id = d["id"];
    EXPECT_EQ(r.header("Location"), "/v1/jobs/" + id);

    const json done = agad->wait_finished(id);
    EXPECT_EQ(done["status"], "succeeded");
    EXPECT_EQ(done["type"], "sleep");
    EXPECT_EQ(done["name"], "first");
    EXPECT_DOUBLE_EQ(done["progress"].get<double>(), 1.0);
    EXPECT_EQ(done["attempts"], 1);
    EXPECT_TRUE(done["error"].is_null());
    for (const char* k : {"created_at", "started_at", "finished_at"}) EXPECT_TRUE(done[k].is_string()) << k;

    const Reply res = agad->get("/v1/jobs/" + id + "/result");
    ASSERT_EQ(res.status, 200);
    EXPECT_DOUBLE_EQ(res.doc()["summary"]["slept_s"].get<double>(), 0.2);
    EXPECT_EQ(res.doc()["spec"]["fail"], false);  // the validated spec, defaults filled in

    const Reply tj = agad->get("/v1/jobs/" + id + "/trajectory?format=json");
    ASSERT_EQ(tj.status, 200);
    const json rows = tj.doc();
    ASSERT_TRUE(rows.is_array());
    ASSERT_EQ(rows.size(), 11u);
    EXPECT_DOUBLE_EQ(rows.back()["t_s"].get<double>(), 0.2);
    EXPECT_DOUBLE_EQ(rows.back()["fraction"].get<double>(), 1.0);
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/trajectory").body, tj.body);  // json is the default

    const Reply tc = agad->get("/v1/jobs/" + id + "/trajectory?format=csv");
    ASSERT_EQ(tc.status, 200);
    EXPECT_NE(tc.header("Content-Type").find("text/csv"), std::string::npos);
    EXPECT_EQ(tc.body.substr(0, tc.body.find('\n')), "t_s,fraction");
    EXPECT_EQ(std::count(tc.body.begin(), tc.body.end(), '\n'), 12);
    expect_error(agad->get("/v1/jobs/" + id + "/trajectory?format=xml"), 400, "invalid_parameter", "format");
}

TEST_F(ServerHttp, ResultIsConflictUntilFinished) {
    start({"--workers", "1"});
    const std::string id = agad->submit(sleep_job(60));
    expect_error(agad->get("/v1/jobs/" + id + "/result"), 409, "not_finished");
    expect_error(agad->get("/v1/jobs/" + id + "/trajectory"), 409, "not_finished");
    ASSERT_EQ(agad->del("/v1/jobs/" + id).status, 200);
    expect_error(agad->get("/v1/jobs/" + id + "/result"), 409, "job_cancelled");
}

TEST_F(ServerHttp, ProgressIsReportedWhileRunning) {
    start({"--workers", "1", "--progress-interval-ms", "50"});
    const std::string id = agad->submit(sleep_job(30));
    const json mid = agad->wait_for(
        id, [](const json& j) { return j["status"] == "running" && j["progress"].get<double>() > 0.0; });
    EXPECT_LT(mid["progress"].get<double>(), 1.0);
    ASSERT_EQ(agad->del("/v1/jobs/" + id).status, 200);
}

TEST_F(ServerHttp, FailedRunReportsItsError) {
    start();
    const std::string id = agad->submit(sleep_job(0, std::nullopt, true));
    const json done = agad->wait_finished(id);
    EXPECT_EQ(done["status"], "failed");
    EXPECT_EQ(done["error"]["code"], "run_failed");
    EXPECT_EQ(done["error"]["message"], "sleep job asked to fail");
    expect_error(agad->get("/v1/jobs/" + id + "/result"), 409, "job_failed");
}

TEST_F(ServerHttp, CancelQueuedAndRunningJobs) {
    start({"--workers", "1"});
    const std::string a = agad->submit(sleep_job(60));
    const std::string b = agad->submit(sleep_job(60));
    agad->wait_for(a, [](const json& j) { return j["status"] == "running"; });
    EXPECT_EQ(agad->get("/v1/jobs/" + b).doc()["status"], "queued");

    Reply r = agad->del("/v1/jobs/" + b);
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.doc()["status"], "cancelled");
    r = agad->del("/v1/jobs/" + a);
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.doc()["status"], "cancelled");
    EXPECT_EQ(agad->get("/v1/jobs/" + a).doc()["status"], "cancelled");
    // Cancelling again answers the same (a retried DELETE is harmless).
    EXPECT_EQ(agad->del("/v1/jobs/" + a).status, 200);

    // The only worker is free again, so the running job really stopped.
    const std::string c = agad->submit(sleep_job(0));
    EXPECT_EQ(agad->wait_finished(c)["status"], "succeeded");
    const json runs = agad->get("/v1/jobs/" + a + "/runs").doc()["runs"];
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_EQ(runs[0]["outcome"], "cancelled");
    EXPECT_TRUE(agad->get("/v1/jobs/" + b + "/runs").doc()["runs"].empty());  // never started
}

// Cancellation of jobs that really compute (not the sleep stand-in): a Monte Carlo and an
// optimize that would each run for minutes are DELETEd once they run with progress > 0. Each is
// cancelled, and the only worker is free again at once: a following small job has run to
// completion within about two seconds of the DELETE (the runners check between passes or
// generations, each well under a second).
TEST_F(ServerHttp, CancelStopsARealJobMidRun) {
    start({"--workers", "1", "--progress-interval-ms", "20"});
    auto example = [](const std::string& name) {
        std::ifstream in(AGA_SOURCE_DIR "/examples/" + name);
        EXPECT_TRUE(in) << name;
        return json::parse(in);
    };
    json montecarlo = example("montecarlo_mars_drag_tracking.json");
    montecarlo["spec"]["samples"] = 100000;
    montecarlo["spec"]["keep_samples"] = false;
    json optimize = example("optimize_mars_9kms.json");
    optimize["spec"]["population"] = 8;
    optimize["spec"]["neighbourhood"] = 4;
    optimize["spec"]["generations"] = 100000;
    optimize["spec"]["seeds"] = {1};
    for (const json& job : {montecarlo, optimize}) {
        SCOPED_TRACE(job["type"].get<std::string>());
        const std::string id = agad->submit(job);
        ASSERT_FALSE(id.empty());
        const json mid = agad->wait_for(
            id,
            [](const json& j) {
                return j["status"] != "queued" &&
                       (j["status"] != "running" || j["progress"].get<double>() > 0.0);
            },
            120);
        ASSERT_EQ(mid["status"], "running") << mid.dump();
        EXPECT_LT(mid["progress"].get<double>(), 0.5);
        const auto deleted = std::chrono::steady_clock::now();
        const Reply r = agad->del("/v1/jobs/" + id);
        ASSERT_EQ(r.status, 200) << r.body;
        EXPECT_EQ(r.doc()["status"], "cancelled");
        const std::string next = agad->submit(sleep_job(0));
        const json done = agad->wait_finished(next, 60);
        const double free_after_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - deleted).count();
        std::printf("%s: cancelled at progress %.4f, worker free again after %.3f s\n",
                    job["type"].get<std::string>().c_str(), mid["progress"].get<double>(), free_after_s);
        EXPECT_EQ(done["status"], "succeeded");
        EXPECT_LT(free_after_s, 2.0);
        EXPECT_EQ(agad->get("/v1/jobs/" + id).doc()["status"], "cancelled");
        const json runs = agad->get("/v1/jobs/" + id + "/runs").doc()["runs"];
        ASSERT_EQ(runs.size(), 1u);
        EXPECT_EQ(runs[0]["outcome"], "cancelled");
    }
}

TEST_F(ServerHttp, DeleteOfAFinishedJobNeedsPurge) {
    start();
    const std::string id = agad->submit(sleep_job(0));
    ASSERT_EQ(agad->wait_finished(id)["status"], "succeeded");
    expect_error(agad->del("/v1/jobs/" + id), 409, "job_finished");
    const Reply r = agad->del("/v1/jobs/" + id + "?purge=1");
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(r.doc()["deleted"], true);
    expect_error(agad->get("/v1/jobs/" + id), 404, "not_found");
    expect_error(agad->get("/v1/jobs/" + id + "/result"), 404, "not_found");
    expect_error(agad->del("/v1/jobs/" + id + "?purge=1"), 404, "not_found");
}

TEST_F(ServerHttp, ListNewestFirstWithFilters) {
    start({"--workers", "1"});
    std::vector<std::string> ids;
    for (int i = 0; i < 3; ++i) ids.push_back(agad->submit(sleep_job(0, numbered("n", i))));
    for (const auto& id : ids) agad->wait_finished(id);
    const std::string failed = agad->submit(sleep_job(0, "bad", true));
    agad->wait_finished(failed);

    json list = agad->get("/v1/jobs?type=sleep&limit=2").doc()["jobs"];
    ASSERT_EQ(list.size(), 2u);
    EXPECT_EQ(list[0]["id"], failed);
    EXPECT_EQ(list[1]["id"], ids[2]);

    list = agad->get("/v1/jobs?status=succeeded").doc()["jobs"];
    ASSERT_EQ(list.size(), 3u);
    EXPECT_EQ(list[0]["id"], ids[2]);
    EXPECT_EQ(list[2]["id"], ids[0]);
    EXPECT_EQ(agad->get("/v1/jobs?status=failed").doc()["jobs"].size(), 1u);
    EXPECT_TRUE(agad->get("/v1/jobs?type=simulate").doc()["jobs"].empty());

    expect_error(agad->get("/v1/jobs?status=done"), 400, "invalid_parameter", "status");
    expect_error(agad->get("/v1/jobs?limit=0"), 400, "invalid_parameter", "limit");
    expect_error(agad->get("/v1/jobs?limit=ten"), 400, "invalid_parameter", "limit");

    // /v1/results lists finished results only, filtered by name.
    json results = agad->get("/v1/results?type=sleep").doc()["results"];
    EXPECT_EQ(results.size(), 3u);
    results = agad->get("/v1/results?name=n1").doc()["results"];
    ASSERT_EQ(results.size(), 1u);
    EXPECT_EQ(results[0]["id"], ids[1]);
    EXPECT_DOUBLE_EQ(results[0]["summary"]["slept_s"].get<double>(), 0.0);
    EXPECT_TRUE(agad->get("/v1/results?body=Mars").doc()["results"].empty());
}

TEST_F(ServerHttp, IdempotencyKeyGivesOneJob) {
    start({"--workers", "1"});
    const httplib::Headers key = {{"Idempotency-Key", "retry-me-1"}};
    const Reply first = agad->post_json("/v1/jobs", sleep_job(0.1), key);
    ASSERT_EQ(first.status, 202);
    const Reply again = agad->post_json("/v1/jobs", sleep_job(0.1), key);
    ASSERT_EQ(again.status, 202);
    EXPECT_EQ(again.doc()["id"], first.doc()["id"]);
    EXPECT_EQ(again.header("Idempotent-Replayed"), "true");
    expect_error(agad->post_json("/v1/jobs", sleep_job(0.3), key), 409, "idempotency_key_reused",
                 "Idempotency-Key");
    EXPECT_EQ(agad->get("/v1/jobs").doc()["jobs"].size(), 1u);
    // Without a key, the same body is a new job.
    EXPECT_NE(agad->submit(sleep_job(0.1)), first.doc()["id"].get<std::string>());
}

TEST_F(ServerHttp, TokenIsRequiredExceptForHealth) {
    start({"--workers", "1", "--token", "s3cret"});
    EXPECT_EQ(agad->get("/v1/health").status, 200);
    expect_error(agad->get("/v1/jobs"), 401, "unauthorized");
    expect_error(agad->get("/metrics"), 401, "unauthorized");
    expect_error(agad->post_json("/v1/jobs", sleep_job(0)), 401, "unauthorized");
    expect_error(agad->get("/v1/jobs", {{"Authorization", "Bearer wrong"}}), 401, "unauthorized");
    expect_error(agad->get("/v1/jobs", {{"Authorization", "s3cret"}}), 401, "unauthorized");
    EXPECT_EQ(agad->get("/v1/jobs").header("WWW-Authenticate").rfind("Bearer", 0), 0u);
    agad->default_headers = {{"Authorization", "Bearer s3cret"}};
    EXPECT_EQ(agad->get("/v1/jobs").status, 200);
    const std::string id = agad->submit(sleep_job(0));
    EXPECT_EQ(agad->wait_finished(id)["status"], "succeeded");
}

TEST_F(ServerHttp, TokenFromAFileOrTheEnvironmentStaysOffTheCommandLine) {
    const std::string token = "f1le-t0ken";
    {
        std::ofstream f(dir.file("token"));
        f << token << "\n";  // as `echo` writes it: the newline is not part of the token
    }
    start({"--workers", "1", "--token-file", dir.file("token")});
    expect_error(agad->get("/v1/jobs"), 401, "unauthorized");
    EXPECT_EQ(agad->get("/v1/jobs", {{"Authorization", "Bearer " + token}}).status, 200);
    std::ifstream cmdline("/proc/" + std::to_string(agad->pid()) + "/cmdline", std::ios::binary);
    const std::string args((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>());
    EXPECT_NE(args.find("--token-file"), std::string::npos);
    EXPECT_EQ(args.find(token), std::string::npos) << "the token is readable in ps";
    agad.reset();

    ::setenv("AGAD_TOKEN", "env-t0ken", 1);
    start({"--workers", "1"});
    expect_error(agad->get("/v1/jobs"), 401, "unauthorized");
    EXPECT_EQ(agad->get("/v1/jobs", {{"Authorization", "Bearer env-t0ken"}}).status, 200);
    EXPECT_TRUE(agad->get("/v1/health").doc()["auth_required"].get<bool>());
    agad.reset();
    // A flag gives the token over the environment.
    start({"--workers", "1", "--token-file", dir.file("token")});
    expect_error(agad->get("/v1/jobs", {{"Authorization", "Bearer env-t0ken"}}), 401, "unauthorized");
    EXPECT_EQ(agad->get("/v1/jobs", {{"Authorization", "Bearer " + token}}).status, 200);
    agad.reset();
    ::unsetenv("AGAD_TOKEN");

    // Two sources on the command line, an empty file or a missing one: agad does not start.
    std::ofstream(dir.file("empty")) << "\n";
    for (const std::vector<std::string>& bad :
         {std::vector<std::string>{"--token", "a", "--token-file", dir.file("token")},
          std::vector<std::string>{"--token-file", dir.file("empty")},
          std::vector<std::string>{"--token-file", dir.file("missing")}}) {
        Daemon d(dir.file("aga.db"), dir.file("bad.log"), bad);
        EXPECT_FALSE(d.try_start()) << bad.back();
        EXPECT_NE(d.log().find("token"), std::string::npos) << d.log();
        std::remove(dir.file("bad.log").c_str());
    }
}

TEST_F(ServerHttp, SecurityHeadersOnEveryResponse) {
    start({"--workers", "1", "--token", "s3cret"});
    const auto check = [](const Reply& r, const std::string& what) {
        EXPECT_EQ(r.header("X-Content-Type-Options"), "nosniff") << what;
        EXPECT_EQ(r.header("X-Frame-Options"), "DENY") << what;
        const std::string csp = r.header("Content-Security-Policy");
        EXPECT_NE(csp.find("default-src 'self'"), std::string::npos) << what << ": " << csp;
        EXPECT_NE(csp.find("script-src 'self';"), std::string::npos) << what << ": " << csp;
        EXPECT_NE(csp.find("frame-ancestors 'none'"), std::string::npos) << what << ": " << csp;
    };
    check(agad->get("/v1/health"), "health");
    check(agad->get("/"), "the viewer page");
    check(agad->get("/v1/jobs"), "a 401");
    const httplib::Headers auth = {{"Authorization", "Bearer s3cret"}};
    check(agad->get("/v1/nothing", auth), "a 404");
    check(agad->post_json("/v1/jobs", sleep_job(0), auth), "a 202");
    check(agad->get("/metrics", auth), "the metrics");
    // The poller's own refusals: Security.AmbiguousFramingGetsOne400AndTheConnectionCloses.
}

TEST_F(ServerHttp, BadInputGetsErrorDocuments) {
    start({"--workers", "1", "--max-body-bytes", "4096"});
    struct Case {
        std::string body, code;
        std::optional<std::string> field;
    };
    const std::vector<Case> cases = {
        {"{", "malformed_json", std::nullopt},
        {"", "malformed_json", std::nullopt},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": 1,}}", "malformed_json", std::nullopt},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": NaN}}", "malformed_json", std::nullopt},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": Infinity}}", "malformed_json", std::nullopt},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": -Infinity}}", "malformed_json", std::nullopt},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": 1e999}}", "malformed_json", std::nullopt},
        {"[1, 2]", "invalid_job", std::nullopt},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": \"ten\"}}", "invalid_job", "spec.seconds"},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": 601}}", "invalid_job", "spec.seconds"},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": -1}}", "invalid_job", "spec.seconds"},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": 1, \"fail\": \"yes\"}}", "invalid_job", "spec.fail"},
        {"{\"type\": \"sleep\", \"spec\": {\"secs\": 1}}", "invalid_job", "spec.secs"},
        {"{\"type\": 5, \"spec\": {}}", "invalid_job", "type"},
        {"{\"type\": \"warp\", \"spec\": {}}", "invalid_job", "type"},
        {"{\"spec\": {\"seconds\": 1}}", "invalid_job", "type"},
        {"{\"type\": \"sleep\"}", "invalid_job", "spec"},
        {"{\"type\": \"sleep\", \"spec\": [1]}", "invalid_job", "spec"},
        {"{\"type\": \"sleep\", \"name\": 7, \"spec\": {\"seconds\": 1}}", "invalid_job", "name"},
        {"{\"type\": \"sleep\", \"spec\": {\"seconds\": 1}, \"extra\": 1}", "invalid_job", "extra"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.body);
        expect_error(agad->post("/v1/jobs", c.body), 400, c.code, c.field);
    }
    expect_error(agad->post("/v1/jobs", std::string(10000, ' ')), 413, "payload_too_large");
    expect_error(agad->get("/v1/jobs/0123456789abcdef0123456789abcdef"), 404, "not_found");
    expect_error(agad->get("/v1/jobs/nope"), 404, "not_found");
    expect_error(agad->del("/v1/jobs/0123456789abcdef0123456789abcdef"), 404, "not_found");
    expect_error(agad->get("/v1/jobs/0123456789abcdef0123456789abcdef/result"), 404, "not_found");
    expect_error(agad->get("/v2/jobs"), 404, "not_found");
    expect_error(agad->get("/nope"), 404, "not_found");  // "/" is the viewer (test_viewer_routes.cpp)
    Reply r = agad->send("PUT", "/v1/jobs", "{}");
    expect_error(r, 405, "method_not_allowed");
    EXPECT_NE(r.header("Allow").find("POST"), std::string::npos);
    expect_error(agad->post("/v1/health", "{}"), 405, "method_not_allowed");
    expect_error(agad->send("PATCH", "/v1/jobs/0123456789abcdef0123456789abcdef", "{}"), 405,
                 "method_not_allowed");
    expect_error(agad->del("/v1/jobs"), 405, "method_not_allowed");
    // Nothing invalid was queued, and the daemon still answers.
    EXPECT_TRUE(agad->get("/v1/jobs").doc()["jobs"].empty());
    EXPECT_EQ(agad->get("/v1/health").status, 200);
}

TEST_F(ServerHttp, FullQueueAnswers503WithRetryAfter) {
    start({"--workers", "1", "--max-queue", "2"});
    const std::string running = agad->submit(sleep_job(60));
    agad->wait_for(running, [](const json& j) { return j["status"] == "running"; });
    const std::string q1 = agad->submit(sleep_job(60));
    const std::string q2 = agad->submit(sleep_job(60));
    const Reply r = agad->post_json("/v1/jobs", sleep_job(60));
    expect_error(r, 503, "queue_full");
    EXPECT_FALSE(r.header("Retry-After").empty());
    ASSERT_EQ(agad->del("/v1/jobs/" + q1).status, 200);
    EXPECT_EQ(agad->post_json("/v1/jobs", sleep_job(0)).status, 202);  // room again
    for (const auto& id : {running, q2}) agad->del("/v1/jobs/" + id);
}

TEST_F(ServerHttp, ConcurrentSubmissionsAreNeitherLostNorDuplicated) {
    start({"--workers", "2"});
    constexpr int threads = 8, per_thread = 25;
    std::vector<std::vector<std::string>> ids(threads);
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
            for (int i = 0; i < per_thread; ++i) {
                const Reply r =
                    agad->post_json("/v1/jobs", sleep_job(0, numbered(numbered("c", t) + "-", i)));
                if (r.status == 202) ids[t].push_back(r.doc()["id"]);
            }
        });
    for (auto& th : pool) th.join();
    std::set<std::string> unique;
    for (const auto& v : ids) unique.insert(v.begin(), v.end());
    ASSERT_EQ(unique.size(), static_cast<std::size_t>(threads * per_thread));
    for (const auto& id : unique) ASSERT_EQ(agad->wait_finished(id)["status"], "succeeded") << id;
    EXPECT_EQ(agad->get("/v1/jobs?limit=1000").doc()["jobs"].size(), unique.size());
    EXPECT_EQ(agad->get("/v1/results?limit=1000").doc()["results"].size(), unique.size());
    for (const auto& id : unique) ASSERT_EQ(agad->get("/v1/jobs/" + id + "/result").status, 200);
}

// Counts the runs of each job that ended with `outcome`, straight from the database file.
std::map<std::string, int> outcomes(const std::string& db_path, const std::string& outcome) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, "SELECT job_id, COUNT(*) FROM job_runs WHERE outcome = ?1 GROUP BY job_id", -1,
                       &st, nullptr);
    sqlite3_bind_text(st, 1, outcome.c_str(), -1, SQLITE_TRANSIENT);
    std::map<std::string, int> out;
    while (sqlite3_step(st) == SQLITE_ROW)
        out[reinterpret_cast<const char*>(sqlite3_column_text(st, 0))] = sqlite3_column_int(st, 1);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return out;
}

TEST_F(ServerHttp, KillNineThenRestartRunsEveryJobExactlyOnce) {
    start({"--workers", "2"});
    // Two long jobs are running at the kill (they cannot finish before it: the kill follows
    // the poll that saw them running), three short ones wait in the queue.
    std::vector<std::string> ids;
    for (int i = 0; i < 5; ++i) ids.push_back(agad->submit(sleep_job(i < 2 ? 3.0 : 0.1)));
    agad->wait_for(ids[1], [](const json& j) { return j["status"] == "running"; });
    agad->wait_for(ids[0], [](const json& j) { return j["status"] == "running"; });
    agad->kill9();

    start({"--workers", "2"});
    const auto opened = agad->log_events("store.opened");
    ASSERT_EQ(opened.size(), 2u);
    EXPECT_EQ(opened.back()["recovered_requeued"], 2);
    for (const auto& id : ids) {
        const json done = agad->wait_finished(id);
        EXPECT_EQ(done["status"], "succeeded") << id;
        EXPECT_EQ(agad->get("/v1/jobs/" + id + "/result").status, 200);
    }
    EXPECT_EQ(agad->get("/v1/jobs/" + ids[0]).doc()["attempts"], 2);
    agad->terminate();
    EXPECT_EQ(agad->wait_exit(), 0);

    const auto succeeded = outcomes(dir.file("aga.db"), "succeeded");
    const auto crashed = outcomes(dir.file("aga.db"), "crashed");
    for (const auto& id : ids) EXPECT_EQ(succeeded.count(id) ? succeeded.at(id) : 0, 1) << id;
    EXPECT_EQ(crashed.size(), 2u);
    EXPECT_EQ(crashed.count(ids[0]), 1u);
    EXPECT_EQ(crashed.count(ids[1]), 1u);
}

TEST_F(ServerHttp, SecondDaemonOnTheSameDatabaseIsRefused) {
    start({"--workers", "1"});
    const std::string id = agad->submit(sleep_job(60));
    agad->wait_for(id, [](const json& j) { return j["status"] == "running"; });
    Daemon second(dir.file("aga.db"), dir.file("second.log"), {"--workers", "1"});
    std::string why;
    EXPECT_FALSE(second.try_start(&why));
    EXPECT_EQ(why, "agad exited during start-up");
    const auto fatal = second.log_events("fatal");
    ASSERT_EQ(fatal.size(), 1u) << second.log();
    EXPECT_NE(fatal[0]["message"].get<std::string>().find("another agad"), std::string::npos);
    // However the file is named: a symbolic link to it, a path through a linked folder, a hard link.
    namespace fs = std::filesystem;
    fs::create_symlink(dir.file("aga.db"), dir.file("link.db"));
    fs::create_directory(dir.file("real"));
    fs::create_directory_symlink(dir.path(), dir.file("real/up"));
    fs::create_hard_link(dir.file("aga.db"), dir.file("hard.db"));
    for (const std::string name : {"link.db", "real/up/aga.db", "hard.db"}) {
        Daemon other(dir.file(name), dir.file("other.log"), {"--workers", "1"});
        EXPECT_FALSE(other.try_start(&why)) << name;
        EXPECT_EQ(why, "agad exited during start-up") << name;
        const auto refused = other.log_events("fatal");
        ASSERT_EQ(refused.size(), 1u) << other.log();
        const std::string message = refused[0]["message"].get<std::string>();
        // Through symbolic links the resolved file is named; a hard link has no other name.
        const std::string real = fs::canonical(dir.file(name == "hard.db" ? "hard.db" : "aga.db")).string();
        EXPECT_NE(message.find("another agad is using " + real), std::string::npos)
            << name << ": " << message;
        EXPECT_NE(message.find(name), std::string::npos) << message;  // and says how it was named
        fs::remove(dir.file("other.log"));
    }
    // The first daemon's running job was left alone.
    const json j = agad->get("/v1/jobs/" + id).doc();
    EXPECT_EQ(j["status"], "running");
    EXPECT_EQ(j["attempts"], 1);
    agad->del("/v1/jobs/" + id);
}

// The database file removed or replaced under a running agad is an outage of the store, seen
// within a heartbeat: submissions and reads answer 503 store_unavailable with Retry-After (never
// 202 into a file that is gone, never 500), liveness stays 200 and says so, readiness is 503, and
// the log says it once however many requests failed.
TEST_F(ServerHttp, RemovedOrReplacedDatabaseIsAnOutageNotAnError) {
    namespace fs = std::filesystem;
    for (const bool replace : {false, true}) {
        SCOPED_TRACE(replace ? "replaced" : "removed");
        start({"--workers", "1", "--heartbeat-ms", "200"});
        const std::string done = agad->submit(sleep_job(0));
        agad->wait_finished(done);
        const Reply ready = agad->get("/v1/ready");
        EXPECT_EQ(ready.status, 200) << ready.body;
        EXPECT_EQ(ready.doc()["store"]["status"], "ok");
        for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(dir.file(std::string("aga.db") + suffix));
        if (replace) {
            std::ofstream(dir.file("aga.db")) << "not the job store";
        }
        // Within a heartbeat (200 ms), without any request, the log reports the outage.
        const auto t0 = std::chrono::steady_clock::now();
        while (agad->log_events("store.unavailable").empty() &&
               std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5))
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        const double noticed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        EXPECT_LT(noticed_s, 1.0) << "the outage was logged after " << noticed_s << " s";
        for (int i = 0; i < 5; ++i) {
            const Reply r = agad->post_json("/v1/jobs", sleep_job(0));
            expect_error(r, 503, "store_unavailable");
            EXPECT_EQ(r.header("Retry-After"), "2");
            expect_error(agad->get("/v1/jobs/" + done), 503, "store_unavailable");
        }
        const Reply health = agad->get("/v1/health");
        EXPECT_EQ(health.status, 200);
        EXPECT_EQ(health.doc()["status"], "ok");
        EXPECT_EQ(health.doc()["store"]["status"], "unavailable");
        const std::string reason = health.doc()["store"].value("reason", "");
        EXPECT_NE(reason.find(replace ? "was replaced" : "was removed"), std::string::npos) << reason;
        const Reply not_ready = agad->get("/v1/ready");
        expect_error(not_ready, 503, "store_unavailable");
        EXPECT_EQ(not_ready.doc()["status"], "store_unavailable");
        EXPECT_FALSE(not_ready.header("Retry-After").empty());
        // Once for the outage, not once per failed request or heartbeat; never an internal error.
        EXPECT_EQ(agad->log_events("store.unavailable").size(), 1u);
        EXPECT_TRUE(agad->log_events("http.internal_error").empty());
        EXPECT_TRUE(agad->log_events("worker.store_error").empty());
        agad->terminate();
        agad->wait_exit();
        agad.reset();
        for (const char* suffix : {"", "-wal", "-shm", ".lock"})
            fs::remove(dir.file(std::string("aga.db") + suffix));
        fs::remove(dir.file("agad.log"));
    }
}

TEST_F(ServerHttp, JobInterruptedTooOftenFails) {
    start({"--workers", "1", "--max-attempts", "1"});
    const std::string id = agad->submit(sleep_job(60));
    agad->wait_for(id, [](const json& j) { return j["status"] == "running"; });
    agad->kill9();
    start({"--workers", "1", "--max-attempts", "1"});
    const json j = agad->get("/v1/jobs/" + id).doc();
    EXPECT_EQ(j["status"], "failed");
    EXPECT_EQ(j["error"]["code"], "max_attempts");
}

TEST_F(ServerHttp, SigtermStopsCleanlyAndRequeuesRunningJobs) {
    start({"--workers", "1"});
    const std::string running = agad->submit(sleep_job(60));
    const std::string queued = agad->submit(sleep_job(60));
    agad->wait_for(running, [](const json& j) { return j["status"] == "running"; });
    agad->terminate();
    EXPECT_EQ(agad->wait_exit(), 0);
    const auto stopped = agad->log_events("stopped");
    ASSERT_EQ(stopped.size(), 1u);
    EXPECT_EQ(stopped[0]["clean"], true);

    const auto interrupted = outcomes(dir.file("aga.db"), "interrupted");
    EXPECT_EQ(interrupted.count(running), 1u);

    start({"--workers", "1"});
    EXPECT_EQ(agad->log_events("store.opened").back()["recovered_requeued"], 0);  // nothing was left running
    const json again = agad->wait_for(running, [](const json& j) { return j["status"] == "running"; });
    EXPECT_EQ(again["attempts"], 1);  // a clean shutdown does not count against max attempts
    EXPECT_EQ(agad->get("/v1/jobs/" + queued).doc()["status"], "queued");
    agad->del("/v1/jobs/" + running);
    agad->del("/v1/jobs/" + queued);
}

TEST_F(ServerHttp, MigratesAnOldDatabaseOnStart) {
    // A version-1 database as an older agad left it: no summary columns, no job_runs.
    {
        sqlite3* db = nullptr;
        ASSERT_EQ(sqlite3_open(dir.file("aga.db").c_str(), &db), SQLITE_OK);
        std::ifstream in(AGA_SOURCE_DIR "/tests/server/fixtures/schema_v1.sql");
        std::stringstream sql;
        sql << in.rdbuf();
        ASSERT_FALSE(sql.str().empty());
        char* err = nullptr;
        ASSERT_EQ(sqlite3_exec(db, sql.str().c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
        sqlite3_close(db);
    }
    start();
    EXPECT_EQ(agad->get("/v1/version").doc()["schema_version"], aga::server::Store::latest_schema_version());
    const json results = agad->get("/v1/results?body=mars").doc()["results"];
    ASSERT_EQ(results.size(), 1u);
    EXPECT_EQ(results[0]["id"], "00000000000000000000000000000001");
    EXPECT_EQ(results[0]["name"], "legacy patch");
    EXPECT_DOUBLE_EQ(results[0]["delta_speed_aga_mps"].get<double>(), 1234.5);
    EXPECT_DOUBLE_EQ(results[0]["delta_speed_ga_mps"].get<double>(), 1000.25);
    EXPECT_DOUBLE_EQ(results[0]["speed_before_mps"].get<double>(), 24000.0);
    EXPECT_EQ(agad->get("/v1/jobs/00000000000000000000000000000001/result").doc()["summary"]["v_inf_in_mps"],
              5000);
    // The queued legacy job runs in the new schema.
    EXPECT_EQ(agad->wait_finished("00000000000000000000000000000002")["status"], "succeeded");
}

// The physics job types, end to end: any failure fails (nothing here skips).
json contract_simulate_spec() {
    return json::parse(R"({
  "body": "Mars",
  "epoch": "2000-01-01T12:00:00 TDB",
  "initial_state": {"altitude_m": 162545.6, "latitude_deg": 0, "longitude_deg": 0,
                    "velocity_mps": 9000, "flight_path_angle_deg": -14.9, "heading_deg": 45},
  "vehicle": {"mass_kg": 800, "reference_area_m2": 66.67, "nose_radius_m": 1.0,
              "aerodynamics": {"model": "constant", "cl": 0.2215, "cd": 0.63}},
  "atmosphere": {"model": "exponential"},
  "perturbations": {"j2": true, "sun": false},
  "control": {"type": "constant", "bank_deg": 0},
  "integrator": {"method": "rkf78", "tolerance": 1e-10, "guidance_interval_s": 0.25,
                 "output_interval_s": 1.0, "max_time_s": 5000}
})");
}

TEST_F(ServerHttp, SimulateSpecErrorsNameTheField) {
    start();
    struct Case {
        std::function<void(json&)> edit;
        std::string field;
    };
    const std::vector<Case> cases = {
        {[](json& s) { s["initial_state"]["velocity_mps"] = "fast"; }, "spec.initial_state.velocity_mps"},
        {[](json& s) { s["initial_state"]["velocity_mps"] = -5; }, "spec.initial_state.velocity_mps"},
        {[](json& s) { s["initial_state"].erase("altitude_m"); }, "spec.initial_state.altitude_m"},
        {[](json& s) { s["integrator"]["method"] = "euler"; }, "spec.integrator.method"},
        {[](json& s) { s["body"] = "Vulcan"; }, "spec.body"},
        {[](json& s) { s.erase("body"); }, "spec.body"},
    };
    for (const auto& c : cases) {
        json spec = contract_simulate_spec();
        c.edit(spec);
        SCOPED_TRACE(spec.dump());
        expect_error(agad->post_json("/v1/jobs", {{"type", "simulate"}, {"spec", spec}}), 400, "invalid_job",
                     c.field);
    }
    // NaN cannot be written in JSON; an overflowing literal is refused before validation.
    std::string text = json({{"type", "simulate"}, {"spec", contract_simulate_spec()}}).dump();
    text.replace(text.find("9000"), 4, "9e999");
    expect_error(agad->post("/v1/jobs", text), 400, "malformed_json");
    EXPECT_TRUE(agad->get("/v1/jobs").doc()["jobs"].empty());
}

TEST_F(ServerHttp, TrajectoryIsCappedAtTheConfiguredPoints) {
    start({"--workers", "1", "--max-trajectory-points", "5"});
    const std::string id = agad->submit(sleep_job(0));
    ASSERT_EQ(agad->wait_finished(id)["status"], "succeeded");
    const json rows = agad->get("/v1/jobs/" + id + "/trajectory").doc();
    ASSERT_EQ(rows.size(), 5u);
    EXPECT_DOUBLE_EQ(rows.front()["fraction"].get<double>(), 0.0);  // the ends survive decimation
    EXPECT_DOUBLE_EQ(rows.back()["fraction"].get<double>(), 1.0);
}

TEST_F(ServerHttp, PatchResultsCarryTheHeliocentricColumns) {
    std::ifstream in(AGA_SOURCE_DIR "/examples/patch_rosetta_mars.json");
    ASSERT_TRUE(in) << "examples/patch_rosetta_mars.json is missing";
    const json job = json::parse(in);
    start();
    const std::string id = agad->submit(job);
    ASSERT_FALSE(id.empty());
    const json done = agad->wait_finished(id);
    ASSERT_EQ(done["status"], "succeeded") << done.dump();
    const json h = agad->get("/v1/jobs/" + id + "/result").doc()["summary"]["heliocentric"];
    const json rows = agad->get("/v1/results?type=patch&body=Mars").doc()["results"];
    ASSERT_EQ(rows.size(), 1u);
    // The indexed columns are the document's values, so a pipeline can filter without it.
    EXPECT_EQ(rows[0]["delta_speed_ga_mps"], h["delta_speed_ga_mps"]);
    EXPECT_EQ(rows[0]["delta_speed_aga_mps"], h["delta_speed_aga_mps"]);
    EXPECT_EQ(rows[0]["delta_inclination_aga_deg"], h["delta_inclination_aga_deg"]);
    EXPECT_EQ(rows[0]["speed_before_mps"], h["before"]["speed_mps"]);
    EXPECT_EQ(rows[0]["speed_after_aga_mps"], h["after_aga"]["speed_mps"]);
}

TEST_F(ServerHttp, SimulateAndCompareEndToEnd) {
    start();
    const std::string sim =
        agad->submit({{"type", "simulate"}, {"name", "contract"}, {"spec", contract_simulate_spec()}});
    const std::string cmp =
        agad->submit({{"type", "compare"}, {"name", "contract"}, {"spec", contract_simulate_spec()}});
    ASSERT_FALSE(sim.empty());
    ASSERT_FALSE(cmp.empty());
    const json s = agad->wait_finished(sim);
    const json c = agad->wait_finished(cmp);
    ASSERT_EQ(s["status"], "succeeded") << s.dump();
    const json result = agad->get("/v1/jobs/" + sim + "/result").doc();
    for (const char* k : {"exit_reason", "duration_s", "velocity_bending_deg", "v_inf_out_mps", "max_g_load"})
        EXPECT_TRUE(result["summary"].contains(k)) << k;
    const Reply csv = agad->get("/v1/jobs/" + sim + "/trajectory?format=csv");
    EXPECT_EQ(csv.status, 200);
    EXPECT_GT(std::count(csv.body.begin(), csv.body.end(), '\n'), 2);

    ASSERT_EQ(c["status"], "succeeded") << c.dump();
    const json cr = agad->get("/v1/jobs/" + cmp + "/result").doc();
    EXPECT_TRUE(cr.contains("ga") && cr.contains("aga")) << cr.dump();

    const json rows = agad->get("/v1/results?body=Mars&name=contract").doc()["results"];
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0]["id"], cmp);
    EXPECT_EQ(rows[0]["body"], "Mars");
    EXPECT_TRUE(rows[1].contains("exit_reason")) << rows[1].dump();
    EXPECT_EQ(agad->get("/v1/results?type=compare").doc()["results"].size(), 1u);

    // A long series is streamed in slices; both renderings must still be whole and agree.
    json fine = contract_simulate_spec();
    fine["integrator"]["output_interval_s"] = 0.04;  // ~5000 rows for the ~200 s pass
    const std::string longer = agad->submit({{"type", "simulate"}, {"spec", fine}});
    ASSERT_FALSE(longer.empty());
    ASSERT_EQ(agad->wait_finished(longer)["status"], "succeeded");
    const Reply lj = agad->get("/v1/jobs/" + longer + "/trajectory");
    const Reply lc = agad->get("/v1/jobs/" + longer + "/trajectory?format=csv");
    ASSERT_EQ(lj.status, 200);
    ASSERT_EQ(lc.status, 200);
    const json rows_json = lj.doc();
    ASSERT_TRUE(rows_json.is_array()) << lj.body.substr(0, 200);
    EXPECT_GT(rows_json.size(), 4000u);  // more than two slices of 2000
    EXPECT_EQ(static_cast<std::size_t>(std::count(lc.body.begin(), lc.body.end(), '\n')),
              rows_json.size() + 1);
    EXPECT_EQ(lc.body.find(lc.body.substr(0, lc.body.find('\n')), 1), std::string::npos);  // one header
}

}  // namespace

namespace {

// Fills a database with `n` succeeded jobs, each with a result and a trajectory, in one
// transaction (the daemon's own path would cost three fsyncs a job).
void fill_store(const std::string& path, int n) {
    { aga::server::SqliteStore migrate(path); }
    aga::api::TrajectoryTable t;
    t.columns = {"t_s", "altitude_m", "speed_mps"};
    for (int i = 0; i < 200; ++i)
        t.rows.push_back({i * 1.0, 1.2e5 - 600.0 * i + 0.1 * i * i, 9000.0 - 3.7 * i});
    const std::string blob = aga::server::encode_trajectory(t);
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    sqlite3_exec(db, "BEGIN", nullptr, nullptr, nullptr);
    sqlite3_stmt *job = nullptr, *res = nullptr, *traj = nullptr;
    sqlite3_prepare_v2(
        db,
        "INSERT INTO jobs (id, type, name, job, status, progress, created_at, started_at, finished_at, "
        "attempts) VALUES (?1, 'sleep', ?2, '{\"type\":\"sleep\",\"spec\":{\"seconds\":0}}', 'succeeded', 1, "
        "?3, ?3, ?3, 1)",
        -1, &job, nullptr);
    sqlite3_prepare_v2(db,
                       "INSERT INTO results (job_id, type, name, finished_at, document, summary) "
                       "VALUES (?1, 'sleep', ?2, ?3, ?4, '{\"slept_s\":0}')",
                       -1, &res, nullptr);
    sqlite3_prepare_v2(
        db,
        "INSERT INTO trajectories (job_id, encoding, points, data) VALUES (?1, 'aga-table-v1+zlib', 200, ?2)",
        -1, &traj, nullptr);
    const std::string doc = json({{"summary", {{"slept_s", 0}, {"padding", std::string(2000, 'x')}}}}).dump();
    for (int i = 0; i < n; ++i) {
        char id[33];
        std::snprintf(id, sizeof id, "%032x", i + 1);
        const std::string name = "bulk-" + std::to_string(i);
        for (sqlite3_stmt* st : {job, res}) {
            sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(st, 2, name.c_str(), -1, SQLITE_TRANSIENT);
            sqlite3_bind_int64(st, 3, 1700000000000LL + i);
        }
        sqlite3_bind_text(res, 4, doc.c_str(), -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(traj, 1, id, -1, SQLITE_TRANSIENT);
        sqlite3_bind_blob(traj, 2, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
        for (sqlite3_stmt* st : {job, res, traj}) {
            ASSERT_EQ(sqlite3_step(st), SQLITE_DONE) << sqlite3_errmsg(db);
            sqlite3_reset(st);
        }
    }
    ASSERT_EQ(sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
    for (sqlite3_stmt* st : {job, res, traj}) sqlite3_finalize(st);
    sqlite3_close(db);
}

std::string bulk_id(int i) {
    char id[33];
    std::snprintf(id, sizeof id, "%032x", i + 1);
    return id;
}

TEST_F(ServerHttp, MemoryStaysFlatOverALargeStore) {
    constexpr int jobs = 10000;
    fill_store(dir.file("aga.db"), jobs);
    start({"--workers", "1"});
    EXPECT_NE(agad->get("/metrics").body.find("aga_jobs{type=\"sleep\",status=\"succeeded\"} 10000"),
              std::string::npos);
    const auto serve = [&](int from, int to) {
        for (int i = from; i < to; ++i) {
            const std::string id = bulk_id(i);
            ASSERT_EQ(agad->get("/v1/jobs/" + id + "/trajectory").status, 200) << id;
            ASSERT_EQ(agad->get("/v1/jobs/" + id + "/result").status, 200) << id;
        }
        ASSERT_EQ(agad->get("/v1/jobs?limit=1000").doc()["jobs"].size(), 1000u);
        ASSERT_EQ(agad->get("/v1/results?limit=1000").doc()["results"].size(), 1000u);
    };
    serve(0, 200);  // warm up: page caches, thread stacks, allocator arenas
    const long before = agad->rss_bytes();
    serve(200, 2200);
    const long after = agad->rss_bytes();
    ASSERT_GT(before, 0);
    RecordProperty("rss_before_bytes", std::to_string(before));
    RecordProperty("rss_after_bytes", std::to_string(after));
    // 2000 more distinct results and trajectories (~40 MB of JSON served) must not stay
    // resident: nothing is cached per job, everything is read from SQLite per request.
    EXPECT_LT(after - before, 16L << 20) << "RSS " << before << " -> " << after;
}

}  // namespace
