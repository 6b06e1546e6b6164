#include "daemon_process.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace aga::test {

namespace {
using steady = std::chrono::steady_clock;
}

TempDir::TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "aga_server_test_XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    m_path = tmpl;
}

TempDir::~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(m_path, ec);
}

json Reply::doc() const {
    json j = json::parse(body, nullptr, false);
    return j.is_discarded() ? json() : j;
}

std::string Reply::header(const std::string& key) const {
    const auto it = headers.find(key);
    return it == headers.end() ? std::string() : it->second;
}

std::string agad_path() { return AGA_BINARY_DIR "/server/agad"; }

bool is_finished(const json& job) {
    const std::string s = job.value("status", "");
    return s == "succeeded" || s == "failed" || s == "cancelled";
}

Daemon::Daemon(std::string db_path, std::string log_path, std::vector<std::string> args)
    : m_db(std::move(db_path)), m_log(std::move(log_path)), m_args(std::move(args)) {}

Daemon::~Daemon() {
    if (m_pid > 0) {
        ::kill(m_pid, SIGKILL);
        int st = 0;
        waitpid(m_pid, &st, 0);
    }
}

void Daemon::start() {
    std::string why;
    if (!try_start(&why)) FAIL() << why << "\n" << log();
}

bool Daemon::try_start(std::string* why) {
    const auto fail = [&](const std::string& text) {
        if (why) *why = text;
        return false;
    };
    std::vector<std::string> argv = {agad_path(), "--listen", "127.0.0.1:0", "--db", m_db};
    argv.insert(argv.end(), m_args.begin(), m_args.end());
    std::vector<char*> cargv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);

    // Each start appends to the same log, so count the listening lines already there.
    const std::size_t before = log_events("listening").size();
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 2, m_log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    const int rc = posix_spawn(&m_pid, argv[0].c_str(), &actions, nullptr, cargv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
        m_pid = -1;
        return fail("cannot spawn " + argv[0]);
    }

    const auto deadline = steady::now() + std::chrono::seconds(30);
    while (steady::now() < deadline) {
        const auto lines = log_events("listening");
        if (lines.size() > before) {
            m_port = lines.back().at("port").get<int>();
            return true;
        }
        int st = 0;
        if (waitpid(m_pid, &st, WNOHANG) == m_pid) {
            m_pid = -1;
            return fail("agad exited during start-up");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return fail("agad did not report listening");
}

void Daemon::kill9() {
    ASSERT_GT(m_pid, 0);
    ::kill(m_pid, SIGKILL);
    wait_exit();
}

void Daemon::terminate() {
    ASSERT_GT(m_pid, 0);
    ::kill(m_pid, SIGTERM);
}

int Daemon::wait_exit() {
    if (m_pid <= 0) return -1000;
    int st = 0;
    waitpid(m_pid, &st, 0);
    m_pid = -1;
    if (WIFEXITED(st)) return WEXITSTATUS(st);
    if (WIFSIGNALED(st)) return -WTERMSIG(st);
    return -1000;
}

long Daemon::rss_bytes() const {
    std::ifstream in("/proc/" + std::to_string(m_pid) + "/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6)) * 1024;  // "VmRSS:  1234 kB"
    return 0;
}

std::string Daemon::log() const {
    std::ifstream in(m_log);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

std::vector<json> Daemon::log_events(const std::string& event) const {
    std::vector<json> out;
    std::ifstream in(m_log);
    std::string line;
    while (std::getline(in, line)) {
        const json j = json::parse(line, nullptr, false);
        if (j.is_object() && j.value("event", "") == event) out.push_back(j);
    }
    return out;
}

Reply Daemon::send(const std::string& method, const std::string& path, const std::string& body,
                   const httplib::Headers& headers) {
    httplib::Client cli("127.0.0.1", m_port);
    cli.set_connection_timeout(10);
    cli.set_read_timeout(30);
    httplib::Headers h = default_headers;
    h.insert(headers.begin(), headers.end());
    const auto call = [&]() -> httplib::Result {
        if (method == "GET") return cli.Get(path, h);
        if (method == "DELETE") return cli.Delete(path, h);
        if (method == "POST") return cli.Post(path, h, body, "application/json");
        if (method == "PUT") return cli.Put(path, h, body, "application/json");
        if (method == "PATCH") return cli.Patch(path, h, body, "application/json");
        throw std::invalid_argument("method " + method);
    };
    const httplib::Result r = call();
    Reply reply;
    if (!r) return reply;
    reply.status = r->status;
    reply.body = r->body;
    reply.headers = r->headers;
    return reply;
}

Reply Daemon::get(const std::string& path, const httplib::Headers& headers) {
    return send("GET", path, "", headers);
}
Reply Daemon::post(const std::string& path, const std::string& body, const httplib::Headers& headers) {
    return send("POST", path, body, headers);
}
Reply Daemon::post_json(const std::string& path, const json& body, const httplib::Headers& headers) {
    return send("POST", path, body.dump(), headers);
}
Reply Daemon::del(const std::string& path, const httplib::Headers& headers) {
    return send("DELETE", path, "", headers);
}

std::string Daemon::submit(const json& job, const httplib::Headers& headers) {
    const Reply r = post_json("/v1/jobs", job, headers);
    EXPECT_EQ(r.status, 202) << r.body;
    const json d = r.doc();
    if (r.status != 202 || !d.contains("id")) return {};
    return d["id"].get<std::string>();
}

json Daemon::wait_for(const std::string& id, const std::function<bool(const json&)>& pred,
                      double deadline_s) {
    if (id.empty()) {
        ADD_FAILURE() << "no job id to wait for";
        return json();
    }
    const auto deadline = steady::now() + std::chrono::duration<double>(deadline_s);
    json last;
    while (steady::now() < deadline) {
        const Reply r = get("/v1/jobs/" + id);
        if (r.status == 200) {
            last = r.doc();
            if (pred(last)) return last;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "job " << id << " never reached the expected state; last: " << last.dump();
    return last;
}

json Daemon::wait_finished(const std::string& id, double deadline_s) {
    return wait_for(id, is_finished, deadline_s);
}

}  // namespace aga::test
