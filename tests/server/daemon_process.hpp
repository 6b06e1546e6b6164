#pragma once
// A real agad child process on an ephemeral port, and a small HTTP helper over cpp-httplib.
#include <httplib.h>
#include <sys/types.h>

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace aga::test {

using json = nlohmann::json;

// A fresh temporary directory, removed with everything in it at destruction.
class TempDir {
public:
    TempDir();
    ~TempDir();
    const std::string& path() const { return m_path; }
    std::string file(const std::string& name) const { return m_path + "/" + name; }

private:
    std::string m_path;
};

struct Reply {
    int status = 0;  // 0: no answer (connection failed)
    std::string body;
    httplib::Headers headers;
    json doc() const;  // the body parsed as JSON (null when it is not JSON)
    std::string header(const std::string& key) const;
};

class Daemon {
public:
    // `args` are extra flags after --listen 127.0.0.1:0 --db DB.
    Daemon(std::string db_path, std::string log_path, std::vector<std::string> args = {});
    ~Daemon();  // kills the process if still running

    void start();  // spawns and waits for the "listening" log line; fails the test otherwise
    // The same without failing: false when agad exited (or never listened); `why` says which.
    bool try_start(std::string* why = nullptr);
    void kill9();
    void terminate();  // SIGTERM
    // Waits for exit; returns the exit status, or -signal when killed by a signal.
    int wait_exit();
    bool running() const { return m_pid > 0; }
    int port() const { return m_port; }
    pid_t pid() const { return m_pid; }
    // Resident set size of the daemon in bytes (from /proc), 0 when unknown.
    long rss_bytes() const;
    std::string log() const;
    std::vector<json> log_events(const std::string& event) const;

    Reply get(const std::string& path, const httplib::Headers& headers = {});
    Reply post(const std::string& path, const std::string& body, const httplib::Headers& headers = {});
    Reply post_json(const std::string& path, const json& body, const httplib::Headers& headers = {});
    Reply del(const std::string& path, const httplib::Headers& headers = {});
    Reply send(const std::string& method, const std::string& path, const std::string& body = "",
               const httplib::Headers& headers = {});

    // Default headers sent with every request (the token).
    httplib::Headers default_headers;

    // Submits a job and returns its id (fails the test when not 202).
    std::string submit(const json& job, const httplib::Headers& headers = {});
    // Polls GET /v1/jobs/{id} until `pred` holds; returns the last document. Gives up (and
    // fails the test) after a generous deadline that only guards against hangs.
    json wait_for(const std::string& id, const std::function<bool(const json&)>& pred,
                  double deadline_s = 60);
    json wait_finished(const std::string& id, double deadline_s = 60);

private:
    std::string m_db, m_log;
    std::vector<std::string> m_args;
    pid_t m_pid = -1;
    int m_port = 0;
};

std::string agad_path();
bool is_finished(const json& job);

}  // namespace aga::test
