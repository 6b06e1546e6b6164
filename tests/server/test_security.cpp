// Attacks on a real agad (docs/reliability.md; docs/service.md, "Files named by a spec" to "Runs
// that never end"): files named by a spec, deep nesting, and the like.
// Each test states the attack and checks the daemon refuses it quickly, leaks nothing, and keeps
// answering.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include "aga/api/simulate_spec.hpp"
#include "aga/server/service.hpp"
#include "daemon_process.hpp"

using aga::test::Daemon;
using aga::test::json;
using aga::test::Reply;
using aga::test::TempDir;

namespace {

struct Security : ::testing::Test {
    TempDir dir;
    std::unique_ptr<Daemon> agad;
    void start(std::vector<std::string> args = {"--workers", "1"}) {
        agad = std::make_unique<Daemon>(dir.file("aga.db"), dir.file("agad.log"), std::move(args));
        agad->start();
    }
    void TearDown() override {
        if (HasFailure() && agad)
            std::cerr << "---- agad log ----\n" << agad->log() << "------------------\n";
    }
    // POSTs `body` and returns the reply with the seconds it took.
    std::pair<Reply, double> timed_post(const std::string& body) {
        const auto t0 = std::chrono::steady_clock::now();
        Reply r = agad->post("/v1/jobs", body);
        return {r, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
    }
};

json simulate_job() {
    return json::parse(R"({"type": "simulate", "spec": {
        "body": "mars",
        "initial_state": {"altitude_m": 130000, "latitude_deg": 0, "longitude_deg": 0, "velocity_mps": 6000,
                          "flight_path_angle_deg": -10, "heading_deg": 90},
        "vehicle": {"mass_kg": 1000, "reference_area_m2": 10, "aerodynamics": {"model": "constant", "cl": 0.3, "cd": 1.2}},
        "control": {"type": "constant", "bank_deg": 0}}})");
}

json waverider_geometry() {
    return {{"type", "waverider"},    {"width_m", 2.0},        {"length_m", 5.0}, {"n", 0.5},
            {"wedge_angle_deg", 5.0}, {"shock_angle_deg", 9.0}};
}

// A vehicle flying a small waverider at its maximum L/D (cheap to build: coarse mesh and grids).
json small_waverider_vehicle(int spanwise_intervals) {
    return {{"mass_kg", 800.0},
            {"reference_area_scale", 10.0},
            {"aerodynamics",
             {{"model", "waverider"},
              {"geometry", waverider_geometry()},
              {"mesh", {{"streamwise_stations", 12}, {"spanwise_intervals", spanwise_intervals}}},
              {"grids", {{"alpha_deg", {0, 5, 10, 15}}, {"mach", {2, 10, 30}}, {"speed_ratio", {1, 10}}}}}}};
}

// Every job that names `path` in one of the file-taking keys, with the field it names.
std::vector<std::pair<json, std::string>> file_naming_jobs(const std::string& path) {
    std::vector<std::pair<json, std::string>> out;
    json j = simulate_job();
    j["spec"]["vehicle"]["aerodynamics"] = {{"model", "table"}, {"file", path}};
    out.emplace_back(j, "spec.vehicle.aerodynamics.file");
    j = simulate_job();
    j["spec"]["atmosphere"] = {{"model", "tabulated"}, {"file", path}};
    out.emplace_back(j, "spec.atmosphere.file");
    j = simulate_job();
    j["spec"]["vehicle"]["aerodynamics"] = {{"model", "waverider"},
                                            {"geometry", waverider_geometry()},
                                            {"databases", {{"continuum_file", path}}}};
    out.emplace_back(j, "spec.vehicle.aerodynamics.databases.continuum_file");
    j["spec"]["vehicle"]["aerodynamics"]["databases"] = {{"free_molecular_file", path}};
    out.emplace_back(j, "spec.vehicle.aerodynamics.databases.free_molecular_file");
    json mesh = {{"type", "aerodb"}, {"spec", json::object()}};
    mesh["spec"]["geometry"] = {{"type", "mesh"}, {"path", path}, {"reference_area_m2", 1}, {"length_m", 1}};
    out.emplace_back(mesh, "spec.geometry.path");
    json dsmc = {{"type", "aerodb"}, {"spec", json::object()}};
    dsmc["spec"]["geometry"] = waverider_geometry();
    dsmc["spec"]["databases"]["free_molecular_dsmc"] = {{"surface_file", path}, {"cases", json::array()}};
    out.emplace_back(dsmc, "spec.databases.free_molecular_dsmc.surface_file");
    return out;
}

}  // namespace

TEST_F(Security, FileNamingJobsAreRefusedAtOnceWithNothingLeaked) {
    // A spec naming a server file: reading /dev/zero would take gigabytes, a FIFO would hang the
    // POST, and an error quoting /etc/passwd would leak it (docs/service.md, "Files named by a
    // spec").
    start();
    const std::string fifo = dir.file("fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    for (const std::string& path :
         {std::string("/dev/zero"), std::string("/dev/urandom"), std::string("/etc/passwd"),
          std::string("/proc/self/maps"), fifo, std::string("/no/such/file")}) {
        std::string first_message;
        for (const auto& [job, field] : file_naming_jobs(path)) {
            SCOPED_TRACE(path + " at " + field);
            const auto [r, seconds] = timed_post(job.dump());
            EXPECT_EQ(r.status, 400) << r.body;
            EXPECT_EQ(r.doc()["error"].value("field", ""), field) << r.body;
            EXPECT_LT(seconds, 2.0);  // a bound against hangs, not a speed figure
            const std::string m = r.doc()["error"].value("message", "");
            EXPECT_EQ(m.find("daemon:"), std::string::npos) << m;
            EXPECT_EQ(m.find("root:"), std::string::npos) << m;
            EXPECT_EQ(m.find(path), std::string::npos) << m;  // not even the name
        }
    }
    EXPECT_LT(agad->rss_bytes(), 500L << 20);
    EXPECT_EQ(agad->get("/v1/health").status, 200);
    EXPECT_TRUE(agad->get("/v1/jobs").doc()["jobs"].empty());
    EXPECT_EQ(agad->get("/v1/version").doc()["files"]["mode"], "refuse");
}

TEST_F(Security, DataDirServesRelativeNamesOnly) {
    const std::string data = dir.file("data");
    std::filesystem::create_directories(data);
    std::ofstream(data + "/table.csv") << "alpha_deg,cl,cd\n0,0.1,1.0\n20,0.5,1.3\n";
    std::ofstream(dir.file("outside.csv")) << "alpha_deg,cl,cd\n0,0.1,1.0\n20,0.5,1.3\n";
    std::filesystem::create_symlink(dir.file("outside.csv"), data + "/out.csv");
    ASSERT_EQ(::mkfifo((data + "/fifo.csv").c_str(), 0600), 0);
    start({"--workers", "1", "--data-dir", data});
    EXPECT_EQ(agad->get("/v1/version").doc()["files"]["mode"], "data_dir");
    json j = simulate_job();
    j["spec"]["vehicle"]["aerodynamics"] = {{"model", "table"}, {"file", "table.csv"}};
    const std::string id = agad->submit(j);
    const json done = agad->wait_finished(id);
    EXPECT_EQ(done["status"], "succeeded") << done.dump();
    // The stored spec holds the table, not the name alone.
    const json result = agad->get("/v1/jobs/" + id + "/result").doc();
    EXPECT_EQ(result["spec"]["vehicle"]["aerodynamics"]["source_file"], "table.csv");
    EXPECT_TRUE(result["spec"]["vehicle"]["aerodynamics"].contains("cl"));
    // Outside the folder: an existing and a missing path answer alike.
    std::string same;
    for (const std::string& name :
         {dir.file("outside.csv"), std::string("../outside.csv"), std::string("out.csv"),
          std::string("fifo.csv"), std::string("missing.csv"), std::string("../missing.csv"),
          std::string("/etc/passwd")}) {
        SCOPED_TRACE(name);
        j["spec"]["vehicle"]["aerodynamics"]["file"] = name;
        const auto [r, seconds] = timed_post(j.dump());
        EXPECT_EQ(r.status, 400) << r.body;
        EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.vehicle.aerodynamics.file");
        EXPECT_LT(seconds, 2.0);
        const std::string m = r.doc()["error"].value("message", "");
        if (name.find("..") == std::string::npos && name.front() != '/') {
            if (same.empty()) same = m;
            EXPECT_EQ(m, same);
        }
    }
}

TEST_F(Security, InlineContentReplacesFiles) {
    // What a remote client does instead: the table inline in the JSON.
    start();
    json j = simulate_job();
    j["spec"]["atmosphere"] = json::parse(R"({"model": "tabulated", "altitude_m": [0, 200000, 400000],
        "density_kg_m3": [0.02, 3e-10, 1e-17], "temperature_k": [210, 210, 210]})");
    const std::string id = agad->submit(j);
    EXPECT_EQ(agad->wait_finished(id)["status"], "succeeded");
}

TEST(JsonGuards, NestingDepthIgnoresStringsAndStopsEarly) {
    EXPECT_EQ(aga::server::json_nesting_depth(R"({"a": [1, {"b": "[[[{{{"}]})", 100), 3u);
    EXPECT_EQ(aga::server::json_nesting_depth(R"(["\"[[[", [[]]])", 100), 3u);
    EXPECT_EQ(aga::server::json_nesting_depth("", 10), 0u);
    EXPECT_EQ(aga::server::json_nesting_depth(std::string(1000000, '['), 64), 65u);
}

TEST(JsonGuards, FindNonFiniteIsIterativeAndNamesThePath) {
    // 200,000 levels: the recursive version building path strings crashed at 40,000.
    json deep = json::array();
    for (int i = 0; i < 200000; ++i) deep = json::array({std::move(deep)});
    EXPECT_FALSE(aga::server::find_non_finite(deep));
    json j = {{"spec", {{"a", {1, 2, {{"b", std::numeric_limits<double>::infinity()}}}}}}};
    EXPECT_EQ(aga::server::find_non_finite(j), "spec.a[2].b");
    EXPECT_EQ(aga::server::find_non_finite(json(std::nan(""))), "");
    EXPECT_EQ(aga::server::find_non_finite(json::array({1, json::array(), json::object(), NAN})), "[3]");
}

TEST_F(Security, DeeplyNestedBodiesAreRefusedQuickly) {
    // Parsed, '[' * 50000 + ']' * 50000 would crash the daemon and 30,000 levels would take about
    // 1.7 GB: the depth is checked on the text before parsing (docs/service.md, "Nesting depth").
    start({"--workers", "1", "--max-body-bytes", "8000000"});
    for (const std::size_t n : {65ul, 1000ul, 50000ul, 1000000ul}) {
        for (const bool objects : {false, true}) {
            SCOPED_TRACE(std::to_string(n) + (objects ? " objects" : " arrays"));
            std::string body;
            if (objects) {
                for (std::size_t i = 0; i < n; ++i) body += "{\"a\":";
                body += "1" + std::string(n, '}');
            } else {
                body = std::string(n, '[') + std::string(n, ']');
            }
            const auto [r, seconds] = timed_post(body);
            EXPECT_EQ(r.status, 400) << r.body.substr(0, 200);
            EXPECT_EQ(r.doc()["error"].value("code", ""), "malformed_json");
            EXPECT_LT(seconds, 5.0);
        }
    }
    // 64 levels are still parsed (and refused for what they are, not for their depth).
    std::string ok = "{\"type\": \"sleep\", \"spec\": {\"seconds\": 0, \"x\": " + std::string(61, '[') +
                     std::string(61, ']') + "}}";
    const Reply r = agad->post("/v1/jobs", ok);
    EXPECT_EQ(r.status, 400);
    EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.x");
    EXPECT_LT(agad->rss_bytes(), 500L << 20);
    EXPECT_EQ(agad->get("/v1/health").status, 200);
}

TEST_F(Security, MeaninglessNumbersAreRefusedNamingTheRange) {
    // Each of these is a number of the right type that would spin a worker for ever (or fail as
    // internal_error "below the surface"): validation refuses it naming the range
    // (docs/service.md, "Runs that never end").
    start();
    const std::vector<std::pair<std::string, json>> cases = {
        {"spec.initial_state.velocity_mps", 1e-300},   {"spec.vehicle.mass_kg", 5e-324},
        {"spec.vehicle.reference_area_m2", 1e308},     {"spec.initial_state.altitude_m", 5e-324},
        {"spec.integrator.guidance_interval_s", 1e-9}, {"spec.vehicle.mass_kg", 1e300},
        {"spec.initial_state.velocity_mps", 1e300}};
    for (const auto& [field, value] : cases) {
        SCOPED_TRACE(field);
        json j = simulate_job();
        json::json_pointer ptr("/spec");
        std::string rest = field.substr(5);
        for (std::size_t p = 0; p != std::string::npos;) {
            const std::size_t dot = rest.find('.', p);
            ptr /= rest.substr(p, dot == std::string::npos ? std::string::npos : dot - p);
            p = dot == std::string::npos ? dot : dot + 1;
        }
        j[ptr] = value;
        const Reply r = agad->post("/v1/jobs", j.dump());
        EXPECT_EQ(r.status, 400) << r.body;
        EXPECT_EQ(r.doc()["error"].value("field", ""), field) << r.body;
        EXPECT_NE(r.doc()["error"].value("message", "").find("allowed"), std::string::npos) << r.body;
    }
}

TEST_F(Security, CancelStopsARunningPassWithinASecond) {
    // A pass that never meets the atmosphere (a bound orbit far above it) runs until its step
    // guard; DELETE must stop it at once rather than at the end.
    start();
    json j = simulate_job();
    j["spec"]["initial_state"]["altitude_m"] = 5e6;
    j["spec"]["initial_state"]["velocity_mps"] = 2000;
    j["spec"]["initial_state"]["flight_path_angle_deg"] = 0;
    j["spec"]["integrator"] = {
        {"max_time_s", 1e8}, {"output_interval_s", 1e4}, {"guidance_interval_s", 1e-3}};
    const std::string id = agad->submit(j);
    agad->wait_for(id, [](const json& d) { return d["status"] == "running"; });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(agad->del("/v1/jobs/" + id).status, 200);
    // The worker is free again once the runner has stopped: a sleep job then starts at once.
    const std::string next = agad->submit({{"type", "sleep"}, {"spec", {{"seconds", 0}}}});
    EXPECT_EQ(agad->wait_finished(next, 10)["status"], "succeeded");
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 3.0);
}

TEST_F(Security, MaxJobSecondsFailsALongRun) {
    start({"--workers", "1", "--max-job-seconds", "0.5"});
    EXPECT_EQ(agad->get("/v1/version").doc()["limits"]["max_job_seconds"], 0.5);
    const std::string id = agad->submit({{"type", "sleep"}, {"spec", {{"seconds", 60}}}});
    const json done = agad->wait_finished(id, 20);
    EXPECT_EQ(done["status"], "failed") << done.dump();
    EXPECT_EQ(done["error"]["code"], "time_limit") << done.dump();
}

TEST(StepGuard, ARunStopsAtItsStepLimit) {
    // The simulator's own guard: a run that would take more steps stops with `step_limit`, in
    // both step modes (a long coast above the atmosphere takes a few hundred free steps, and
    // thousands on the guidance instants, over 1e6 s).
    json spec = simulate_job()["spec"];
    spec["initial_state"]["altitude_m"] = 5e6;
    spec["initial_state"]["flight_path_angle_deg"] = 0;
    spec["integrator"] = {{"max_time_s", 1e6}, {"output_interval_s", 100}};
    for (const auto& [mode, limit] :
         {std::pair{aga::StepMode::free, 100L}, std::pair{aga::StepMode::guidance_instants, 1000L}}) {
        aga::api::SimulateSpec s = aga::api::read_simulate_spec(spec, {});
        s.settings.integrator.max_steps = limit;
        s.settings.integrator.steps = mode;
        s.settings.record_trajectory = false;
        const aga::PassModels models = aga::api::build_pass_models(s);
        auto c = aga::api::make_controller(s.control, s.settings, models);
        const aga::SimulationResult r = aga::simulate(s.settings, models, *c);
        EXPECT_EQ(r.summary.exit_reason, aga::ExitReason::step_limit) << static_cast<int>(mode);
        EXPECT_EQ(r.summary.steps, limit) << static_cast<int>(mode);
        EXPECT_EQ(aga::exit_reason_name(r.summary.exit_reason), "step_limit");
    }
}

TEST_F(Security, HugeCountsAreRefusedNamingTheLimit) {
    // A small request must not ask for huge work or a huge result: a million montecarlo samples
    // would take 6 GB, 1000^3 aerodb points a 100 MB result; every count has a limit
    // (docs/service.md, "Work per job").
    start({"--workers", "1", "--max-samples", "500"});
    const json limits = agad->get("/v1/version").doc()["job_limits"];
    EXPECT_EQ(limits["max_samples"], 500);
    EXPECT_TRUE(limits.contains("max_sweep_cases"));
    json mc = simulate_job();
    mc["type"] = "montecarlo";
    mc["spec"]["samples"] = 1000;
    Reply r = agad->post("/v1/jobs", mc.dump());
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.samples") << r.body;
    EXPECT_NE(r.doc()["error"].value("message", "").find("--max-samples"), std::string::npos) << r.body;
    json grid = json::array();
    for (int i = 0; i < 1000; ++i) grid.push_back(1.0 + i);
    json alpha = json::array();
    for (int i = 0; i < 1000; ++i) alpha.push_back(-45.0 + 0.09 * i);
    json db = {{"type", "aerodb"},
               {"spec",
                {{"geometry", waverider_geometry()},
                 {"grids", {{"alpha_deg", alpha}, {"mach", grid}, {"speed_ratio", grid}}}}}};
    r = agad->post("/v1/jobs", db.dump());
    EXPECT_EQ(r.status, 400) << r.body.substr(0, 300);
    EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.grids") << r.body.substr(0, 300);
    // The drag-tracking tuner of a montecarlo: population x generations x cases passes.
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_tuned.json");
    json tuned = json::parse(in);
    tuned["spec"]["tune"]["population"] = 1000;
    tuned["spec"]["tune"]["generations"] = 100000;
    r = agad->post("/v1/jobs", tuned.dump());
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.tune.generations") << r.body;
    EXPECT_NE(r.doc()["error"].value("message", "").find("--max-evaluations"), std::string::npos) << r.body;
    // An optimisation of population 100,000 x 1e6 generations x 64 islands (6.4e12 passes):
    // Each count is within its own range; their product is refused, on the islands however they
    // are given: `islands`, or a `seeds` list (the example's 4 seeds were let through, 202).
    std::ifstream oin(std::string(AGA_SOURCE_DIR) + "/examples/optimize_mars_9kms.json");
    json opt = json::parse(oin);
    opt["spec"]["population"] = 100000;
    opt["spec"]["generations"] = 1000000;
    ASSERT_TRUE(opt["spec"].contains("seeds"));
    r = agad->post("/v1/jobs", opt.dump());
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.seeds") << r.body;
    EXPECT_NE(r.doc()["error"].value("message", "").find("--max-evaluations"), std::string::npos) << r.body;
    opt["spec"].erase("seeds");
    opt["spec"]["islands"] = 64;
    r = agad->post("/v1/jobs", opt.dump());
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_EQ(r.doc()["error"].value("field", ""), "spec.islands") << r.body;
    EXPECT_NE(r.doc()["error"].value("message", "").find("--max-evaluations"), std::string::npos) << r.body;
    EXPECT_TRUE(agad->get("/v1/jobs").doc()["jobs"].empty());
}

namespace {

// A raw TCP connection to the daemon, for clients that do not speak HTTP properly.
struct RawSocket {
    int fd = -1;
    explicit RawSocket(int port) {
        fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<uint16_t>(port));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
            ::close(fd);
            fd = -1;
        }
    }
    ~RawSocket() {
        if (fd >= 0) ::close(fd);
    }
    bool send_text(const std::string& s) const {
        return ::send(fd, s.data(), s.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(s.size());
    }
    // What arrives within `seconds` (until the peer closes or the time is up).
    std::string receive(double seconds) const {
        std::string out;
        const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
        while (std::chrono::steady_clock::now() < until) {
            pollfd p{fd, POLLIN, 0};
            if (::poll(&p, 1, 50) <= 0) continue;
            char buf[4096];
            const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
            if (n <= 0) break;
            out.append(buf, static_cast<std::size_t>(n));
            if (out.find("\r\n\r\n") != std::string::npos && out.find('}') != std::string::npos) break;
        }
        return out;
    }
};

double since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

TEST_F(Security, SlowHeaderClientsDoNotBlockHealth) {
    // A connection sending one header line every 20 s would hold an HTTP thread for ever, so 8 of
    // them would take /v1/health down; connections wait for their headers in the poller instead
    // (docs/reliability.md, "HTTP: slow clients and oversized bodies"), so with 32 of them (four
    // times the threads) health answers at once.
    start({"--workers", "1", "--http-threads", "8", "--header-timeout-s", "30"});
    std::vector<std::unique_ptr<RawSocket>> slow;
    for (int i = 0; i < 32; ++i) {
        slow.push_back(std::make_unique<RawSocket>(agad->port()));
        ASSERT_GE(slow.back()->fd, 0);
        ASSERT_TRUE(slow.back()->send_text("GET /v1/health HTTP/1.1\r\nHost: x\r\n"));
    }
    for (int round = 0; round < 10; ++round) {
        for (auto& s : slow) s->send_text("X-Slow: " + std::to_string(round) + "\r\n");
        const auto t0 = std::chrono::steady_clock::now();
        EXPECT_EQ(agad->get("/v1/health").status, 200);
        EXPECT_LT(since(t0), 3.0);  // a bound against blocking (minutes), not a speed figure
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    // The slow ones are still served once their headers end.
    slow.front()->send_text("\r\n");
    EXPECT_NE(slow.front()->receive(5).find("200 OK"), std::string::npos);
}

TEST_F(Security, HeadersThatNeverEndGet408) {
    start({"--workers", "1", "--header-timeout-s", "1"});
    RawSocket s(agad->port());
    ASSERT_TRUE(s.send_text("GET /v1/health HTTP/1.1\r\nHost: x\r\n"));
    const auto t0 = std::chrono::steady_clock::now();
    const std::string reply = s.receive(10);
    EXPECT_NE(reply.find("408"), std::string::npos) << reply;
    EXPECT_NE(reply.find("request_timeout"), std::string::npos) << reply;
    EXPECT_LT(since(t0), 5.0);
    EXPECT_EQ(agad->get("/v1/health").status, 200);
}

TEST_F(Security, OversizedContentLengthGets413BeforeTheBody) {
    // An oversized Content-Length is answered 413 at once, not after a read timeout spent waiting
    // for a body that is never sent.
    start();
    RawSocket s(agad->port());
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(
        s.send_text("POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: "
                    "100000000\r\n\r\n"));
    const std::string reply = s.receive(10);
    EXPECT_NE(reply.find("413"), std::string::npos) << reply;
    EXPECT_NE(reply.find("--max-body-bytes"), std::string::npos) << reply;
    EXPECT_LT(since(t0), 1.0);  // generous: the answer needs no waiting at all
    // A body that stops half-way is given up after --body-timeout-s, not held for ever.
    agad.reset();
    start({"--workers", "1", "--body-timeout-s", "1"});
    RawSocket half(agad->port());
    ASSERT_TRUE(
        half.send_text("POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: "
                       "application/json\r\nContent-Length: 1000\r\n\r\n{\"type\""));
    const auto t1 = std::chrono::steady_clock::now();
    (void)half.receive(10);
    EXPECT_LT(since(t1), 5.0);
    EXPECT_EQ(agad->get("/v1/health").status, 200);
}

TEST_F(Security, KeepAliveAndPipelinedRequestsStillWork) {
    start();
    RawSocket s(agad->port());
    ASSERT_TRUE(
        s.send_text("GET /v1/health HTTP/1.1\r\nHost: x\r\n\r\nGET /v1/version HTTP/1.1\r\nHost: x\r\n\r\n"));
    std::string all;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < until &&
           (all.find("auth_required") == std::string::npos || all.find("job_limits") == std::string::npos))
        all += s.receive(0.5);
    EXPECT_NE(all.find("auth_required"), std::string::npos) << all;
    EXPECT_NE(all.find("job_limits"), std::string::npos) << all;
    // One keep-alive client for many requests.
    httplib::Client c("127.0.0.1", agad->port());
    c.set_keep_alive(true);
    for (int i = 0; i < 50; ++i) {
        auto r = c.Get("/v1/health");
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 200);
    }
}

namespace {

// Everything the daemon sends until it closes the connection (or `seconds` pass); `closed` says
// whether it closed.
std::string receive_until_closed(const RawSocket& s, double seconds, bool& closed) {
    std::string out;
    closed = false;
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
        pollfd p{s.fd, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        char buf[4096];
        const ssize_t n = ::recv(s.fd, buf, sizeof buf, 0);
        if (n <= 0) {
            closed = true;
            break;
        }
        out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
}

std::size_t count_of(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

std::string chunked(const std::string& body) {
    char size[32];
    std::snprintf(size, sizeof size, "%zx\r\n", body.size());
    return size + body + "\r\n0\r\n\r\n";
}

const std::string k_chunked_head =
    "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding: "
    "chunked\r\n\r\n";

}  // namespace

TEST_F(Security, ChunkedBodiesWithinTheLimitAreAccepted) {
    start();
    RawSocket s(agad->port());
    ASSERT_TRUE(s.send_text(k_chunked_head + chunked(simulate_job().dump()) +
                            "GET /v1/health HTTP/1.1\r\nHost: x\r\n\r\n"));
    bool closed = false;
    std::string all;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < until && all.find("auth_required") == std::string::npos)
        all += receive_until_closed(s, 0.2, closed);
    EXPECT_EQ(all.rfind("HTTP/1.1 202", 0), 0u) << all;  // the job, then health on the same connection
    EXPECT_NE(all.find("auth_required"), std::string::npos) << all;
    // Several chunks, an extension, a last chunk with leading zeros and a trailer: the job decoded.
    const std::string job = simulate_job().dump();
    char sizes[64];
    std::snprintf(sizes, sizeof sizes, "5;ext=1\r\n%s\r\n%zX\r\n", job.substr(0, 5).c_str(), job.size() - 5);
    RawSocket t(agad->port());
    ASSERT_TRUE(t.send_text(k_chunked_head + sizes + job.substr(5) + "\r\n000\r\nX-Trailer: 1\r\n\r\n"));
    EXPECT_EQ(t.receive(5).rfind("HTTP/1.1 202", 0), 0u);
    // Expect: 100-continue gets its interim answer before the body is sent.
    RawSocket u(agad->port());
    ASSERT_TRUE(
        u.send_text("POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nExpect: "
                    "100-continue\r\nContent-Length: " +
                    std::to_string(job.size()) + "\r\n\r\n"));
    EXPECT_EQ(u.receive(1).rfind("HTTP/1.1 100 Continue\r\n\r\n", 0), 0u);
    ASSERT_TRUE(u.send_text(job));
    EXPECT_EQ(u.receive(5).rfind("HTTP/1.1 202", 0), 0u);
}

TEST_F(Security, ChunkedBodiesCountAgainstTheLimitBeforeTheyAreBuffered) {
    // Four clients each stream a 40 MB chunked array: each is refused with 413 once 1 MB (the
    // limit) has been decoded, before 2 MB of it was sent, and the daemon neither grows nor falls.
    start();
    const long rss_before = agad->rss_bytes();
    std::vector<std::size_t> sent(4, 0);
    std::vector<std::string> replies(4);
    std::vector<std::thread> clients;
    for (std::size_t i = 0; i < sent.size(); ++i)
        clients.emplace_back([&, i] {
            RawSocket s(agad->port());
            const int small = 64 * 1024;  // little in the socket buffers: `sent` is close to what agad read
            ::setsockopt(s.fd, SOL_SOCKET, SO_SNDBUF, &small, sizeof small);
            if (!s.send_text(k_chunked_head)) return;
            std::string piece = "[";
            while (piece.size() < 64000) piece += "1,";
            char size[32];
            std::snprintf(size, sizeof size, "%zx\r\n", piece.size());
            const std::string chunk = size + piece + "\r\n";
            while (sent[i] < 40'000'000) {
                pollfd p{s.fd, POLLIN, 0};
                if (::poll(&p, 1, 5) > 0) break;  // the answer came
                if (!s.send_text(chunk)) break;
                sent[i] += piece.size();
            }
            replies[i] = s.receive(5);
        });
    for (auto& c : clients) c.join();
    for (std::size_t i = 0; i < sent.size(); ++i) {
        EXPECT_EQ(replies[i].rfind("HTTP/1.1 413", 0), 0u) << replies[i];
        EXPECT_NE(replies[i].find("--max-body-bytes"), std::string::npos) << replies[i];
        EXPECT_LT(sent[i], 2'000'000u);
    }
    EXPECT_EQ(agad->get("/v1/health").status, 200);
    EXPECT_LT(agad->rss_bytes() - rss_before, 50L << 20);
    EXPECT_TRUE(agad->get("/v1/jobs").doc()["jobs"].empty());

    // A chunk that declares more than the limit is refused at its size line, nothing else sent.
    RawSocket s(agad->port());
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(s.send_text(k_chunked_head + "10000000\r\n"));
    bool closed = false;
    const std::string reply = receive_until_closed(s, 5, closed);
    EXPECT_EQ(reply.rfind("HTTP/1.1 413", 0), 0u) << reply;
    EXPECT_TRUE(closed);
    EXPECT_LT(since(t0), 1.0);
    // So is one whose size does not fit in 64 bits.
    RawSocket t(agad->port());
    ASSERT_TRUE(t.send_text(k_chunked_head + "1000000000000000000000001\r\n"));
    EXPECT_EQ(receive_until_closed(t, 5, closed).rfind("HTTP/1.1 413", 0), 0u);
}

TEST_F(Security, AmbiguousFramingGetsOne400AndTheConnectionCloses) {
    // RFC 9112 sections 6.1 and 6.3: a request whose body length a proxy could read otherwise is
    // refused and the connection closed, so nothing after it (here a smuggled DELETE of a job, or
    // a health request) is ever run as a request.
    start();
    const std::string id = agad->submit(simulate_job());
    const std::string smuggled = "DELETE /v1/jobs/" + id + " HTTP/1.1\r\nHost: x\r\n\r\n";
    const std::string post = "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n";
    const std::string job = simulate_job().dump();
    const std::string len = "Content-Length: " + std::to_string(job.size()) + "\r\n";
    struct Case {
        const char* what;
        std::string request;
        int status;
    };
    const std::vector<Case> cases = {
        {"Content-Length with Transfer-Encoding",
         post + "Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n" + smuggled, 400},
        {"Transfer-Encoding with Content-Length",
         post + "Transfer-Encoding: chunked\r\n" + len + "\r\n" + chunked(job) + smuggled, 400},
        {"two different Content-Length", post + len + "Content-Length: 3\r\n\r\n" + job + smuggled, 400},
        {"the same Content-Length twice", post + len + len + "\r\n" + job + smuggled, 400},
        {"a Content-Length list", post + "Content-Length: 2, 2\r\n\r\n{}" + smuggled, 400},
        {"a signed Content-Length", post + "Content-Length: +2\r\n\r\n{}" + smuggled, 400},
        {"chunked not last",
         post + "Transfer-Encoding: chunked, identity\r\n" + "\r\n" + chunked(job) + smuggled, 400},
        {"two Transfer-Encoding fields",
         post + "Transfer-Encoding: chunked\r\nTransfer-Encoding: identity\r\n\r\n" + chunked(job) + smuggled,
         400},
        {"a coding before chunked",
         post + "Transfer-Encoding: gzip, chunked\r\n\r\n" + chunked(job) + smuggled, 501},
        {"a chunk size that is not hexadecimal", k_chunked_head + "zz\r\n" + smuggled, 400},
        {"a negative chunk size", k_chunked_head + "-1\r\n" + smuggled, 400},
        {"chunk data longer than its size", k_chunked_head + "2\r\n{}}\r\n0\r\n\r\n" + smuggled, 400},
        {"a chunk size line with a bare LF", k_chunked_head + "2\n{}\r\n0\r\n\r\n" + smuggled, 400},
        {"obsolete line folding", post + len + "X-Folded: a\r\n b\r\n\r\n" + job + smuggled, 400},
        {"white space before the colon", post + "Content-Length : 2\r\n\r\n{}" + smuggled, 400},
        {"a bare CR in a field", post + "X-A: a\rb\r\n" + len + "\r\n" + job + smuggled, 400},
    };
    for (const Case& c : cases) {
        RawSocket s(agad->port());
        ASSERT_TRUE(s.send_text(c.request)) << c.what;
        bool closed = false;
        const std::string reply = receive_until_closed(s, 5, closed);
        EXPECT_EQ(reply.rfind("HTTP/1.1 " + std::to_string(c.status), 0), 0u) << c.what << ": " << reply;
        EXPECT_EQ(count_of(reply, "HTTP/1.1 "), 1u) << c.what << ": " << reply;
        EXPECT_TRUE(closed) << c.what;
        // With the headers of every response.
        EXPECT_NE(reply.find("\r\nX-Content-Type-Options: nosniff\r\n"), std::string::npos) << reply;
        EXPECT_NE(reply.find("\r\nX-Frame-Options: DENY\r\n"), std::string::npos) << reply;
        EXPECT_NE(reply.find("frame-ancestors 'none'"), std::string::npos) << reply;
    }
    // No smuggled DELETE ran, and none of the refused jobs was queued.
    const Reply jobs = agad->get("/v1/jobs");
    ASSERT_EQ(jobs.doc()["jobs"].size(), 1u) << jobs.body;
    EXPECT_EQ(agad->get("/v1/jobs/" + id).status, 200);
}

TEST_F(Security, SlowBodyClientsDoNotBlockHealth) {
    // Connections that send their headers and then a body one byte at a time wait in the poller
    // like slow headers do, so neither 8 (the HTTP threads) nor 64 of them hold up /v1/health,
    // and each is answered 408 once --body-timeout-s has passed.
    start({"--workers", "1", "--http-threads", "8", "--body-timeout-s", "4"});
    for (const int clients : {8, 64}) {
        std::vector<std::unique_ptr<RawSocket>> slow;
        for (int i = 0; i < clients; ++i) {
            slow.push_back(std::make_unique<RawSocket>(agad->port()));
            ASSERT_GE(slow.back()->fd, 0);
            ASSERT_TRUE(slow.back()->send_text(
                "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                "Content-Length: 1000\r\n\r\n{"));
        }
        httplib::Client health("127.0.0.1", agad->port());
        health.set_keep_alive(true);
        std::vector<double> seconds;
        for (int round = 0; round < 10; ++round) {
            for (auto& s : slow) s->send_text(" ");
            const auto t0 = std::chrono::steady_clock::now();
            const auto r = health.Get("/v1/health");
            seconds.push_back(since(t0));
            ASSERT_TRUE(r) << clients;
            EXPECT_EQ(r->status, 200);
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        std::sort(seconds.begin(), seconds.end());
        // The median, so one scheduling hiccup of this shared machine does not decide; the
        // slowest, against any blocking (the threads were held for the whole body timeout).
        EXPECT_LT(seconds[seconds.size() / 2], 0.1) << clients << " slow clients";
        EXPECT_LT(seconds.back(), 1.0) << clients << " slow clients";
        for (auto& s : slow) {
            bool closed = false;
            const std::string reply = receive_until_closed(*s, 10, closed);
            EXPECT_EQ(reply.rfind("HTTP/1.1 408", 0), 0u) << reply;
            EXPECT_NE(reply.find("--body-timeout-s"), std::string::npos) << reply;
            EXPECT_TRUE(closed);
        }
    }
    EXPECT_TRUE(agad->get("/v1/jobs").doc()["jobs"].empty());
}

TEST_F(Security, WaveriderModelsAreBuiltInTheWorkerNotTheHandler) {
    // A 1000 x 348 waverider mesh built during validation would hold the HTTP thread and delay the
    // 202 (56 s with every table filled up front): the 202 comes at once, the model is built by
    // the worker, and the daemon keeps answering meanwhile.
    start({"--workers", "1"});
    json big = simulate_job();
    big["spec"]["vehicle"] = {{"mass_kg", 800.0},
                              {"aerodynamics",
                               {{"model", "waverider"},
                                {"geometry", waverider_geometry()},
                                {"mesh", {{"streamwise_stations", 1000}, {"spanwise_intervals", 348}}}}}};
    auto [r, seconds] = timed_post(big.dump());
    EXPECT_EQ(r.status, 202) << r.body;
    EXPECT_LT(seconds, 1.0);  // a bound, not a speed figure
    const std::string id = r.doc().value("id", "");
    agad->wait_for(id, [](const json& d) { return d["status"] == "running"; });
    EXPECT_EQ(agad->get("/v1/health").status, 200);
    EXPECT_EQ(agad->del("/v1/jobs/" + id).status, 200);
    EXPECT_EQ(agad->wait_finished(id, 30)["status"], "cancelled");

    // The job validated without its model (stored without its max-L/D angle, which the worker
    // resolves) flies the same whether the worker builds the model or finds it cached, and a retry
    // of its POST is recognised whatever the cache holds (the HTTP thread never uses it).
    json small = simulate_job();
    small["spec"]["vehicle"] = small_waverider_vehicle(8);
    small["spec"]["control"] = {{"type", "constant"}, {"bank_deg", 0.0}, {"angle_of_attack_deg", "max_ld"}};
    const httplib::Headers key = {{"Idempotency-Key", "waverider-retry"}};
    const std::string first = agad->submit(small, key);
    EXPECT_EQ(agad->wait_finished(first, 120)["status"], "succeeded");
    // A retry of that POST, now that this agad has the model cached, is still the same request.
    const Reply retry = agad->post_json("/v1/jobs", small, key);
    EXPECT_EQ(retry.status, 202) << retry.body;
    EXPECT_EQ(retry.doc().value("id", ""), first);
    EXPECT_EQ(retry.header("Idempotent-Replayed"), "true");
    const std::string second = agad->submit(small);  // no key: a new job
    EXPECT_EQ(agad->wait_finished(second, 120)["status"], "succeeded");
    const json a = agad->get("/v1/jobs/" + first + "/result").doc();
    const json b = agad->get("/v1/jobs/" + second + "/result").doc();
    ASSERT_TRUE(a.contains("summary")) << a.dump().substr(0, 300);
    EXPECT_EQ(a["summary"], b["summary"]);
    // The first ran with the cache empty, the second with the model the first built.
    EXPECT_GT(a["summary"].size(), 3u);
}

TEST_F(Security, FanOutJobsFlyingAWaveriderAreExpandedWithoutBuildingIt) {
    // The same for the types that fan out into tasks (sweep, Monte Carlo chunks, optimize and
    // patch islands): their tasks are made at submission, in the HTTP thread, where a validation
    // that built the model would cost this sweep 0.85 s of CPU and 152 MB with the tables filled
    // on demand (56 s with every table filled up front). The tasks come from a validation that
    // builds nothing (tests/api/test_deferred_builds.cpp: they are the tasks made with the model).
    start({"--workers", "1"});
    // The one worker is kept busy, so that only the HTTP thread can have built the model: its
    // 1000 x 348 mesh alone is over 70 MB, held by the process-wide cache once built.
    const std::string busy = agad->submit({{"type", "sleep"}, {"spec", {{"seconds", 600}}}});
    agad->wait_for(busy, [](const json& d) { return d["status"] == "running"; });
    const long rss_before = agad->rss_bytes();
    json base = simulate_job();
    base["spec"]["vehicle"] = {{"mass_kg", 800.0},
                               {"aerodynamics",
                                {{"model", "waverider"},
                                 {"geometry", waverider_geometry()},
                                 {"mesh", {{"streamwise_stations", 1000}, {"spanwise_intervals", 348}}}}}};
    const json axes =
        json::array({{{"path", "initial_state.flight_path_angle_deg"}, {"values", {-10.0, -11.0}}}});
    const json big_sweep = {{"type", "sweep"},
                            {"spec", {{"base", base}, {"axes", axes}, {"outputs", {"summary.max_g_load"}}}}};
    auto [r, seconds] = timed_post(big_sweep.dump());
    EXPECT_EQ(r.status, 202) << r.body;
    EXPECT_LT(seconds, 1.0);  // a bound, not a speed figure
    EXPECT_LT(agad->rss_bytes() - rss_before, 30L << 20);
    const std::string id = r.doc().value("id", "");
    EXPECT_EQ(agad->get("/v1/jobs/" + id + "/cases").doc()["cases"].size(), 2u);
    EXPECT_EQ(agad->get("/v1/health").status, 200);
    EXPECT_EQ(agad->del("/v1/jobs/" + id).status, 200);
    EXPECT_EQ(agad->wait_finished(id, 30)["status"], "cancelled");
    EXPECT_EQ(agad->del("/v1/jobs/" + busy).status, 200);
    EXPECT_EQ(agad->wait_finished(busy, 30)["status"], "cancelled");

    // A small waverider at its maximum L/D (the angle only the built model knows, and which the
    // base's control takes by default): the sweep whose cases ran with the cache empty tabulates
    // what the same sweep run with the model cached does, and echoes the same spec.
    json small = simulate_job();
    small["spec"]["vehicle"] = small_waverider_vehicle(7);
    small["spec"]["control"].erase("angle_of_attack_deg");
    const json sweep = {{"type", "sweep"},
                        {"spec",
                         {{"base", small},
                          {"axes", axes},
                          {"outputs", {"summary.max_g_load", "summary.atmospheric_bending_deg"}}}}};
    const std::string first = agad->submit(sweep);
    EXPECT_EQ(agad->wait_finished(first, 120)["status"], "succeeded");
    const std::string second = agad->submit(sweep);
    EXPECT_EQ(agad->wait_finished(second, 120)["status"], "succeeded");
    const json a = agad->get("/v1/jobs/" + first + "/result").doc();
    const json b = agad->get("/v1/jobs/" + second + "/result").doc();
    ASSERT_TRUE(a.contains("table")) << a.dump().substr(0, 300);
    EXPECT_EQ(a["summary"]["succeeded"], 2);
    EXPECT_EQ(a["table"], b["table"]);
    EXPECT_EQ(a["spec"], b["spec"]);
}

TEST_F(Security, SigtermWithAStuckRunnerEndsWithinTheGraceAndChargesTheAttempt) {
    // A runner spinning inside the physics must not make SIGTERM wait past the grace, and its job
    // must be charged the attempt, or it would be re-queued and stick again after every restart
    // (docs/reliability.md, "Signals").
    const std::vector<std::string> args = {"--workers",      "1", "--shutdown-grace-s", "1",
                                           "--max-attempts", "2"};
    start(args);
    const std::string id = agad->submit({{"type", "sleep"}, {"spec", {{"seconds", 600}, {"stuck", true}}}});
    for (int run = 1; run <= 2; ++run) {
        SCOPED_TRACE("run " + std::to_string(run));
        const json d = agad->wait_for(id, [](const json& j) { return j["status"] == "running"; });
        EXPECT_EQ(d["attempts"], run);
        const auto t0 = std::chrono::steady_clock::now();
        agad->terminate();
        EXPECT_EQ(agad->wait_exit(), 0);
        EXPECT_LT(since(t0), 1.0 + 1.0);  // the grace plus a second
        EXPECT_NE(agad->log().find("job.abandoned"), std::string::npos);
        agad->start();
    }
    // Both runs counted: the poison job is failed, not queued for a third time.
    const json done = agad->wait_finished(id, 10);
    EXPECT_EQ(done["status"], "failed") << done.dump();
    EXPECT_EQ(done["attempts"], 2) << done.dump();
    // The daemon is healthy and runs the next job.
    const std::string next = agad->submit({{"type", "sleep"}, {"spec", {{"seconds", 0}}}});
    EXPECT_EQ(agad->wait_finished(next, 10)["status"], "succeeded");
}

TEST_F(Security, SighupIsIgnoredAndChargesNothing) {
    // SIGHUP (e.g. from a closed terminal) must neither kill the daemon nor charge the running job an
    // attempt (docs/reliability.md, "Signals").
    start();
    const std::string id = agad->submit({{"type", "sleep"}, {"spec", {{"seconds", 1.5}}}});
    agad->wait_for(id, [](const json& j) { return j["status"] == "running"; });
    for (int i = 0; i < 3; ++i) {
        ASSERT_EQ(::kill(agad->pid(), SIGHUP), 0);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_EQ(agad->get("/v1/health").status, 200);
    const json done = agad->wait_finished(id, 20);
    EXPECT_EQ(done["status"], "succeeded") << done.dump();
    EXPECT_EQ(done["attempts"], 1) << done.dump();
    EXPECT_EQ(agad->log_events("signal.ignored").size(), 3u);
}

namespace {
// The value of `aga_http_refused_total{reason="REASON"}` in a /metrics page, -1 when absent.
long long refused_metric(const std::string& page, const std::string& reason) {
    const std::string key = "aga_http_refused_total{reason=\"" + reason + "\"} ";
    const std::size_t at = page.find(key);
    return at == std::string::npos ? -1 : std::atoll(page.c_str() + at + key.size());
}
}  // namespace

TEST_F(Security, PollerRefusalsAreCountedAndLoggedOncePerReasonPerInterval) {
    // What the poller refuses never reaches a handler, so without its own counts an operator
    // would see neither a slow-client attack nor a misbehaving proxy (docs/reliability.md,
    // "Refusals in the log and the metrics"). Every refusal is counted in GET /metrics at once;
    // the log has one http.refused line per reason per 10 s at most, the first at once, and the
    // counts in between at the end of the interval or at shutdown.
    start({"--workers", "1", "--header-timeout-s", "1", "--body-timeout-s", "1"});
    const std::string post = "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n";
    for (int i = 0; i < 5; ++i) {  // five framings refused, one after the other
        RawSocket s(agad->port());
        ASSERT_TRUE(s.send_text(post + "Content-Length: 2\r\nContent-Length: 3\r\n\r\n{}"));
        EXPECT_EQ(s.receive(5).rfind("HTTP/1.1 400", 0), 0u);
    }
    {
        RawSocket s(agad->port());
        ASSERT_TRUE(s.send_text(post + "Transfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n"));
        EXPECT_EQ(s.receive(5).rfind("HTTP/1.1 501", 0), 0u);
    }
    {
        RawSocket declared(agad->port()), chunked(agad->port());
        ASSERT_TRUE(declared.send_text(post + "Content-Length: 100000000\r\n\r\n"));
        ASSERT_TRUE(chunked.send_text(post + "Transfer-Encoding: chunked\r\n\r\n10000000\r\n"));
        EXPECT_EQ(declared.receive(5).rfind("HTTP/1.1 413", 0), 0u);
        EXPECT_EQ(chunked.receive(5).rfind("HTTP/1.1 413", 0), 0u);
    }
    {
        RawSocket slow_head(agad->port()), slow_body(agad->port()), idle(agad->port());
        ASSERT_TRUE(slow_head.send_text("GET /v1/health HTTP/1.1\r\nHost: x\r\n"));
        ASSERT_TRUE(slow_body.send_text(post + "Content-Length: 1000\r\n\r\n{"));
        EXPECT_NE(slow_head.receive(5).find("408"), std::string::npos);
        EXPECT_NE(slow_body.receive(5).find("408"), std::string::npos);
        // A connection that never sent a byte is closed when idle: not a refusal.
    }
    const Reply metrics = agad->get("/metrics");
    ASSERT_EQ(metrics.status, 200);
    EXPECT_EQ(refused_metric(metrics.body, "invalid_framing"), 5) << metrics.body;
    EXPECT_EQ(refused_metric(metrics.body, "unsupported_transfer_coding"), 1);
    EXPECT_EQ(refused_metric(metrics.body, "payload_too_large"), 2);
    EXPECT_EQ(refused_metric(metrics.body, "header_timeout"), 1);
    EXPECT_EQ(refused_metric(metrics.body, "body_timeout"), 1);
    // Listed before they happen, so a rate can be taken from the first scrape.
    EXPECT_EQ(refused_metric(metrics.body, "headers_too_large"), 0);
    EXPECT_EQ(refused_metric(metrics.body, "busy"), 0);
    EXPECT_EQ(refused_metric(metrics.body, "too_many_connections"), 0);
    // The metrics page is a request like any other; the refusals are not in the request counts.
    EXPECT_EQ(metrics.body.find("status=\"400\""), std::string::npos) << metrics.body;

    // Within the interval: the first refusal of each reason, logged at once, and nothing more.
    const auto lines = [&](const std::string& reason) {
        std::vector<json> out;
        for (const json& e : agad->log_events("http.refused"))
            if (e["reason"] == reason) out.push_back(e);
        return out;
    };
    const auto framing = lines("invalid_framing");
    ASSERT_EQ(framing.size(), 1u) << agad->log();
    EXPECT_EQ(framing[0]["count"], 1);
    EXPECT_EQ(framing[0]["total"], 1);
    EXPECT_EQ(framing[0]["last_remote"], "127.0.0.1");
    EXPECT_EQ(lines("payload_too_large").size(), 1u);
    EXPECT_EQ(lines("header_timeout").size(), 1u);
    EXPECT_EQ(lines("body_timeout").size(), 1u);
    // At shutdown, the counts not logged yet: the other four framings in one line.
    agad->terminate();
    EXPECT_EQ(agad->wait_exit(), 0);
    const auto after = lines("invalid_framing");
    ASSERT_EQ(after.size(), 2u) << agad->log();
    EXPECT_EQ(after[1]["count"], 4);
    EXPECT_EQ(after[1]["total"], 5);
    const auto too_large = lines("payload_too_large");
    ASSERT_EQ(too_large.size(), 2u) << agad->log();
    EXPECT_EQ(too_large[1]["total"], 2);
}

TEST_F(Security, ABurstOfConnectionsIsQueuedAndThePortIsNotShared) {
    // cpp-httplib listens with an accept queue of 5: while agad was slow to accept (niced on a
    // busy machine) a burst of clients overflowed it, and the kernel dropped their handshakes
    // (each then waits a second or more to retry; the soak's idempotency storm, 16 at once, saw
    // resets). With agad stopped, every connection of a burst of 64 must still complete its
    // handshake in the accept queue. And httplib's SO_REUSEPORT let a second daemon bind the same
    // port and take part of its connections.
    start({"--workers", "1"});
    ASSERT_EQ(::kill(agad->pid(), SIGSTOP), 0);
    std::vector<int> fds;
    for (int i = 0; i < 64; ++i) {
        const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<uint16_t>(agad->port()));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        (void)::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
        fds.push_back(fd);
    }
    int connected = 0;
    for (const int fd : fds) {
        pollfd p{fd, POLLOUT, 0};
        int err = 0;
        socklen_t len = sizeof err;
        connected +=
            ::poll(&p, 1, 500) == 1 && ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0;
    }
    ::kill(agad->pid(), SIGCONT);
    EXPECT_EQ(connected, 64);
    int answered = 0;
    for (const int fd : fds) {
        const std::string req = "GET /v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
        (void)::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
        pollfd p{fd, POLLIN, 0};
        char buf[32] = {};
        answered += ::poll(&p, 1, 30000) == 1 && ::recv(fd, buf, 12, 0) == 12 &&
                    std::string(buf, 12) == "HTTP/1.1 200";
        ::close(fd);
    }
    EXPECT_EQ(answered, 64);

    Daemon second(dir.file("other.db"), dir.file("other.log"),
                  {"--workers", "1", "--listen", "127.0.0.1:" + std::to_string(agad->port())});
    std::string why;
    EXPECT_FALSE(second.try_start(&why)) << "a second agad listens on the same port";
}
