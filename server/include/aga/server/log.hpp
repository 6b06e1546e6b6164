#pragma once
// One JSON object per line on stderr, so logs can be grepped and parsed alike.
#include <nlohmann/json.hpp>

namespace aga::server {

// Adds "ts" (ISO 8601 UTC) and "event" and writes the line atomically with respect to other
// log lines.
void log_event(const std::string& event, nlohmann::json fields = nlohmann::json::object());

// Milliseconds since the Unix epoch, and its ISO 8601 UTC rendering ("...T...Z").
long long now_ms();
std::string iso8601_ms(long long ms);

}  // namespace aga::server
