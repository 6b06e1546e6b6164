#pragma once
// Reading a JSON spec into settings with field paths in every error: each Reader wraps one
// object at a dotted path, rejects unknown keys, and checks types and ranges. A Reader carries the
// validation's context (context.hpp); the Readers it makes share it.

#include <array>
#include <initializer_list>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "aga/api/context.hpp"
#include "aga/api/job.hpp"

namespace aga::api {

struct Range {
    double min = -std::numeric_limits<double>::infinity();
    double max = std::numeric_limits<double>::infinity();
    bool min_inclusive = true;
    bool max_inclusive = true;
    static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), false, true}; }
    static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), true, true}; }
    static Range closed(double a, double b) { return {a, b, true, true}; }
    std::string describe() const;
    bool contains(double v) const;
};

class Reader {
public:
    // `obj` and `ctx` must outlive the reader. Throws when obj is not an object.
    Reader(const json& obj, std::string path, const ValidationContext& ctx);

    const std::string& path() const { return m_path; }
    const ValidationContext& context() const { return *m_ctx; }
    // A reader of another object in the same validation (a key read as raw JSON first).
    Reader reader(const json& obj, std::string path) const { return Reader(obj, std::move(path), *m_ctx); }
    std::string field(const std::string& key) const { return m_path.empty() ? key : m_path + "." + key; }
    bool has(const std::string& key) const;
    const json& raw(const std::string& key) const;  // throws "missing" when absent

    double number(const std::string& key, Range r = {}) const;  // required
    double number(const std::string& key, double fallback, Range r = {}) const;
    std::optional<double> optional_number(const std::string& key, Range r = {}) const;
    // A whole number (counts, seeds): a fraction is an error naming the field.
    std::size_t whole(const std::string& key, double fallback, Range r = {}) const;
    // [lowest, highest], each in `each`; inverted (or, when `strict`, equal) ends are an error.
    std::optional<std::array<double, 2>> interval(const std::string& key, Range each,
                                                  bool strict = true) const;
    bool boolean(const std::string& key, bool fallback) const;
    std::string string(const std::string& key) const;
    std::string string(const std::string& key, const std::string& fallback) const;
    std::string choice(const std::string& key, const std::string& fallback,
                       const std::vector<std::string>& allowed) const;
    std::vector<double> numbers(const std::string& key, std::size_t min_size = 0, Range r = {}) const;
    Reader object(const std::string& key) const;  // required nested object
    std::optional<Reader> optional_object(const std::string& key) const;

    // Call after reading: any key not in `known` is an error naming it.
    void allow_only(std::initializer_list<const char*> known) const;

    [[noreturn]] void fail(const std::string& key, const std::string& message) const;

private:
    const json* m_obj;
    std::string m_path;
    const ValidationContext* m_ctx;
    // Calls of this reader in progress: only the outermost notes its key for the schema, so that
    // whole() -> number() notes "integer", not also "number".
    mutable int m_depth = 0;
    friend class ReaderCall;
};

}  // namespace aga::api
