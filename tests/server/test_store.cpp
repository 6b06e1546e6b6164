// The trajectory codec, the error boundary and the flags (the store itself: test_store_conformance.cpp).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "aga/api/job.hpp"
#include "aga/server/service.hpp"
#include "aga/server/slurm_executor.hpp"
#include "aga/server/trajectory_codec.hpp"
#include "daemon_process.hpp"

using namespace aga::server;
using json = nlohmann::json;

namespace {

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
    // Hosts sharing a store: an id of their own, a lease renewed at least three times a period.
    const auto h = parse_args({"--host-id", "node-a", "--lease-ms", "3000", "--heartbeat-ms", "500"});
    EXPECT_EQ(h->host_id, "node-a");
    EXPECT_EQ(h->lease_ms, 3000);
    EXPECT_FALSE(parse_args({})->host_id.empty());  // hostname-pid
    EXPECT_THROW(parse_args({"--lease-ms", "3000", "--heartbeat-ms", "1001"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--host-id", ""}), std::invalid_argument);
}

// The message of the std::invalid_argument that parse_args throws for `args` ("" when none).
std::string config_error(const std::vector<std::string>& args) {
    try {
        parse_args(args);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

// A folder holding executables of the given names (each `exit 0`), removed with the object.
struct ProgramFolder {
    std::filesystem::path dir;
    explicit ProgramFolder(std::initializer_list<const char*> names) {
        dir =
            std::filesystem::temp_directory_path() / ("aga-programs-" + std::to_string(::getpid()) + "-" +
                                                      std::to_string(reinterpret_cast<std::uintptr_t>(this)));
        std::filesystem::create_directories(dir);
        for (const char* n : names) {
            std::ofstream(dir / n) << "#!/bin/sh\nexit 0\n";
            std::filesystem::permissions(dir / n, std::filesystem::perms::owner_all);
        }
    }
    ~ProgramFolder() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string aga() const { return (dir / "aga").string(); }
};

TEST(ServerConfig, SlurmExecutorSettings) {
    EXPECT_EQ(parse_args({})->executor, "local");
    const std::string pg = "postgresql://aga@127.0.0.1:5432/aga";
    const ProgramFolder programs({"aga", "aga-task"});
    const auto c = parse_args({"--db",
                               pg,
                               "--executor",
                               "slurm",
                               "--slurm-partition",
                               "compute",
                               "--slurm-account",
                               "proj1",
                               "--slurm-time",
                               "1-02:30:00",
                               "--slurm-mem",
                               "2G",
                               "--slurm-cpus-per-task",
                               "2",
                               "--slurm-max-parallel",
                               "16",
                               "--slurm-extra",
                               "--qos=long  --exclusive",
                               "--slurm-aga",
                               programs.aga()});
    ASSERT_TRUE(c);
    EXPECT_EQ(c->executor, "slurm");
    EXPECT_EQ(c->slurm.partition, "compute");
    EXPECT_EQ(c->slurm.account, "proj1");
    EXPECT_EQ(c->slurm.time, "1-02:30:00");
    EXPECT_EQ(c->slurm.mem, "2G");
    EXPECT_EQ(c->slurm.cpus_per_task, 2);
    EXPECT_EQ(c->slurm.max_parallel, 16);
    EXPECT_EQ(c->slurm.extra, (std::vector<std::string>{"--qos=long", "--exclusive"}));
    EXPECT_EQ(c->slurm.aga, programs.aga());
    // The array's elements are other processes: a SQLite file cannot be their store.
    EXPECT_NE(
        config_error({"--db", "x.db", "--executor", "slurm", "--slurm-aga", "/bin/true"}).find("PostgreSQL"),
        std::string::npos);
    EXPECT_NE(config_error({"--executor", "pbs"}).find("--executor expects local or slurm"),
              std::string::npos);
    for (const char* t : {"abc", "1:", "-5", "1-", ""})
        EXPECT_NE(config_error({"--slurm-time", t}).find("--slurm-time"), std::string::npos) << t;
    for (const char* m : {"2X", "G", "-1", "1.5G"})
        EXPECT_NE(config_error({"--slurm-mem", m}).find("--slurm-mem"), std::string::npos) << m;
    EXPECT_NE(config_error({"--slurm-partition", "a b"}).find("--slurm-partition"), std::string::npos);
    EXPECT_NE(config_error({"--slurm-max-parallel", "0"}).find("--slurm-max-parallel"), std::string::npos);
    EXPECT_NE(config_error({"--db", pg, "--executor", "slurm", "--slurm-aga", "/nonexistent/aga"})
                  .find("--slurm-aga"),
              std::string::npos);
    // `aga task` execs aga-task beside aga: an aga without it is refused at start-up, not found
    // out by every element of every array.
    const ProgramFolder lone({"aga"});
    EXPECT_NE(config_error({"--db", pg, "--executor", "slurm", "--slurm-aga", lone.aga()})
                  .find("no executable aga-task"),
              std::string::npos);
}

TEST(SlurmExecutor, SbatchCommandAndArraySize) {
    // K at once and K waiting to replace elements that end early; one per task without K, at
    // most 1000 (MaxArraySize defaults to 1001).
    EXPECT_EQ(slurm_array_size(10, 2), 4u);
    EXPECT_EQ(slurm_array_size(3, 2), 3u);
    EXPECT_EQ(slurm_array_size(10, 0), 10u);
    EXPECT_EQ(slurm_array_size(5000, 0), 1000u);
    EXPECT_EQ(slurm_array_size(0, 0), 1u);
    ServerConfig c = *parse_args({"--db", "postgresql://aga@db/it's", "--lease-ms", "3000", "--heartbeat-ms",
                                  "500", "--max-attempts", "4"});
    c.executor = "slurm";
    c.slurm.aga = "/opt/aga/bin/aga";
    c.slurm.partition = "debug";
    c.slurm.max_parallel = 2;
    c.slurm.extra = {"--qos=x"};
    const auto argv = sbatch_command(c, "0123456789abcdef0123456789abcdef", 10);
    ASSERT_GE(argv.size(), 6u);
    EXPECT_EQ(argv[0], "sbatch");
    EXPECT_EQ(argv[1], "--parsable");
    EXPECT_EQ(argv[2], "--array=0-3%2");
    EXPECT_EQ(argv[3], "--job-name=aga-0123456789ab");
    EXPECT_EQ(argv[4], "--partition=debug");
    EXPECT_EQ(argv[5], "--qos=x");
    // One shell word a value, a quote inside as '\'' (POSIX sh): sh reads back the same words.
    const std::string& wrap = argv.back();
    ASSERT_EQ(
        wrap.rfind("--wrap=exec '/opt/aga/bin/aga' 'task' '--db' 'postgresql://aga@db/it'\\''s' '--job' "
                   "'0123456789abcdef0123456789abcdef' '--until-empty' '--lease-ms' '3000' '--heartbeat-ms' "
                   "'500' '--max-attempts' '4'",
                   0),
        0u)
        << wrap;
    const CommandResult echo =
        run_command({"sh", "-c", "printf '%s\\n' " + wrap.substr(12) + " | head -4"}, 10);
    EXPECT_EQ(echo.status, 0);
    EXPECT_EQ(echo.output, "/opt/aga/bin/aga\ntask\n--db\npostgresql://aga@db/it's\n");
}

TEST(SlurmExecutor, RunCommandReportsStatusOutputAndFailures) {
    const CommandResult r = run_command({"sh", "-c", "echo out; echo err >&2; exit 3"}, 10);
    EXPECT_EQ(r.status, 3);
    EXPECT_EQ(r.output, "out\nerr\n");
    const CommandResult missing = run_command({"/nonexistent/sbatch"}, 10);
    EXPECT_EQ(missing.status, -1);
    EXPECT_EQ(missing.error, "No such file or directory");
    const CommandResult slow = run_command({"sleep", "10"}, 0.2);
    EXPECT_EQ(slow.status, -1);
    EXPECT_NE(slow.error.find("no answer within 0.2"), std::string::npos);
}

}  // namespace
