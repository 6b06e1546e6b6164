#include "aga/api/spec_reader.hpp"

#include <cmath>
#include <sstream>

#include "schema_trace.hpp"

namespace aga::api {

namespace {
std::string fmt(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
}
const char* type_name(const json& j) { return j.type_name(); }

KeyNote key_note(std::string type, bool required, std::optional<Range> r = std::nullopt) {
    KeyNote n;
    n.type = std::move(type);
    n.required = required;
    n.range = r;
    return n;
}
}  // namespace

// One call of a Reader method: the schema trace to note into when it is the outermost.
class ReaderCall {
public:
    explicit ReaderCall(const Reader& r) : m_r(r) { ++m_r.m_depth; }
    ~ReaderCall() { --m_r.m_depth; }
    ReaderCall(const ReaderCall&) = delete;
    ReaderCall& operator=(const ReaderCall&) = delete;
    SchemaTrace* trace() const { return m_r.m_depth == 1 ? m_r.m_ctx->schema_trace : nullptr; }

private:
    const Reader& m_r;
};

std::string Range::describe() const {
    const bool lo = std::isfinite(min), hi = std::isfinite(max);
    if (lo && hi)
        return std::string(min_inclusive ? "[" : "(") + fmt(min) + ", " + fmt(max) +
               (max_inclusive ? "]" : ")");
    if (lo) return std::string(min_inclusive ? ">= " : "> ") + fmt(min);
    if (hi) return std::string(max_inclusive ? "<= " : "< ") + fmt(max);
    return "any finite number";
}

bool Range::contains(double v) const {
    if (!std::isfinite(v)) return false;
    if (min_inclusive ? v < min : v <= min) return false;
    if (max_inclusive ? v > max : v >= max) return false;
    return true;
}

Reader::Reader(const json& obj, std::string path, const ValidationContext& ctx)
    : m_obj(&obj), m_path(std::move(path)), m_ctx(&ctx) {
    if (!obj.is_object())
        throw ValidationError(m_path, "'" + m_path + "' must be an object, got " + type_name(obj));
    if (auto* t = ctx.schema_trace) t->visit(m_obj, m_path);
}

bool Reader::has(const std::string& key) const { return m_obj->contains(key) && !(*m_obj)[key].is_null(); }

const json& Reader::raw(const std::string& key) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) t->note(m_obj, m_path, key, key_note("any", false));
    if (!has(key)) fail(key, "missing required key '" + field(key) + "'");
    return (*m_obj)[key];
}

void Reader::fail(const std::string& key, const std::string& message) const {
    throw ValidationError(field(key), message);
}

double Reader::number(const std::string& key, Range r) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) t->note(m_obj, m_path, key, key_note("number", true, r));
    const json& v = raw(key);
    if (!v.is_number())
        fail(key, "'" + field(key) + "' must be a number " + r.describe() + ", got " + type_name(v));
    const double d = v.get<double>();
    if (!r.contains(d))
        fail(key, "'" + field(key) + "' = " + fmt(d) + " is out of range; allowed: " + r.describe());
    return d;
}

double Reader::number(const std::string& key, double fallback, Range r) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("number", false, r);
        n.fallback = fallback;
        t->note(m_obj, m_path, key, std::move(n));
    }
    return has(key) ? number(key, r) : fallback;
}

std::optional<double> Reader::optional_number(const std::string& key, Range r) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) t->note(m_obj, m_path, key, key_note("number", false, r));
    if (!has(key)) return std::nullopt;
    return number(key, r);
}

std::size_t Reader::whole(const std::string& key, double fallback, Range r) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("integer", false, r);
        n.fallback = fallback;
        t->note(m_obj, m_path, key, std::move(n));
    }
    const double v = number(key, fallback, r);
    if (v != std::floor(v)) fail(key, "'" + field(key) + "' must be a whole number, got " + fmt(v));
    return static_cast<std::size_t>(v);
}

std::optional<std::array<double, 2>> Reader::interval(const std::string& key, Range each, bool strict) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("array", false, each);
        n.min_items = n.max_items = 2;
        t->note(m_obj, m_path, key, std::move(n));
    }
    if (!has(key)) return std::nullopt;
    const auto v = numbers(key, 2, each);
    if (v.size() != 2) fail(key, "'" + field(key) + "' must be [lowest, highest], each " + each.describe());
    if (strict ? !(v[0] < v[1]) : !(v[0] <= v[1]))
        fail(key, "'" + field(key) + "' = [" + fmt(v[0]) + ", " + fmt(v[1]) +
                      "] is inverted: give [lowest, highest] with lowest " + (strict ? "<" : "<=") +
                      " highest");
    return std::array<double, 2>{v[0], v[1]};
}

bool Reader::boolean(const std::string& key, bool fallback) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("boolean", false);
        n.fallback = fallback;
        t->note(m_obj, m_path, key, std::move(n));
    }
    if (!has(key)) return fallback;
    const json& v = (*m_obj)[key];
    if (!v.is_boolean()) fail(key, "'" + field(key) + "' must be true or false, got " + type_name(v));
    return v.get<bool>();
}

std::string Reader::string(const std::string& key) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) t->note(m_obj, m_path, key, key_note("string", true));
    const json& v = raw(key);
    if (!v.is_string()) fail(key, "'" + field(key) + "' must be a string, got " + type_name(v));
    return v.get<std::string>();
}

std::string Reader::string(const std::string& key, const std::string& fallback) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("string", false);
        n.fallback = fallback;
        t->note(m_obj, m_path, key, std::move(n));
    }
    return has(key) ? string(key) : fallback;
}

std::string Reader::choice(const std::string& key, const std::string& fallback,
                           const std::vector<std::string>& allowed) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("string", false);
        n.fallback = fallback;
        n.choices = allowed;
        t->note(m_obj, m_path, key, std::move(n));
    }
    const std::string v = string(key, fallback);
    for (const auto& a : allowed)
        if (a == v) return v;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    fail(key, "'" + field(key) + "' = '" + v + "' is not one of: " + list);
}

std::vector<double> Reader::numbers(const std::string& key, std::size_t min_size, Range r) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) {
        KeyNote n = key_note("array", true, r);
        n.min_items = min_size;
        t->note(m_obj, m_path, key, std::move(n));
    }
    const json& v = raw(key);
    if (!v.is_array()) fail(key, "'" + field(key) + "' must be an array of numbers, got " + type_name(v));
    if (v.size() < min_size)
        fail(key, "'" + field(key) + "' needs at least " + std::to_string(min_size) + " values");
    std::vector<double> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string f = field(key) + "[" + std::to_string(i) + "]";
        if (!v[i].is_number())
            throw ValidationError(f, "'" + f + "' must be a number, got " + type_name(v[i]));
        const double d = v[i].get<double>();
        if (!r.contains(d))
            throw ValidationError(f,
                                  "'" + f + "' = " + fmt(d) + " is out of range; allowed: " + r.describe());
        out.push_back(d);
    }
    return out;
}

Reader Reader::object(const std::string& key) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) t->note(m_obj, m_path, key, key_note("object", true));
    return Reader(raw(key), field(key), *m_ctx);
}

std::optional<Reader> Reader::optional_object(const std::string& key) const {
    const ReaderCall o(*this);
    if (auto* t = o.trace()) t->note(m_obj, m_path, key, key_note("object", false));
    if (!has(key)) return std::nullopt;
    return Reader(raw(key), field(key), *m_ctx);
}

void Reader::allow_only(std::initializer_list<const char*> known) const {
    if (auto* t = m_ctx->schema_trace)
        t->close(m_obj, m_path, std::vector<std::string>(known.begin(), known.end()));
    for (auto it = m_obj->begin(); it != m_obj->end(); ++it) {
        bool ok = false;
        for (const char* k : known) ok = ok || it.key() == k;
        if (!ok) {
            std::string list;
            for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
            fail(it.key(), "unknown key '" + field(it.key()) + "'; allowed keys: " + list);
        }
    }
}

}  // namespace aga::api
