// The HTTP request path of agad (docs/reliability.md, "Fuzzing"): each input is sent, as the bytes
// of one connection, to a real aga::server::Service listening on 127.0.0.1 (its handlers are
// private to the service, so the public way in is a socket). The service runs in this process, so
// libFuzzer sees the coverage of cpp-httplib's parser, the guarded poller, the routes, the
// validation and the store, and a crash or sanitizer report in any of their threads ends the run.
//
// An input is a raw request: its head up to the first blank line, then its body. When the head
// declares neither Content-Length nor Transfer-Encoding, a Content-Length for the body is added
// (so a mutated JSON body keeps its framing); otherwise the bytes go out as they are, pipelined
// requests included. The client then half-closes the connection, so every request ends at once
// (in an answer, or in the daemon closing) and none waits for a timeout.
//
// Findings, beyond crashes: any 5xx but 503 (the full queue, too many connections and too many
// bodies at once are the documented ones) and 501 (a transfer coding other than chunked), no end of the
// answer within 20 s of time the daemon could use (a hang: see UnstarvedClock), and a response carrying the
// contents of /etc/passwd (a file read through a route: the viewer's static files, the examples).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include "aga/server/config.hpp"
#include "aga/server/service.hpp"
#include "fuzz_common.hpp"

namespace {

// The hang bound, in unstarved time (UnstarvedClock, below) so that it means the same on an idle
// machine and on the shared one. A 20-s wall bound stopped the first run (ASan, niced 19, load 8
// to 16) while the daemon's HTTP thread was runnable all along, getting 3 % of a CPU for the first
// GET /v1/schemas (docs/reliability.md, Fuzzing). The daemon's own waits are at most a few
// seconds (its timeouts above), so 20 s of unstarved time without the end of an answer is a
// deadlock, a wait that never ends or a loop that never does.
constexpr double k_answer_budget_s = 20.0;
constexpr int k_poll_ms = 100;

// One sample of each thread of this process but the calling one, by thread id: its state (R:
// running or waiting for a CPU) and the CPU time it has used, in ns (Linux: /proc/self/task/TID/
// stat and schedstat). Empty where /proc does not tell, and the bound is then plain wall time.
struct ThreadSample {
    char state = '?';
    std::uint64_t cpu_ns = 0;
};
std::map<long, ThreadSample> thread_samples() {
    std::map<long, ThreadSample> out;
    const long self = static_cast<long>(::gettid());
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator("/proc/self/task", ec)) {
        const long tid = std::atol(e.path().filename().c_str());
        if (tid == self) continue;
        std::ifstream stat(e.path() / "stat"), sched(e.path() / "schedstat");
        std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
        const std::size_t paren = text.rfind(')');
        ThreadSample s;
        if (paren == std::string::npos || paren + 2 >= text.size() || !(sched >> s.cpu_ns)) continue;
        s.state = text[paren + 2];
        out[tid] = s;
    }
    return out;
}

// Time in which the daemon either ran or had nothing to run, never the time the machine's other
// load kept it from a CPU. Sampled every poll: over an interval that ends with one of the
// daemon's threads runnable, the longest CPU time any of them got; otherwise (every thread
// asleep: waiting for the network, a lock or a timer) the wall time. So a deadlock or a wait that
// never ends accrues it at the wall-clock rate, a busy loop at the rate of the CPU it gets, and
// legitimate work by its CPU time, however long the load makes that on the wall.
class UnstarvedClock {
public:
    UnstarvedClock() : m_last(std::chrono::steady_clock::now()), m_threads(thread_samples()) {}
    double advance() {
        const auto now = std::chrono::steady_clock::now();
        auto threads = thread_samples();
        const double wall = std::chrono::duration<double>(now - m_last).count();
        bool runnable = false;
        std::uint64_t cpu_ns = 0;
        for (const auto& [tid, s] : threads) {
            runnable = runnable || s.state == 'R';
            const auto it = m_threads.find(tid);
            const std::uint64_t before = it == m_threads.end() ? 0 : it->second.cpu_ns;
            cpu_ns = std::max(cpu_ns, s.cpu_ns > before ? s.cpu_ns - before : 0);
        }
        m_wall += wall;
        m_unstarved += runnable ? std::min(wall, static_cast<double>(cpu_ns) * 1e-9) : wall;
        m_last = now;
        m_threads = std::move(threads);
        return m_unstarved;
    }
    double wall() const { return m_wall; }

private:
    std::chrono::steady_clock::time_point m_last;
    std::map<long, ThreadSample> m_threads;
    double m_wall = 0.0, m_unstarved = 0.0;
};

// At exit (libFuzzer's normal end, the replay driver's return) the daemon's worker may be running
// a job while exit() destroys the statics that job uses (a replay saw a job fail with
// std::bad_alloc at that moment). The process ends here instead, before any static is destroyed;
// the handler is registered again after input 1, 2, 4, 8, ... so that it runs before the
// destructors of statics first built during the run (handlers and destructors run in reverse
// order of registration). Crashes and sanitizer reports never come through exit().
void quit_now() {
    std::fflush(nullptr);
    std::_Exit(0);
}

// One daemon for the whole run, started on first use.
int daemon_port() {
    static const int port = [] {
        std::signal(SIGPIPE, SIG_IGN);
        char dir[] = "/tmp/aga_fuzz_http.XXXXXX";
        if (!::mkdtemp(dir)) std::abort();
        aga::server::ServerConfig c;
        c.host = "127.0.0.1";
        c.port = 0;
        c.db_path = std::string(dir) + "/jobs.db";
        c.workers = 1;
        c.http_threads = 4;
        // Short phases: a request the client cannot finish must not stall the run.
        c.header_timeout_s = 2.0;
        c.body_timeout_s = 2.0;
        c.idle_timeout_s = 1.0;
        c.read_timeout_s = 2.0;
        c.shutdown_grace_s = 1.0;
        // Accepted jobs run in the one worker, each cut off after 2 s; a queue of 200 fills up
        // (then 503 queue_full, allowed) rather than growing the store for the whole run.
        c.max_job_seconds = 2.0;
        c.max_queue = 200;
        static auto* service = new aga::server::Service(c);
        const int p = service->bind();
        std::thread([] { service->run(); }).detach();
        return p;
    }();
    return port;
}

bool starts_with_ci(std::string_view line, std::string_view prefix) {
    if (line.size() < prefix.size()) return false;
    for (std::size_t i = 0; i < prefix.size(); ++i)
        if (std::tolower(static_cast<unsigned char>(line[i])) != prefix[i]) return false;
    return true;
}

// The bytes sent: the input, with a Content-Length added when the head has no framing of its own.
std::string request_bytes(std::string_view in) {
    const std::size_t end = in.find("\r\n\r\n");
    if (end == std::string_view::npos) return std::string(in);
    const std::string_view head = in.substr(0, end);
    const std::string_view body = in.substr(end + 4);
    bool framed = false;
    for (std::size_t pos = 0; pos <= head.size();) {
        std::size_t eol = head.find("\r\n", pos);
        if (eol == std::string_view::npos) eol = head.size();
        const std::string_view line = head.substr(pos, eol - pos);
        if (starts_with_ci(line, "content-length:") || starts_with_ci(line, "transfer-encoding:"))
            framed = true;
        pos = eol + 2;
    }
    if (framed || body.empty()) return std::string(in);
    std::string out(head);
    out += "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n";
    out += body;
    return out;
}

[[noreturn]] void finding(const char* what, const std::string& answer) {
    std::fprintf(stderr, "fuzz_http: %s\n--- answer (first 2000 bytes) ---\n%.*s\n", what,
                 static_cast<int>(std::min<std::size_t>(answer.size(), 2000)), answer.data());
    std::abort();
}

// Walks the responses of the connection (there may be several: pipelined requests) and checks
// each status line.
void check_answers(const std::string& answer) {
    std::size_t pos = 0;
    while (pos < answer.size()) {
        if (answer.compare(pos, 9, "HTTP/1.1 ") != 0 || pos + 12 > answer.size()) return;
        const int status = std::atoi(answer.substr(pos + 9, 3).c_str());
        if (status >= 500 && status != 503 && status != 501) finding("a 5xx answer", answer.substr(pos));
        const std::size_t head_end = answer.find("\r\n\r\n", pos);
        if (head_end == std::string::npos) return;
        std::size_t length = 0;
        for (std::size_t l = answer.find("\r\n", pos) + 2; l < head_end;) {
            const std::size_t eol = answer.find("\r\n", l);
            const std::string_view line(answer.data() + l, eol - l);
            if (starts_with_ci(line, "content-length:"))
                length = std::strtoull(std::string(line.substr(15)).c_str(), nullptr, 10);
            l = eol + 2;
        }
        pos = head_end + 4 + length;
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const int port = daemon_port();
    static std::uint64_t inputs = 0;
    ++inputs;
    if ((inputs & (inputs - 1)) == 0) std::atexit(quit_now);
    const std::string request = request_bytes(std::string_view(reinterpret_cast<const char*>(data), size));

    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) std::abort();
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        ::close(fd);
        finding("the daemon no longer accepts connections", "");
    }
    // Send and receive together: a large pipelined input could otherwise fill both socket buffers.
    std::string answer;
    std::size_t sent = 0;
    bool half_closed = false;
    UnstarvedClock clock;
    for (;;) {
        if (sent == request.size() && !half_closed) {
            ::shutdown(fd, SHUT_WR);
            half_closed = true;
        }
        pollfd p{fd, static_cast<short>(POLLIN | (half_closed ? 0 : POLLOUT)), 0};
        const int r = ::poll(&p, 1, k_poll_ms);
        if (clock.advance() > k_answer_budget_s) {
            ::close(fd);
            const std::string what = "no end of the answer within 20 s of unstarved time (" +
                                     std::to_string(clock.wall()) + " s on the wall clock)";
            finding(what.c_str(), answer);
        }
        if (r <= 0) continue;
        if (p.revents & POLLOUT) {
            const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
            if (n > 0) sent += static_cast<std::size_t>(n);
            if (n < 0) sent = request.size();  // the daemon closed its side: stop sending
        }
        if (p.revents & (POLLIN | POLLHUP | POLLERR)) {
            char buf[65536];
            const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
            if (n <= 0) break;
            answer.append(buf, static_cast<std::size_t>(n));
        }
    }
    ::close(fd);
    // The first line of /etc/passwd in an answer is a leak, unless the request carried it: a 400
    // for malformed JSON quotes the bad bytes back to their sender, and libFuzzer learns the marker
    // from this very comparison and writes it into bodies (the finding of 18 Dec, a false positive,
    // kept in fuzz/regressions/http).
    constexpr std::string_view passwd = "root:x:0:0:";
    if (answer.find(passwd) != std::string::npos && request.find(passwd) == std::string::npos)
        finding("/etc/passwd in an answer", answer);
    check_answers(answer);
    return 0;
}
