#pragma once
// agad: the HTTP routes (cpp-httplib) over the store and the worker pool.
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "aga/server/config.hpp"

namespace aga::server {

// An HTTP error with its error document {"error": {"code", "message", "field"}} (docs/api.md,
// "The error document").
struct HttpError {
    int status;
    std::string code;
    std::string message;
    std::optional<std::string> field;
    std::optional<int> retry_after_s;
};

nlohmann::json error_document(const std::string& code, const std::string& message,
                              const std::optional<std::string>& field = std::nullopt);

// Maps whatever a handler threw to the response's status and document. Anything but an
// HttpError or a ValidationError becomes a 500 whose message says nothing of the exception
// (its text goes to the log only).
HttpError error_for(std::exception_ptr ep);

// 503 store_unavailable: the store cannot be reached or written (StoreUnavailable), with the
// Retry-After a client should wait.
constexpr int k_store_retry_after_s = 2;
HttpError store_unavailable_error();

// Rejects NaN/Infinity wherever they hide (nlohmann accepts neither as JSON text, but a
// number like 1e999 overflows to infinity); returns the dotted path of the first one.
// Iterative (no recursion, whatever the depth) and builds the path only for the one it finds.
std::optional<std::string> find_non_finite(const nlohmann::json& value, const std::string& path = "");

// The --db value for logs: a PostgreSQL URI's password replaced by ***.
std::string redacted_db(const std::string& db);
// The nesting depth of the arrays and objects in the JSON text `text` (brackets inside strings
// do not count), scanning no further once it exceeds `limit`: a request is refused on this count
// before it is parsed into a tree that recursive code might walk (40,000 levels would overflow
// the stack). Linear in the text, constant memory.
std::size_t json_nesting_depth(std::string_view text, std::size_t limit);

class Service {
public:
    explicit Service(ServerConfig config);
    ~Service();
    Service(const Service&) = delete;
    Service& operator=(const Service&) = delete;

    // Binds the listening socket; returns the port (the ephemeral one when asked for 0).
    int bind();
    // Starts the workers and serves until stop(); then re-queues running jobs and returns
    // whether every worker stopped within the grace period.
    bool run();
    // Safe to call from another thread (the signal thread).
    void stop();

private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace aga::server
