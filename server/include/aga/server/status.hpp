#pragma once
// The states of a job and of a task (one case of a fanned-out job), and their names: the names
// are what the jobs and tasks tables' status columns hold and what the API's documents carry
// (docs/api.md, "status"), written once, in status.cpp.
#include <iosfwd>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>

namespace aga::server {

// queued -> running -> succeeded | failed | cancelled; running -> queued again when a lease
// expires or the host shuts down. A task is never cancelled itself: its job is.
enum class Status { queued, running, succeeded, failed, cancelled };

// The stored and wire name ("queued", ...).
std::string_view name_of(Status s);
std::string to_string(Status s);
// nullopt for a name that is not a status.
std::optional<Status> parse_status(std::string_view name);
// As parse_status, for a name read back from the store: an unknown one is a StoreError.
Status stored_status(std::string_view name);

inline bool is_finished(Status s) {
    return s == Status::succeeded || s == Status::failed || s == Status::cancelled;
}

// A status equals its name, so a record reads as its document does (`rec.status == "queued"`).
bool operator==(Status s, std::string_view name);
std::ostream& operator<<(std::ostream& os, Status s);
// JSON carries the name (nlohmann's ADL hooks).
void to_json(nlohmann::json& j, Status s);
void from_json(const nlohmann::json& j, Status& s);

}  // namespace aga::server
