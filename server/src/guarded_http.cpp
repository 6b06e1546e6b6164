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
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "aga/server/log.hpp"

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

// `message` is one of this file's own texts: nothing in it needs JSON escaping.
std::string error_reply(int status, const char* reason, const char* code, const char* message,
                        const char* extra_header = "") {
    const std::string body =
        std::string(R"({"error":{"code":")") + code + R"(","message":")" + message + R"("}})";
    std::string reply = "HTTP/1.1 " + std::to_string(status) + " " + reason +
                        "\r\nContent-Type: application/json\r\nConnection: close\r\n" + extra_header;
    for (const auto& [name, value] : security_headers()) reply += name + ": " + value + "\r\n";
    return reply + "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace

struct GuardedHttpServer::Conn {
    enum class Phase { head, length_body, chunked_body, draining };
    enum class Chunk { size_line, data, data_end, trailer };

    int fd = -1;
    std::string buf;  // received bytes; those from `pos` on are not consumed yet
    std::size_t pos = 0;
    Phase phase = Phase::head;
    steady::time_point deadline;
    bool got_bytes = false;  // of the request being received (a 408 is owed when it expires)
    std::size_t served = 0;
    std::string remote_ip, local_ip;
    int remote_port = 0, local_port = 0;

    // The request being received: its head as httplib will read it (framing fields removed) and
    // its body, decoded when chunked.
    std::string head, body;
    std::uint64_t remaining = 0;  // body bytes (or bytes of the current chunk) still to come
    Chunk chunk = Chunk::size_line;
    std::size_t trailer_bytes = 0;
    std::size_t reserved = 0;          // of the poller's body budget
    std::size_t drained = 0;           // bytes discarded while closing
    bool close_after_request = false;  // its body is not read: the connection cannot go on

    // The complete request handed to httplib, and how far it has read.
    std::string request;
    std::size_t request_pos = 0;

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
};

namespace {

// The framing of one request head (RFC 9112 section 6.3), decided before any body byte is read.
struct Framing {
    enum Kind { none, by_length, chunked, refused } kind = none;
    std::uint64_t length = 0;  // kind == by_length (saturated: beyond any limit)
    bool expect_continue = false;
    std::string head;   // the request line and the fields but the framing ones and Expect, CRLF each
    std::string reply;  // kind == refused: the whole error response
    Refusal why = Refusal::invalid_framing;
};

bool is_tchar(char ch) {  // RFC 9110 section 5.6.2
    return std::isalnum(static_cast<unsigned char>(ch)) ||
           (ch != '\0' && std::strchr("!#$%&'*+-.^_`|~", ch) != nullptr);
}

bool iequals(std::string_view a, std::string_view b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
               return std::tolower(static_cast<unsigned char>(x)) ==
                      std::tolower(static_cast<unsigned char>(y));
           });
}

std::string_view trim_ows(std::string_view v) {
    while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.remove_prefix(1);
    while (!v.empty() && (v.back() == ' ' || v.back() == '\t')) v.remove_suffix(1);
    return v;
}

Framing refused(int status, const char* reason, const char* code, const std::string& message) {
    Framing f;
    f.kind = Framing::refused;
    f.reply = error_reply(status, reason, code, message.c_str());
    f.why = status == 501 ? Refusal::unsupported_transfer_coding : Refusal::invalid_framing;
    return f;
}

Framing bad_request(const std::string& message) {
    return refused(400, "Bad Request", "invalid_framing", message);
}

// `text` is the head without its final empty line: lines ending in LF (CRLF or bare LF, as
// httplib accepts). A request whose body length is ambiguous is refused, never guessed: a proxy
// in front of agad may have guessed otherwise and hidden a second request in the body.
Framing frame_head(std::string_view text) {
    Framing f;
    std::vector<std::string_view> codings;
    int lengths = 0, encodings = 0;
    bool first = true;
    while (!text.empty()) {
        const auto nl = text.find('\n');
        std::string_view line = text.substr(0, nl);
        text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        // RFC 9112 section 2.2: a bare CR is refused; a NUL has no place in a head either.
        if (line.find('\r') != std::string_view::npos || line.find('\0') != std::string_view::npos)
            return bad_request("the request head holds a bare CR or a NUL");
        if (first) {
            f.head.append(line).append("\r\n");
            first = false;
            continue;
        }
        // Section 5.2: obsolete line folding is refused.
        if (line.empty() || line.front() == ' ' || line.front() == '\t')
            return bad_request("a header line begins with white space (obsolete line folding)");
        const auto colon = line.find(':');
        // Section 5.1: no white space between the field name and the colon.
        if (colon == std::string_view::npos || colon == 0 ||
            !std::all_of(line.begin(), line.begin() + static_cast<std::ptrdiff_t>(colon), is_tchar))
            return bad_request("a header line is not 'name: value' with a token for its name");
        const std::string_view name = line.substr(0, colon);
        const std::string_view value = trim_ows(line.substr(colon + 1));
        if (iequals(name, "Content-Length")) {
            ++lengths;
            if (value.empty() ||
                !std::all_of(value.begin(), value.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
                return bad_request("Content-Length is not a number");
            std::uint64_t n = 0;
            const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
            f.length = ec == std::errc() ? n : std::numeric_limits<std::uint64_t>::max();
            continue;
        }
        if (iequals(name, "Transfer-Encoding")) {
            ++encodings;
            std::string_view list = value;  // a comma-separated list whose empty elements do not count
            while (!list.empty()) {
                const auto comma = list.find(',');
                const std::string_view item = trim_ows(list.substr(0, comma));
                if (!item.empty()) codings.push_back(item);
                list.remove_prefix(comma == std::string_view::npos ? list.size() : comma + 1);
            }
            continue;
        }
        if (iequals(name, "Expect") && iequals(value, "100-continue")) {
            f.expect_continue = true;
            continue;
        }
        f.head.append(line).append("\r\n");
    }
    // Section 6.1: Content-Length beside Transfer-Encoding may be a smuggling attempt.
    if (lengths > 0 && encodings > 0)
        return bad_request("a request must not have both Content-Length and Transfer-Encoding");
    if (lengths > 1) return bad_request("a request must have at most one Content-Length");
    if (encodings > 0) {
        // Section 6.3, item 4: without chunked last the length cannot be known.
        if (codings.empty() || !iequals(codings.back(), "chunked"))
            return bad_request("Transfer-Encoding must end with chunked");
        if (codings.size() > 1)
            return refused(501, "Not Implemented", "unsupported_transfer_coding",
                           "the only transfer coding accepted is chunked alone");
        f.kind = Framing::chunked;
    } else if (lengths == 1) {
        f.kind = Framing::by_length;
    }
    return f;
}

std::string too_large_reply(std::size_t limit) {
    return error_reply(413, "Payload Too Large", "payload_too_large",
                       ("the request body is larger than the limit of " + std::to_string(limit) +
                        " bytes (agad --max-body-bytes)")
                           .c_str());
}

// httplib's view of one request: the bytes the poller received and framed, nothing more, so it
// can never read into the next request; writes go to the socket, bounded by the write timeout.
class ConnStream final : public httplib::Stream {
public:
    ConnStream(GuardedHttpServer::Conn& c, const HttpTimeouts& t) : m_c(c), m_t(t) {}

    bool is_readable() const override { return m_c.request_pos < m_c.request.size(); }
    bool is_writable() const override {
        return wait_for(m_c.fd, POLLOUT, static_cast<int>(m_t.read_s * 1000));
    }

    ssize_t read(char* ptr, size_t size) override {
        const std::size_t n = std::min(size, m_c.request.size() - m_c.request_pos);
        std::memcpy(ptr, m_c.request.data() + m_c.request_pos, n);
        m_c.request_pos += n;
        return static_cast<ssize_t>(n);  // 0: the end of the request
    }

    // httplib writes a response's status line and headers, then its body, in two writes: two
    // system calls and, with TCP_NODELAY, two segments for every small response. Writes are
    // gathered here up to k_gather bytes and sent together when the next one would pass it, or
    // by flush once the request is served (serve_one).
    ssize_t write(const char* ptr, size_t size) override {
        if (m_pending.size() + size > k_gather) {
            if (!flush()) return -1;
            if (size > k_gather) return send_all(ptr, size) ? static_cast<ssize_t>(size) : -1;
        }
        m_pending.append(ptr, size);
        return static_cast<ssize_t>(size);
    }

    // Sends what write gathered; false if the connection cannot take it.
    bool flush() {
        const bool ok = send_all(m_pending.data(), m_pending.size());
        m_pending.clear();
        return ok;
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
    static constexpr std::size_t k_gather = 16 * 1024;

    bool send_all(const char* ptr, std::size_t size) const {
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
            return false;
        }
        return true;
    }

    GuardedHttpServer::Conn& m_c;
    const HttpTimeouts& m_t;
    std::string m_pending;  // written by httplib, not sent yet
};

}  // namespace

const char* refusal_name(Refusal r) {
    switch (r) {
        case Refusal::header_timeout:
            return "header_timeout";
        case Refusal::body_timeout:
            return "body_timeout";
        case Refusal::headers_too_large:
            return "headers_too_large";
        case Refusal::payload_too_large:
            return "payload_too_large";
        case Refusal::invalid_framing:
            return "invalid_framing";
        case Refusal::unsupported_transfer_coding:
            return "unsupported_transfer_coding";
        case Refusal::busy:
            return "busy";
        case Refusal::too_many_connections:
            return "too_many_connections";
    }
    return "unknown";
}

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
    // httplib's default options with SO_REUSEADDR for SO_REUSEPORT: a restart binds the port
    // at once (sockets in TIME_WAIT), and a second daemon on the same port fails to start
    // instead of sharing its connections with this one. The socket is kept for widen_backlog.
    set_socket_options([this](socket_t sock) {
        const int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
        m_listen_fd = sock;
    });
    set_default_headers(security_headers());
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

void GuardedHttpServer::widen_backlog() const {
    // Calling listen() again on a listening socket sets its backlog (Linux); the kernel caps it
    // at net.core.somaxconn.
    if (m_listen_fd >= 0) ::listen(m_listen_fd, SOMAXCONN);
}

std::array<std::uint64_t, k_refusal_kinds> GuardedHttpServer::refusals() const {
    std::array<std::uint64_t, k_refusal_kinds> out{};
    for (std::size_t k = 0; k < k_refusal_kinds; ++k) out[k] = m_refused[k].load();
    return out;
}

void GuardedHttpServer::count_refusal(Refusal why, const std::string& remote) {
    const auto k = static_cast<std::size_t>(why);
    {
        std::lock_guard lock(m_refusal_mutex);
        m_refusal_remote[k] = remote;
    }
    ++m_refused[k];
    m_refusal_owed = true;
    log_refusals(false);
}

// One line per reason per refusal_log_s at most: a client refused a thousand times a second
// must not fill the log (nor spend the poller's time writing it). The first refusal of a quiet
// reason is logged at once; those that follow within the interval are counted and logged
// together once it has passed (the poller looks at least once a second), or at shutdown.
void GuardedHttpServer::log_refusals(bool flush) {
    if (!m_refusal_owed) return;
    const auto now = steady::now();
    const auto interval =
        std::chrono::duration_cast<steady::duration>(std::chrono::duration<double>(m_t.refusal_log_s));
    std::lock_guard lock(m_refusal_mutex);
    m_refusal_owed = false;
    for (std::size_t k = 0; k < k_refusal_kinds; ++k) {
        const std::uint64_t total = m_refused[k].load();
        if (total == m_refusals_logged[k]) continue;
        const auto last = m_refusal_logged_at[k];
        if (!flush && last != steady::time_point{} && now - last < interval) {
            m_refusal_owed = true;
            continue;
        }
        log_event("http.refused", {{"reason", refusal_name(static_cast<Refusal>(k))},
                                   {"count", total - m_refusals_logged[k]},
                                   {"total", total},
                                   {"last_remote", m_refusal_remote[k]}});
        m_refusals_logged[k] = total;
        m_refusal_logged_at[k] = now;
    }
}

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
        if (!m_stopping) count_refusal(Refusal::too_many_connections, c->remote_ip);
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

void GuardedHttpServer::refuse(Conn& c, Refusal why, const std::string& reply) {
    count_refusal(why, c.remote_ip);
    send_now(c.fd, reply);
    // Stop sending, then discard what the client still sends for a moment before closing:
    // closing with unread data resets the connection, and the client could lose the reply.
    ::shutdown(c.fd, SHUT_WR);
    m_buffered -= c.reserved;
    c.reserved = 0;
    c.body.clear();
    c.body.shrink_to_fit();
    c.buf.clear();
    c.pos = 0;
    c.phase = Conn::Phase::draining;
    c.deadline = after(1.0);
}

// Consumes what the connection received: the head, then the body its framing announces. Only
// the poller calls it, so the body budget needs no lock.
GuardedHttpServer::Next GuardedHttpServer::advance(Conn& c) {
    using Phase = Conn::Phase;
    using Chunk = Conn::Chunk;
    const auto complete = [&] {
        c.request = std::move(c.head);
        c.request += "Content-Length: " + std::to_string(c.body.size()) + "\r\n\r\n";
        c.request += c.body;
        c.request_pos = 0;
        c.head.clear();
        c.body.clear();
        c.body.shrink_to_fit();
        return Next::dispatch;
    };
    // Moves what has arrived of the `remaining` body bytes into the body; true once all are in.
    const auto take_body = [&] {
        const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(c.remaining, c.unread()));
        c.body.append(c.buf, c.pos, n);
        c.pos += n;
        c.remaining -= n;
        c.compact();
        return c.remaining == 0;
    };
    // Reserves `n` more body bytes of the budget shared by all connections.
    const auto reserve = [&](std::uint64_t n) {
        if (m_buffered + n > m_t.body_buffer_bytes) return false;
        m_buffered += static_cast<std::size_t>(n);
        c.reserved += static_cast<std::size_t>(n);
        return true;
    };
    const auto budget_exhausted = [&] {
        refuse(c, Refusal::busy,
               error_reply(503, "Service Unavailable", "busy",
                           "too many request bodies are being received at once; retry later",
                           "Retry-After: 1\r\n"));
        return Next::wait;
    };
    for (;;) {
        switch (c.phase) {
            case Phase::draining:
                c.drained += c.unread();
                c.buf.clear();
                c.pos = 0;
                return c.drained > (1u << 20) ? Next::close : Next::wait;
            case Phase::head: {
                // RFC 9112 section 2.2: empty lines before a request line are ignored.
                while (c.unread() > 0 && (c.buf[c.pos] == '\n' || (c.buf[c.pos] == '\r' && c.unread() > 1 &&
                                                                   c.buf[c.pos + 1] == '\n')))
                    c.pos += c.buf[c.pos] == '\r' ? 2 : 1;
                // The head ends with an empty line (CRLF or bare LF, which httplib accepts too).
                std::size_t end = std::string::npos, body_at = 0;
                for (std::size_t at = c.buf.find('\n', c.pos); at != std::string::npos;
                     at = c.buf.find('\n', at + 1)) {
                    if (at + 1 < c.buf.size() && c.buf[at + 1] == '\n') {
                        end = at + 1, body_at = at + 2;
                        break;
                    }
                    if (at + 2 < c.buf.size() && c.buf[at + 1] == '\r' && c.buf[at + 2] == '\n') {
                        end = at + 1, body_at = at + 3;
                        break;
                    }
                }
                if (end == std::string::npos) {
                    c.compact();
                    if (c.unread() <= k_max_header_bytes) return Next::wait;
                    refuse(c, Refusal::headers_too_large,
                           error_reply(431, "Request Header Fields Too Large", "headers_too_large",
                                       "the request headers are larger than the limit"));
                    return Next::wait;
                }
                Framing f = frame_head(std::string_view(c.buf).substr(c.pos, end - c.pos));
                c.pos = body_at;
                if (f.kind == Framing::refused) {
                    refuse(c, f.why, f.reply);
                    return Next::wait;
                }
                c.head = std::move(f.head);
                c.body.clear();
                c.deadline = after(m_t.body_s);
                if (f.kind == Framing::none) return complete();
                if (f.kind == Framing::by_length) {
                    // Beyond the limit: httplib answers 413 (after the token and the route, as for
                    // any refused request) with the body never read, and the connection closes.
                    if (f.length > m_t.max_body_bytes) {
                        count_refusal(Refusal::payload_too_large, c.remote_ip);
                        c.request = std::move(c.head);
                        c.request += "Content-Length: " + std::to_string(f.length) + "\r\n\r\n";
                        c.request_pos = 0;
                        c.head.clear();
                        c.buf.clear();
                        c.pos = 0;
                        c.close_after_request = true;
                        return Next::dispatch;
                    }
                    if (f.length == 0) return complete();
                    if (!reserve(f.length)) return budget_exhausted();
                    c.remaining = f.length;
                    c.phase = Phase::length_body;
                } else {
                    c.phase = Phase::chunked_body;
                    c.chunk = Chunk::size_line;
                    c.trailer_bytes = 0;
                }
                // The client waits for this before it sends the body (RFC 9110 section 10.1.1).
                if (f.expect_continue) send_now(c.fd, "HTTP/1.1 100 Continue\r\n\r\n");
                continue;
            }
            case Phase::length_body:
                if (!take_body()) return Next::wait;
                c.phase = Phase::head;
                return complete();
            case Phase::chunked_body:
                // RFC 9112 section 7.1: chunk-size [chunk-ext] CRLF chunk-data CRLF ... last-chunk
                // trailer-section CRLF. Every size is checked against the limit before its data is
                // read; trailer fields are read and discarded (RFC 9110 section 6.5.1).
                switch (c.chunk) {
                    case Chunk::size_line:
                    case Chunk::trailer: {
                        const auto nl = c.buf.find('\n', c.pos);
                        if (nl == std::string::npos) {
                            c.compact();
                            if (c.unread() <= 4096) return Next::wait;
                            refuse(c, Refusal::invalid_framing,
                                   bad_request("a chunk-size or trailer line is too long").reply);
                            return Next::wait;
                        }
                        std::string_view line = std::string_view(c.buf).substr(c.pos, nl - c.pos);
                        c.pos = nl + 1;
                        if (line.empty() || line.back() != '\r' ||
                            line.substr(0, line.size() - 1).find('\r') != std::string_view::npos) {
                            refuse(c, Refusal::invalid_framing,
                                   bad_request("a chunk line does not end with CRLF").reply);
                            return Next::wait;
                        }
                        line.remove_suffix(1);
                        if (c.chunk == Chunk::trailer) {
                            if (line.empty()) {
                                c.phase = Phase::head;
                                return complete();
                            }
                            c.trailer_bytes += line.size();
                            if (c.trailer_bytes > k_max_header_bytes) {
                                refuse(
                                    c, Refusal::headers_too_large,
                                    error_reply(431, "Request Header Fields Too Large", "headers_too_large",
                                                "the request trailers are larger than the limit"));
                                return Next::wait;
                            }
                            continue;
                        }
                        std::uint64_t size = 0;
                        std::size_t digits = 0;
                        const std::uint64_t room = m_t.max_body_bytes - c.body.size();
                        bool too_large = false;
                        for (;
                             digits < line.size() && std::isxdigit(static_cast<unsigned char>(line[digits]));
                             ++digits) {
                            const char ch = line[digits];
                            const unsigned v =
                                static_cast<unsigned>(ch <= '9' ? ch - '0' : (ch | 0x20) - 'a' + 10);
                            if (!too_large) size = size * 16 + v;
                            too_large = too_large || size > room;  // also keeps `size` from overflowing
                        }
                        std::string_view ext = trim_ows(line.substr(digits));
                        if (digits == 0 || (!ext.empty() && ext.front() != ';')) {
                            refuse(c, Refusal::invalid_framing,
                                   bad_request("a chunk size is not a hexadecimal number").reply);
                            return Next::wait;
                        }
                        if (too_large) {
                            refuse(c, Refusal::payload_too_large, too_large_reply(m_t.max_body_bytes));
                            return Next::wait;
                        }
                        if (size == 0) {
                            c.chunk = Chunk::trailer;
                            continue;
                        }
                        if (!reserve(size)) return budget_exhausted();
                        c.remaining = size;
                        c.chunk = Chunk::data;
                        continue;
                    }
                    case Chunk::data:
                        if (!take_body()) return Next::wait;
                        c.chunk = Chunk::data_end;
                        continue;
                    case Chunk::data_end:
                        if (c.unread() < 2) return Next::wait;
                        if (c.buf.compare(c.pos, 2, "\r\n") != 0) {
                            refuse(c, Refusal::invalid_framing,
                                   bad_request("chunk data is not followed by CRLF").reply);
                            return Next::wait;
                        }
                        c.pos += 2;
                        c.chunk = Chunk::size_line;
                        continue;
                }
        }
    }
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
            current = &req;
            std::lock_guard lock(m_states_mutex);
            m_states[current] = &state;
        });
    } catch (...) {
        ok = false;  // httplib answers handler exceptions itself; anything else closes the connection
    }
    if (!strm.flush()) ok = false;
    if (current) {
        std::lock_guard lock(m_states_mutex);
        m_states.erase(current);
    }
    ++c->served;
    c->request.clear();
    c->request.shrink_to_fit();
    if ((state.close_after || c->close_after_request) && !m_stopping) {
        // The body of the refused request may still be arriving: the poller discards it for a
        // moment before closing (refuse), so the client can read the reply.
        ::shutdown(c->fd, SHUT_WR);
        c->buf.clear();
        c->pos = 0;
        c->phase = Conn::Phase::draining;
        c->deadline = after(1.0);
        add_waiting(std::move(c));
        return;
    }
    if (!ok || closed || close_connection || m_stopping) return;  // ~Conn closes
    c->phase = Conn::Phase::head;
    c->got_bytes = c->unread() > 0;
    c->deadline = after(c->got_bytes ? m_t.header_s : m_t.idle_s);
    add_waiting(std::move(c));
}

void GuardedHttpServer::poll_loop() {
    std::unordered_map<int, std::unique_ptr<Conn>> conns;
    const auto release = [&](Conn& c) {
        m_buffered -= c.reserved;
        c.reserved = 0;
    };
    const auto dispatch = [&](std::unique_ptr<Conn> c) {
        release(*c);
        --m_waiting;
        Conn* raw = c.release();
        m_pool->enqueue([this, raw] { serve_one(std::unique_ptr<Conn>(raw)); });
    };
    const auto drop = [&](int fd) {
        ::epoll_ctl(m_epoll, EPOLL_CTL_DEL, fd, nullptr);
        release(*conns[fd]);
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
            // A pipelined request may have been received already.
            const Next next = c->unread() > 0 ? advance(*c) : Next::wait;
            if (next == Next::dispatch) {
                dispatch(std::move(c));
                continue;
            }
            epoll_event ev{};
            ev.events = EPOLLIN | EPOLLRDHUP;
            ev.data.fd = c->fd;
            if (next == Next::close || ::epoll_ctl(m_epoll, EPOLL_CTL_ADD, c->fd, &ev) != 0) {
                release(*c);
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
            Next outcome = Next::wait;
            // At most this much per wake-up, so one fast sender does not hold up the others.
            std::size_t budget = 256 * 1024;
            while (outcome == Next::wait && budget > 0) {
                char chunk[16384];
                const ssize_t r = ::recv(fd, chunk, sizeof chunk, 0);
                if (r > 0) {
                    if (!c.got_bytes && c.phase == Conn::Phase::head) {
                        // A new request begins: its headers have header_s.
                        c.got_bytes = true;
                        c.deadline = after(m_t.header_s);
                    }
                    c.buf.append(chunk, static_cast<std::size_t>(r));
                    budget -= std::min(budget, static_cast<std::size_t>(r));
                    outcome = advance(c);
                    continue;
                }
                if (r < 0 && errno == EINTR) continue;
                if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
                outcome = Next::close;  // closed by the client, or an error
            }
            if (outcome == Next::dispatch) {
                ::epoll_ctl(m_epoll, EPOLL_CTL_DEL, fd, nullptr);
                auto owned = std::move(it->second);
                conns.erase(it);
                dispatch(std::move(owned));
            } else if (outcome == Next::close) {
                drop(fd);
            }
        }
        const auto now = steady::now();
        std::vector<int> expired;
        for (const auto& [fd, c] : conns)
            if (c->deadline <= now) expired.push_back(fd);
        for (const int fd : expired) {
            Conn& c = *conns[fd];
            if (c.phase == Conn::Phase::length_body || c.phase == Conn::Phase::chunked_body) {
                refuse(c, Refusal::body_timeout,
                       error_reply(408, "Request Timeout", "request_timeout",
                                   "the request body did not arrive in time (agad --body-timeout-s)"));
                continue;
            }
            if (c.phase == Conn::Phase::head && c.got_bytes) {
                count_refusal(Refusal::header_timeout, c.remote_ip);
                send_now(fd, error_reply(408, "Request Timeout", "request_timeout",
                                         "the request headers did not arrive in time"));
            }
            drop(fd);
        }
        log_refusals(false);
    }
    log_refusals(true);
    for (auto& [fd, c] : conns) {
        release(*c);
        --m_waiting;
    }
    conns.clear();
}

}  // namespace aga::server
