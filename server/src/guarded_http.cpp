#include "guarded_http.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace aga::server {

namespace {

using steady = std::chrono::steady_clock;

// Bytes of headers a connection may send before they must be complete; httplib itself refuses a
// header line beyond CPPHTTPLIB_HEADER_MAX_LENGTH (8 KB), so this only bounds the buffer.
constexpr std::size_t k_max_header_bytes = 64 * 1024;

steady::time_point after(double seconds) {
    return steady::now() +
           std::chrono::duration_cast<steady::duration>(std::chrono::duration<double>(seconds));
}

int ms_until(steady::time_point t) {
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - steady::now()).count();
    return static_cast<int>(std::clamp<long long>(ms, 0, 1000 * 3600));
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int rc = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                        : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    if (rc != 0) return;
    char text[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET) {
        const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
        ::inet_ntop(AF_INET, &a->sin_addr, text, sizeof text);
        port = ntohs(a->sin_port);
    } else if (addr.ss_family == AF_INET6) {
        const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
        ::inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof text);
        port = ntohs(a->sin6_port);
    }
    ip = text;
}

// Waits until `fd` is readable (POLLIN) or writable (POLLOUT), at most `ms`.
bool wait_for(int fd, short events, int ms) {
    pollfd p{fd, events, 0};
    for (;;) {
        const int n = ::poll(&p, 1, ms);
        if (n < 0 && errno == EINTR) continue;
        return n > 0;
    }
}

// Best effort, non-blocking: a connection that cannot take a short error reply is closed anyway.
void send_now(int fd, const std::string& text) {
    (void)::send(fd, text.data(), text.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

std::string error_reply(int status, const char* reason, const char* code, const char* message) {
    const std::string body =
        std::string(R"({"error":{"code":")") + code + R"(","message":")" + message + R"("}})";
    return "HTTP/1.1 " + std::to_string(status) + " " + reason +
           "\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: " +
           std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace

struct GuardedHttpServer::Conn {
    int fd = -1;
    std::string buf;  // received bytes; those from `pos` on are not consumed yet
    std::size_t pos = 0;
    steady::time_point deadline;
    bool got_bytes = false;  // of the request being received (a 408 is owed when it expires)
    std::size_t served = 0;
    std::string remote_ip, local_ip;
    int remote_port = 0, local_port = 0;

    ~Conn() {
        if (fd >= 0) ::close(fd);
    }
    std::size_t unread() const { return buf.size() - pos; }
    void compact() {
        if (pos == buf.size()) {
            buf.clear();
            pos = 0;
        } else if (pos > 64 * 1024) {
            buf.erase(0, pos);
            pos = 0;
        }
    }
    // The headers have ended: an empty line (CRLF or bare LF, which httplib accepts too).
    bool headers_complete() const {
        return buf.find("\n\r\n", pos) != std::string::npos || buf.find("\n\n", pos) != std::string::npos;
    }
};

namespace {

// httplib's view of one request on a connection: the bytes the poller already holds, then the
// socket, every read bounded by the phase's deadline and the per-read timeout.
class ConnStream final : public httplib::Stream {
public:
    ConnStream(GuardedHttpServer::Conn& c, const HttpTimeouts& t)
        : m_c(c), m_t(t), m_deadline(after(t.header_s)) {}

    void start_body() { m_deadline = after(m_t.body_s); }

    bool is_readable() const override { return m_c.unread() > 0 || wait_readable(); }
    bool is_writable() const override {
        return wait_for(m_c.fd, POLLOUT, static_cast<int>(m_t.read_s * 1000));
    }

    ssize_t read(char* ptr, size_t size) override {
        if (size == 0) return 0;
        if (m_c.unread() > 0) {
            const std::size_t n = std::min(size, m_c.unread());
            std::memcpy(ptr, m_c.buf.data() + m_c.pos, n);
            m_c.pos += n;
            m_c.compact();
            return static_cast<ssize_t>(n);
        }
        for (;;) {
            if (!wait_readable()) return -1;
            // httplib's line reader asks for one byte at a time: read ahead into the buffer.
            if (size < 4096) {
                char chunk[4096];
                const ssize_t n = ::recv(m_c.fd, chunk, sizeof chunk, 0);
                if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
                if (n <= 0) return -1;
                m_c.buf.append(chunk, static_cast<std::size_t>(n));
                return read(ptr, size);
            }
            const ssize_t n = ::recv(m_c.fd, ptr, size, 0);
            if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
            return n <= 0 ? -1 : n;
        }
    }

    ssize_t write(const char* ptr, size_t size) override {
        std::size_t done = 0;
        while (done < size) {
            const ssize_t n = ::send(m_c.fd, ptr + done, size - done, MSG_NOSIGNAL);
            if (n > 0) {
                done += static_cast<std::size_t>(n);
                continue;
            }
            if (n < 0 && errno == EINTR) continue;
            if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) &&
                wait_for(m_c.fd, POLLOUT, static_cast<int>(m_t.read_s * 1000)))
                continue;
            return -1;
        }
        return static_cast<ssize_t>(size);
    }

    void get_remote_ip_and_port(std::string& ip, int& port) const override {
        ip = m_c.remote_ip;
        port = m_c.remote_port;
    }
    void get_local_ip_and_port(std::string& ip, int& port) const override {
        ip = m_c.local_ip;
        port = m_c.local_port;
    }
    socket_t socket() const override { return m_c.fd; }

private:
    bool wait_readable() const {
        const int ms = std::min(ms_until(m_deadline), static_cast<int>(m_t.read_s * 1000));
        return ms > 0 && wait_for(m_c.fd, POLLIN, ms);
    }

    GuardedHttpServer::Conn& m_c;
    const HttpTimeouts& m_t;
    steady::time_point m_deadline;
};

}  // namespace

GuardedHttpServer::GuardedHttpServer(HttpTimeouts t) : m_t(t) {
    m_epoll = ::epoll_create1(EPOLL_CLOEXEC);
    m_wake = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (m_epoll < 0 || m_wake < 0) throw std::runtime_error("agad: cannot create the connection poller");
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = m_wake;
    ::epoll_ctl(m_epoll, EPOLL_CTL_ADD, m_wake, &ev);
    // httplib's accept loop only hands sockets over (process_and_close_socket returns at once).
    new_task_queue = [] { return new httplib::ThreadPool(1); };
    m_pool = std::make_unique<httplib::ThreadPool>(std::max(1u, m_t.threads));
    m_poller = std::thread([this] { poll_loop(); });
}

GuardedHttpServer::~GuardedHttpServer() {
    close_connections();
    if (m_epoll >= 0) ::close(m_epoll);
    if (m_wake >= 0) ::close(m_wake);
}

RequestState* GuardedHttpServer::request_state(const httplib::Request& req) const {
    std::lock_guard lock(m_states_mutex);
    const auto it = m_states.find(&req);
    return it == m_states.end() ? nullptr : it->second;
}

void GuardedHttpServer::close_after_response(const httplib::Request& req) const {
    if (RequestState* s = request_state(req)) s->close_after = true;
}

std::size_t GuardedHttpServer::waiting() const { return m_waiting.load(); }

void GuardedHttpServer::wake() {
    const std::uint64_t one = 1;
    (void)!::write(m_wake, &one, sizeof one);
}

void GuardedHttpServer::close_connections() {
    if (m_stopping.exchange(true)) return;
    wake();
    if (m_poller.joinable()) m_poller.join();
    // Requests being handled finish (bounded by the read/write timeouts); queued ones are
    // answered with Connection: close.
    if (m_pool) m_pool->shutdown();
    std::lock_guard lock(m_mutex);
    m_incoming.clear();
}

bool GuardedHttpServer::process_and_close_socket(socket_t sock) {
    auto c = std::make_unique<Conn>();
    c->fd = sock;
    ::fcntl(sock, F_SETFL, ::fcntl(sock, F_GETFL) | O_NONBLOCK);
    const int one = 1;
    ::setsockopt(sock, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    address_of(sock, true, c->remote_ip, c->remote_port);
    address_of(sock, false, c->local_ip, c->local_port);
    c->deadline = after(m_t.header_s);
    if (m_stopping || m_waiting >= m_t.max_connections) {
        send_now(sock, error_reply(503, "Service Unavailable", "too_many_connections",
                                   "the daemon holds too many open connections; retry later"));
        return true;  // ~Conn closes it
    }
    add_waiting(std::move(c));
    return true;
}

void GuardedHttpServer::add_waiting(std::unique_ptr<Conn> c) {
    if (m_stopping) return;
    ++m_waiting;
    {
        std::lock_guard lock(m_mutex);
        m_incoming.push_back(std::move(c));
    }
    wake();
}

void GuardedHttpServer::serve_one(std::unique_ptr<Conn> c) {
    ConnStream strm(*c, m_t);
    RequestState state;
    const httplib::Request* current = nullptr;
    bool closed = false;
    const bool close_connection = m_stopping || c->served + 1 >= keep_alive_max_count_;
    bool ok = false;
    try {
        ok = process_request(strm, close_connection, closed, [&](httplib::Request& req) {
            strm.start_body();
            current = &req;
            std::lock_guard lock(m_states_mutex);
            m_states[current] = &state;
        });
    } catch (...) {
        ok = false;  // httplib answers handler exceptions itself; anything else closes the connection
    }
    if (current) {
        std::lock_guard lock(m_states_mutex);
        m_states.erase(current);
    }
    ++c->served;
    if (!ok || closed || close_connection || state.close_after || m_stopping) {
        if (state.close_after) {
            // The body of the refused request may still be arriving: stop sending, give the
            // client a moment to read the reply, then close (closing with unread data resets the
            // connection, and the client could lose the reply).
            ::shutdown(c->fd, SHUT_WR);
            const auto until = after(1.0);
            char sink[4096];
            std::size_t drained = 0;
            while (drained < (1u << 20) && wait_for(c->fd, POLLIN, ms_until(until))) {
                const ssize_t n = ::recv(c->fd, sink, sizeof sink, 0);
                if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
                if (n <= 0) break;
                drained += static_cast<std::size_t>(n);
            }
        }
        return;  // ~Conn closes
    }
    c->got_bytes = c->unread() > 0;
    c->deadline = after(c->got_bytes ? m_t.header_s : m_t.idle_s);
    add_waiting(std::move(c));
}

void GuardedHttpServer::poll_loop() {
    std::unordered_map<int, std::unique_ptr<Conn>> conns;
    const auto dispatch = [&](std::unique_ptr<Conn> c) {
        --m_waiting;
        Conn* raw = c.release();
        m_pool->enqueue([this, raw] { serve_one(std::unique_ptr<Conn>(raw)); });
    };
    const auto drop = [&](int fd) {
        ::epoll_ctl(m_epoll, EPOLL_CTL_DEL, fd, nullptr);
        conns.erase(fd);
        --m_waiting;
    };
    std::vector<epoll_event> events(64);
    while (!m_stopping) {
        std::vector<std::unique_ptr<Conn>> fresh;
        {
            std::lock_guard lock(m_mutex);
            fresh.swap(m_incoming);
        }
        for (auto& c : fresh) {
            if (c->headers_complete()) {  // a pipelined request already received
                dispatch(std::move(c));
                continue;
            }
            epoll_event ev{};
            ev.events = EPOLLIN | EPOLLRDHUP;
            ev.data.fd = c->fd;
            if (::epoll_ctl(m_epoll, EPOLL_CTL_ADD, c->fd, &ev) != 0) {
                --m_waiting;
                continue;  // ~Conn closes
            }
            const int fd = c->fd;
            conns[fd] = std::move(c);
        }
        auto next = after(1.0);
        for (const auto& [fd, c] : conns) next = std::min(next, c->deadline);
        const int n =
            ::epoll_wait(m_epoll, events.data(), static_cast<int>(events.size()), ms_until(next) + 1);
        for (int i = 0; i < n; ++i) {
            const int fd = events[static_cast<std::size_t>(i)].data.fd;
            if (fd == m_wake) {
                std::uint64_t v = 0;
                (void)!::read(m_wake, &v, sizeof v);
                continue;
            }
            const auto it = conns.find(fd);
            if (it == conns.end()) continue;
            Conn& c = *it->second;
            bool gone = false;
            for (;;) {
                char chunk[8192];
                const ssize_t r = ::recv(fd, chunk, sizeof chunk, 0);
                if (r > 0) {
                    if (!c.got_bytes) {  // a new request begins: its headers have header_s
                        c.got_bytes = true;
                        c.deadline = after(m_t.header_s);
                    }
                    c.buf.append(chunk, static_cast<std::size_t>(r));
                    if (c.unread() > k_max_header_bytes) break;
                    continue;
                }
                if (r < 0 && errno == EINTR) continue;
                if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
                gone = true;  // closed by the client, or an error
                break;
            }
            if (c.headers_complete()) {
                ::epoll_ctl(m_epoll, EPOLL_CTL_DEL, fd, nullptr);
                auto owned = std::move(it->second);
                conns.erase(it);
                dispatch(std::move(owned));
            } else if (c.unread() > k_max_header_bytes) {
                send_now(fd, error_reply(431, "Request Header Fields Too Large", "headers_too_large",
                                         "the request headers are larger than the limit"));
                drop(fd);
            } else if (gone) {
                drop(fd);
            }
        }
        const auto now = steady::now();
        std::vector<int> expired;
        for (const auto& [fd, c] : conns)
            if (c->deadline <= now) expired.push_back(fd);
        for (const int fd : expired) {
            if (conns[fd]->got_bytes)
                send_now(fd, error_reply(408, "Request Timeout", "request_timeout",
                                         "the request headers did not arrive in time"));
            drop(fd);
        }
    }
    for (auto& [fd, c] : conns) {
        (void)c;
        --m_waiting;
    }
    conns.clear();
}

}  // namespace aga::server
