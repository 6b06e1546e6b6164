#include <cmath>
#include <string>

#include "aga/api/job.hpp"
#include "aga/server/log.hpp"
#include "service_impl.hpp"

namespace aga::server {

json error_document(const std::string& code, const std::string& message,
                    const std::optional<std::string>& field) {
    json e = {{"code", code}, {"message", message}};
    if (field && !field->empty()) e["field"] = *field;
    return {{"error", e}};
}

HttpError store_unavailable_error() {
    return {503, "store_unavailable", "the job store is unavailable (GET /v1/ready says why); retry later",
            std::nullopt, k_store_retry_after_s};
}

HttpError error_for(std::exception_ptr ep) {
    try {
        if (ep) std::rethrow_exception(ep);
        return {500, "internal_error", "internal error", std::nullopt, std::nullopt};
    } catch (const HttpError& e) {
        return e;
    } catch (const aga::api::ValidationError& e) {
        return {400, "invalid_job", e.what(), e.field(), std::nullopt};
    } catch (const StoreUnavailable&) {
        // An outage, logged once by the store (store.unavailable), not per request. The request
        // may be sent again as it was; a submission whose commit was cut off in flight is not
        // stored twice when it carries an Idempotency-Key (docs/reliability.md).
        return store_unavailable_error();
    } catch (const std::exception& e) {
        log_event("http.internal_error", {{"message", e.what()}});
    } catch (...) {
        log_event("http.internal_error", {{"message", "non-standard exception"}});
    }
    return {500, "internal_error", "internal error; see the daemon's log", std::nullopt, std::nullopt};
}

std::optional<std::string> find_non_finite(const json& value, const std::string& path) {
    // Depth-first with an explicit stack of (container, position); the path is spelt out from
    // the stack only when a non-finite number is found.
    struct Frame {
        const json* node;
        json::const_iterator it;
        std::size_t index;
    };
    auto bad = [](const json& v) { return v.is_number_float() && !std::isfinite(v.get<double>()); };
    if (bad(value)) return path;
    if (!value.is_structured()) return std::nullopt;
    std::vector<Frame> stack{{&value, value.cbegin(), 0}};
    while (!stack.empty()) {
        Frame& f = stack.back();
        if (f.it == f.node->cend()) {
            stack.pop_back();
            if (!stack.empty()) {
                ++stack.back().it;
                ++stack.back().index;
            }
            continue;
        }
        const json& child = *f.it;
        if (bad(child)) {
            std::string p = path;
            for (const Frame& g : stack) {
                if (g.node->is_object())
                    p += (p.empty() ? "" : ".") + g.it.key();
                else
                    p += "[" + std::to_string(g.index) + "]";
            }
            return p;
        }
        if (child.is_structured() && !child.empty()) {
            stack.push_back({&child, child.cbegin(), 0});
            continue;
        }
        ++f.it;
        ++f.index;
    }
    return std::nullopt;
}

std::size_t json_nesting_depth(std::string_view text, std::size_t limit) {
    std::size_t depth = 0, deepest = 0;
    bool in_string = false, escaped = false;
    for (const char c : text) {
        if (in_string) {
            if (escaped)
                escaped = false;
            else if (c == '\\')
                escaped = true;
            else if (c == '"')
                in_string = false;
            continue;
        }
        if (c == '"')
            in_string = true;
        else if (c == '[' || c == '{') {
            deepest = std::max(deepest, ++depth);
            if (deepest > limit) return deepest;
        } else if ((c == ']' || c == '}') && depth > 0)
            --depth;
    }
    return deepest;
}

void send_json(httplib::Response& res, int status, const json& body) {
    res.status = status;
    res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, const HttpError& e) {
    if (e.retry_after_s) res.set_header("Retry-After", std::to_string(*e.retry_after_s));
    if (e.status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"agad\"");
    send_json(res, e.status, error_document(e.code, e.message, e.field));
}

const char* status_reason_code(int status) {
    switch (status) {
        case 400:
            return "bad_request";
        case 401:
            return "unauthorized";
        case 404:
            return "not_found";
        case 405:
            return "method_not_allowed";
        case 408:
            return "request_timeout";
        case 413:
            return "payload_too_large";
        case 414:
            return "uri_too_long";
        case 416:
            return "range_not_satisfiable";
        default:
            return status >= 500 ? "internal_error" : "error";
    }
}

// A request that came with a body the handler did not read (answered before routing).
bool has_body(const httplib::Request& req) {
    const std::string cl = req.get_header_value("Content-Length");
    return (!cl.empty() && cl != "0") || req.has_header("Transfer-Encoding");
}

std::optional<std::string> param(const httplib::Request& req, const char* key) {
    if (!req.has_param(key)) return std::nullopt;
    return req.get_param_value(key);
}

int limit_param(const httplib::Request& req, int max) {
    const auto v = param(req, "limit");
    if (!v) return std::min(100, max);
    try {
        std::size_t used = 0;
        const long n = std::stol(*v, &used);
        if (used == v->size() && n >= 1 && n <= max) return static_cast<int>(n);
    } catch (const std::exception&) {
    }
    throw HttpError{400, "invalid_parameter",
                    "'limit' must be an integer in [1, " + std::to_string(max) + "]", "limit", std::nullopt};
}

json optional_time(const std::optional<long long>& ms) { return ms ? json(iso8601_ms(*ms)) : json(nullptr); }

}  // namespace aga::server
