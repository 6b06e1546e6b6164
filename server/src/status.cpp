#include "aga/server/status.hpp"

#include <array>
#include <nlohmann/json.hpp>
#include <ostream>
#include <utility>

#include "aga/server/store.hpp"

namespace aga::server {

namespace {

// The one mapping between the states and their names (docs/api.md).
constexpr std::array<std::pair<Status, std::string_view>, 5> k_names{{{Status::queued, "queued"},
                                                                      {Status::running, "running"},
                                                                      {Status::succeeded, "succeeded"},
                                                                      {Status::failed, "failed"},
                                                                      {Status::cancelled, "cancelled"}}};

}  // namespace

std::string_view name_of(Status s) {
    for (const auto& [status, name] : k_names)
        if (status == s) return name;
    return "unknown";
}

std::string to_string(Status s) { return std::string(name_of(s)); }

std::optional<Status> parse_status(std::string_view name) {
    for (const auto& [status, n] : k_names)
        if (n == name) return status;
    return std::nullopt;
}

Status stored_status(std::string_view name) {
    if (const auto s = parse_status(name)) return *s;
    throw StoreError("the store holds an unknown status '" + std::string(name) + "'");
}

bool operator==(Status s, std::string_view name) { return name_of(s) == name; }

std::ostream& operator<<(std::ostream& os, Status s) { return os << name_of(s); }

void to_json(nlohmann::json& j, Status s) { j = std::string(name_of(s)); }

void from_json(const nlohmann::json& j, Status& s) {
    const auto parsed = parse_status(j.get<std::string>());
    if (!parsed) throw std::invalid_argument("unknown status '" + j.get<std::string>() + "'");
    s = *parsed;
}

}  // namespace aga::server
