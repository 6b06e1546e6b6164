#include <cstdio>
#include <regex>
#include <set>

#include "service_impl.hpp"

namespace aga::server {

namespace {

// /v1/results cursors: "r" and the last row's submission order in hex. Opaque to clients (the
// form may change); only a cursor this daemon wrote is accepted.
std::string make_cursor(long long seq) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "r%llx", static_cast<unsigned long long>(seq));
    return buf;
}

long long parse_cursor(const std::string& c) {
    const bool ok = c.size() >= 2 && c.size() <= 17 && c[0] == 'r' &&
                    c.find_first_not_of("0123456789abcdef", 1) == std::string::npos;
    if (!ok)
        throw HttpError{400, "invalid_parameter",
                        "'cursor' is not a cursor from a previous page's next_cursor", "cursor",
                        std::nullopt};
    return static_cast<long long>(std::stoull(c.substr(1), nullptr, 16) & 0x7fffffffffffffffULL);
}

// inputs=initial_state.velocity_mps,vehicle.mass_kg: dotted spec paths (array items by index).
std::vector<std::vector<std::string>> parse_inputs(const std::optional<std::string>& text) {
    std::vector<std::vector<std::string>> out;
    if (!text) return out;
    static const std::regex path(R"([A-Za-z0-9_]{1,64}(\.[A-Za-z0-9_]{1,64}){0,15})");
    std::size_t start = 0;
    while (start <= text->size()) {
        const std::size_t end = std::min(text->find(',', start), text->size());
        const std::string item = text->substr(start, end - start);
        if (!std::regex_match(item, path) || out.size() >= 32)
            throw HttpError{400, "invalid_parameter",
                            "'inputs' must be at most 32 comma-separated dotted spec paths (letters, digits, "
                            "'_'), e.g. initial_state.velocity_mps; got '" +
                                item + "'",
                            "inputs", std::nullopt};
        std::vector<std::string> parts;
        std::size_t s = 0;
        while (true) {
            const std::size_t dot = item.find('.', s);
            parts.push_back(item.substr(s, dot == std::string::npos ? std::string::npos : dot - s));
            if (dot == std::string::npos) break;
            s = dot + 1;
        }
        out.push_back(std::move(parts));
        start = end + 1;
    }
    return out;
}

}  // namespace

void Service::Impl::add_results_route() {
    route("GET", "/v1/results", "/v1/results", [this](auto& req, auto& res, auto&) {
        // A misspelt filter must not silently widen the answer.
        static const std::set<std::string> known = {
            "type", "body", "name", "name_prefix", "exit_reason", "outcome", "limit", "cursor", "inputs"};
        for (const auto& [key, value] : req.params)
            if (!known.count(key))
                throw HttpError{400, "invalid_parameter",
                                "unknown query parameter '" + key +
                                    "'; /v1/results takes type, body, name, name_prefix, exit_reason, "
                                    "outcome, limit, cursor, inputs",
                                key, std::nullopt};
        ResultFilter f;
        f.type = param(req, "type");
        f.body = param(req, "body");
        f.name = param(req, "name");
        f.name_prefix = param(req, "name_prefix");
        f.exit_reason = param(req, "exit_reason");
        f.outcome = param(req, "outcome");
        f.limit = limit_param(req, 1000);
        if (const auto c = param(req, "cursor")) f.before_seq = parse_cursor(*c);
        const std::vector<std::vector<std::string>> inputs = parse_inputs(param(req, "inputs"));
        json out = json::array();
        const auto rows = store.results(f);
        for (const auto& r : rows) {
            json row = {{"id", r.job_id},
                        {"type", r.type},
                        {"name", r.name ? json(*r.name) : json(nullptr)},
                        {"body", r.body ? json(*r.body) : json(nullptr)},
                        {"finished_at", iso8601_ms(r.finished_at_ms)}};
            for (auto it = r.columns.begin(); it != r.columns.end(); ++it) row[it.key()] = it.value();
            row["outcome"] = r.outcome ? json(*r.outcome) : json(nullptr);
            row["summary"] = r.summary;
            if (!inputs.empty()) {
                // The spec values a pipeline varied, from the job as it was validated.
                json in = json::object();
                const auto rec = store.get(r.job_id);
                for (const auto& path : inputs) {
                    const json* v = rec && rec->job.contains("spec") ? &rec->job["spec"] : nullptr;
                    for (const auto& part : path) {
                        if (!v) break;
                        if (v->is_object() && v->contains(part)) {
                            v = &(*v)[part];
                        } else if (v->is_array() && !part.empty() &&
                                   part.find_first_not_of("0123456789") == std::string::npos &&
                                   part.size() < 7 && std::stoul(part) < v->size()) {
                            v = &(*v)[std::stoul(part)];
                        } else {
                            v = nullptr;
                        }
                    }
                    std::string key;
                    for (const auto& part : path) key += (key.empty() ? "" : ".") + part;
                    in[key] = v ? *v : json(nullptr);
                }
                row["inputs"] = std::move(in);
            }
            out.push_back(std::move(row));
        }
        // A full page has a next one (perhaps empty); the cursor is opaque to clients.
        json next = rows.size() == static_cast<std::size_t>(f.limit) && !rows.empty()
                        ? json(make_cursor(rows.back().seq))
                        : json(nullptr);
        send_json(res, 200, {{"results", out}, {"next_cursor", next}});
    });
}

}  // namespace aga::server
