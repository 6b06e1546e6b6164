// Errors with one meaning (docs/architecture.md, "Errors"): only api::RunError (and core's
// ComputationError, which the job layer turns into one) is a run failure shown to users with its
// message; any other exception is an internal error whose text stays in the log. One test per
// boundary: the worker pool in process, the same through HTTP (a job and a sweep's cases, which
// run_task runs), and `aga run`'s exit status. The `sleep` job's diagnostic "fail_with" throws each
// type where a runner would.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>

#include "aga/server/config.hpp"
#include "aga/server/metrics.hpp"
#include "aga/server/sqlite_store.hpp"
#include "aga/server/worker_pool.hpp"
#include "daemon_process.hpp"

using aga::test::Daemon;
using aga::test::json;
using aga::test::TempDir;

namespace {

json failing_sleep(const std::string& fail_with) {
    return {{"type", "sleep"}, {"spec", {{"seconds", 0}, {"fail_with", fail_with}}}};
}

// The text every internal exception of the diagnostic carries; it must never reach a user.
constexpr const char* secret = "secret detail";

struct Case {
    const char* fail_with;
    const char* code;
    const char* message;
};
const Case cases[] = {
    {"run_error", "run_failed", "sleep job asked to fail with a RunError"},
    {"computation_error", "run_failed", "sleep job asked to fail in core"},
    // A plain runtime_error is not a run failure: only RunError's message is written for users, so
    // any other type is a bug like the others and its text stays in the log.
    {"runtime_error", "internal_error", "the job failed with an internal error"},
    {"logic_error", "internal_error", "the job failed with an internal error"},
    {"out_of_range", "internal_error", "the job failed with an internal error"},
};

}  // namespace

// The worker boundary: WorkerPool::run_one's mapping, on a store in this process.
TEST(ErrorPolicy, WorkerPoolGivesRunFailedOnlyForARunError) {
    TempDir dir;
    aga::server::SqliteStore store(dir.file("aga.db"));
    aga::server::ServerConfig config;
    config.workers = 1;
    aga::server::Metrics metrics;
    std::vector<std::string> ids;
    for (const Case& c : cases)
        ids.push_back(store.submit(failing_sleep(c.fail_with), std::nullopt, "h", 100).id);
    testing::internal::CaptureStderr();  // the pool's log lines
    {
        aga::server::WorkerPool pool(store, config, metrics);
        pool.start();
        pool.notify();
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        for (const auto& id : ids)
            while (store.get(id)->status != "failed" && std::chrono::steady_clock::now() < deadline)
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
        pool.shutdown(5.0);
    }
    const std::string log = testing::internal::GetCapturedStderr();
    for (std::size_t k = 0; k < ids.size(); ++k) {
        const auto rec = store.get(ids[k]);
        ASSERT_TRUE(rec.has_value());
        EXPECT_EQ(rec->status, "failed") << cases[k].fail_with;
        EXPECT_EQ(rec->error_code.value_or(""), cases[k].code) << cases[k].fail_with;
        EXPECT_EQ(rec->error_message.value_or(""), cases[k].message) << cases[k].fail_with;
    }
    // The detail of a bug is in the log, once per internal error.
    EXPECT_NE(log.find("secret detail of a runtime_error"), std::string::npos) << log;
    EXPECT_NE(log.find("secret detail of a logic_error"), std::string::npos) << log;
    EXPECT_NE(log.find("secret detail of an out_of_range"), std::string::npos) << log;
}

// The HTTP boundary: what a client is shown of a failed job (its document, its /result's 409) and
// of a sweep's failed cases (run_task); the agad log has the detail.
TEST(ErrorPolicy, HttpShowsARunErrorsMessageAndNoInternalText) {
    TempDir dir;
    Daemon agad(dir.file("aga.db"), dir.file("agad.log"), {"--workers", "2"});
    agad.start();
    for (const Case& c : cases) {
        const std::string id = agad.submit(failing_sleep(c.fail_with));
        const json done = agad.wait_finished(id);
        EXPECT_EQ(done["status"], "failed") << c.fail_with;
        EXPECT_EQ(done["error"]["code"], c.code) << c.fail_with;
        EXPECT_EQ(done["error"]["message"], c.message) << c.fail_with;
        const auto result = agad.get("/v1/jobs/" + id + "/result");
        EXPECT_EQ(result.status, 409);
        EXPECT_EQ(result.doc()["error"]["code"], "job_failed");
        EXPECT_NE(result.body.find(c.message), std::string::npos) << result.body;
        EXPECT_EQ(result.body.find(secret), std::string::npos) << result.body;
        EXPECT_EQ(agad.get("/v1/jobs/" + id).body.find(secret), std::string::npos);
    }
    const json sweep = {{"type", "sweep"},
                        {"spec",
                         {{"base", failing_sleep("run_error")},
                          {"axes", {{{"path", "fail_with"}, {"values", {"run_error", "runtime_error"}}}}},
                          {"outputs", {"summary.slept_s"}}}}};
    const std::string id = agad.submit(sweep);
    EXPECT_EQ(agad.wait_finished(id)["status"], "succeeded");  // failed cases do not fail a sweep
    const auto result = agad.get("/v1/jobs/" + id + "/result");
    ASSERT_EQ(result.status, 200) << result.body;
    const json table = result.doc()["table"];
    const auto& columns = table["columns"];
    const auto error_col = std::find(columns.begin(), columns.end(), "error") - columns.begin();
    ASSERT_EQ(table["rows"].size(), 2u);
    EXPECT_EQ(table["rows"][0][error_col], "sleep job asked to fail with a RunError");
    EXPECT_EQ(table["rows"][1][error_col], "the case failed with an internal error");
    EXPECT_EQ(result.body.find(secret), std::string::npos);
    const std::string log = agad.log();
    EXPECT_NE(log.find("secret detail of a runtime_error"), std::string::npos);
    EXPECT_FALSE(agad.log_events("task.internal_error").empty());
}

namespace {
struct Cli {
    int status;
    std::string stderr_text;
};
Cli run_aga(const std::string& job_file, const std::string& env = "") {
    const std::string cmd =
        env + " " + std::string(AGA_BINARY_DIR) + "/tools/aga run " + job_file + " --quiet 2>&1 >/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    std::string text;
    char buf[4096];
    while (std::size_t n = fread(buf, 1, sizeof buf, p)) text.append(buf, n);
    const int status = pclose(p);
    return {WEXITSTATUS(status), text};
}
}  // namespace

// The `aga` boundary: exit 1 with the message for a run failure, 3 with a generic message for a
// bug (its text only with AGA_DEBUG=1).
TEST(ErrorPolicy, AgaExitsOneForARunErrorAndThreeForABug) {
    TempDir dir;
    for (const Case& c : cases) {
        const std::string file = dir.file(std::string(c.fail_with) + ".json");
        std::ofstream(file) << failing_sleep(c.fail_with).dump();
        const Cli r = run_aga(file);
        if (std::string(c.code) == "run_failed") {
            EXPECT_EQ(r.status, 1) << c.fail_with << ": " << r.stderr_text;
            EXPECT_NE(r.stderr_text.find(std::string("aga: run failed: ") + c.message), std::string::npos)
                << r.stderr_text;
        } else {
            EXPECT_EQ(r.status, 3) << c.fail_with << ": " << r.stderr_text;
            EXPECT_NE(r.stderr_text.find("aga: internal error"), std::string::npos) << r.stderr_text;
            EXPECT_EQ(r.stderr_text.find(secret), std::string::npos) << r.stderr_text;
            const Cli debug = run_aga(file, "AGA_DEBUG=1");
            EXPECT_EQ(debug.status, 3);
            EXPECT_NE(debug.stderr_text.find(secret), std::string::npos) << debug.stderr_text;
        }
    }
}
