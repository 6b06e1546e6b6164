#pragma once
// Internal: what a Reader notes for the schema generator (aga/api/schema.hpp). Only
// spec_reader.cpp, registry.cpp and schema.cpp use it.

#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "aga/api/schema.hpp"
#include "aga/api/spec_reader.hpp"

namespace aga::api {

// One read of one key: the JSON type the reader demanded ("any" when it only took the raw value)
// and what it checked.
struct KeyNote {
    std::string type;                  // number, integer, boolean, string, object, array, any
    std::optional<Range> range;        // numbers, and array items
    std::vector<std::string> choices;  // strings read with choice()
    std::optional<json> fallback;      // the default used when absent
    std::optional<std::size_t> min_items, max_items;
    bool required = false;
};

class SchemaTrace {
public:
    // A Reader was made on object `obj` at `path`.
    void visit(const void* obj, const std::string& path);
    void note(const void* obj, const std::string& path, const std::string& key, KeyNote n);
    void close(const void* obj, const std::string& path, std::vector<std::string> known);
    // Folds the current validation's visits into the record (a rejected seed: discards them).
    void end_run(bool accepted);

    json schema_of(const std::string& path) const;

private:
    struct Visit {
        std::map<std::string, KeyNote> keys;
        std::optional<std::vector<std::string>> known;
    };
    struct Prop {
        std::set<std::string> types;
        std::optional<Range> range;
        std::set<std::string> choices;
        std::optional<json> fallback;
        bool fallback_conflict = false;
        std::optional<std::size_t> min_items, max_items;
        std::size_t required_visits = 0;
        std::size_t seen_visits = 0;
    };
    struct Node {
        std::size_t visits = 0;
        std::size_t closed_visits = 0;
        std::set<std::string> known;
        std::map<std::string, Prop> props;
    };
    std::map<std::pair<std::string, const void*>, Visit> m_run;
    std::map<std::string, Node> m_nodes;
};

}  // namespace aga::api
