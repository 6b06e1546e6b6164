#include "aga/ephemeris/text_kernel.hpp"

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/time_scales.hpp"

namespace aga::ephemeris {

namespace {

constexpr std::size_t max_text_kernel_bytes = 64u << 20;  // a text kernel larger than this is not one

class Parser {
public:
    Parser(const std::string& text, const std::string& origin, std::map<std::string, PoolValue>& vars)
        : m_text(text), m_origin(origin), m_vars(vars) {}

    void run() {
        // Split into lines; only lines between \begindata and \begintext are data (Kernel RR,
        // "Text Kernel Format"). Data lines are concatenated so values may span lines.
        std::string data;
        std::vector<int> line_of;  // line number of each character of `data`
        bool in_data = false;
        std::istringstream in(m_text);
        std::string line;
        int n = 0;
        while (std::getline(in, line)) {
            ++n;
            if (!line.empty() && line.back() == '\r') line.pop_back();
            std::string t = line;
            t.erase(0, t.find_first_not_of(" \t"));
            while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.pop_back();
            if (t == "\\begindata") {
                in_data = true;
                continue;
            }
            if (t == "\\begintext") {
                in_data = false;
                continue;
            }
            if (!in_data) continue;
            for (char c : line) {
                data.push_back(c == '\t' ? ' ' : c);
                line_of.push_back(n);
            }
            data.push_back('\n');
            line_of.push_back(n);
        }
        m_data = &data;
        m_lines = &line_of;
        m_pos = 0;
        parse_assignments();
    }

private:
    [[noreturn]] void fail(const std::string& what) const {
        int ln = (m_lines && !m_lines->empty()) ? (*m_lines)[std::min(m_pos, m_lines->size() - 1)] : 0;
        throw KernelFormatError("text kernel '" + m_origin + "', line " + std::to_string(ln) + ": " + what);
    }
    void skip_blank() {
        while (m_pos < m_data->size() &&
               (std::isspace(static_cast<unsigned char>((*m_data)[m_pos])) || (*m_data)[m_pos] == ','))
            ++m_pos;
    }
    bool at_end() const { return m_pos >= m_data->size(); }
    char peek() const { return (*m_data)[m_pos]; }

    void parse_assignments() {
        for (;;) {
            skip_blank();
            if (at_end()) return;
            std::string name;
            while (!at_end()) {
                char c = peek();
                if (std::isspace(static_cast<unsigned char>(c)) || c == '=' || c == '(' || c == ')' ||
                    c == '\'')
                    break;
                if (c == '+' && m_pos + 1 < m_data->size() && (*m_data)[m_pos + 1] == '=') break;
                name.push_back(c);
                ++m_pos;
            }
            if (name.empty()) fail("expected a variable name");
            if (name.size() > 32) fail("variable name '" + name + "' longer than 32 characters");
            skip_blank();
            bool append = false;
            if (!at_end() && peek() == '+') {
                append = true;
                ++m_pos;
            }
            if (at_end() || peek() != '=') fail("expected '=' or '+=' after '" + name + "'");
            ++m_pos;
            PoolValue value = parse_value(name);
            PoolValue& dst = m_vars[name];
            if (!append) dst = PoolValue{};
            if ((value.is_string() && !dst.numbers.empty()) || (!value.is_string() && !dst.strings.empty()))
                fail("variable '" + name + "' mixes strings and numbers");
            dst.numbers.insert(dst.numbers.end(), value.numbers.begin(), value.numbers.end());
            dst.strings.insert(dst.strings.end(), value.strings.begin(), value.strings.end());
        }
    }

    PoolValue parse_value(const std::string& name) {
        PoolValue v;
        skip_blank();
        if (at_end()) fail("missing value for '" + name + "'");
        if (peek() == '(') {
            ++m_pos;
            for (;;) {
                skip_blank();
                if (at_end()) fail("unterminated '(' in the value of '" + name + "'");
                if (peek() == ')') {
                    ++m_pos;
                    break;
                }
                parse_item(name, v);
            }
        } else {
            parse_item(name, v);
        }
        if (!v.numbers.empty() && !v.strings.empty())
            fail("variable '" + name + "' mixes strings and numbers");
        return v;
    }

    void parse_item(const std::string& name, PoolValue& v) {
        char c = peek();
        if (c == '\'') {
            ++m_pos;
            std::string s;
            for (;;) {
                if (at_end() || peek() == '\n') fail("unterminated string in the value of '" + name + "'");
                char d = peek();
                ++m_pos;
                if (d == '\'') {
                    if (!at_end() && peek() == '\'') {
                        s.push_back('\'');
                        ++m_pos;
                        continue;
                    }
                    break;
                }
                s.push_back(d);
            }
            v.strings.push_back(s);
            return;
        }
        std::string tok;
        while (!at_end()) {
            char d = peek();
            if (std::isspace(static_cast<unsigned char>(d)) || d == ',' || d == ')' || d == '(' || d == '\'')
                break;
            tok.push_back(d);
            ++m_pos;
        }
        if (tok.empty())
            fail("unexpected character '" + std::string(1, c) + "' in the value of '" + name + "'");
        if (tok[0] == '@') {
            try {
                v.numbers.push_back(calendar_to_j2000_seconds(parse_calendar(tok.substr(1))));
            } catch (const InvalidInputError& e) {
                fail("bad date '" + tok + "' in '" + name + "': " + e.what());
            }
            return;
        }
        std::string num = tok;
        for (char& d : num)
            if (d == 'D' || d == 'd') d = 'E';
        char* end = nullptr;
        const double x = std::strtod(num.c_str(), &end);
        if (end == num.c_str() || *end != '\0')
            fail("bad number '" + tok + "' in the value of '" + name + "'");
        v.numbers.push_back(x);
    }

    const std::string& m_text;
    const std::string& m_origin;
    std::map<std::string, PoolValue>& m_vars;
    const std::string* m_data = nullptr;
    const std::vector<int>* m_lines = nullptr;
    std::size_t m_pos = 0;
};

// Opening a FIFO blocks and a device never ends: only regular files are read.
bool regular_file(const std::string& path) {
    std::error_code ec;
    return std::filesystem::is_regular_file(path, ec);
}

std::string read_text_file(const std::string& path) {
    if (!regular_file(path)) throw KernelFormatError("text kernel '" + path + "': not a regular file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw KernelFormatError("text kernel '" + path + "': cannot open");
    in.seekg(0, std::ios::end);
    const auto size = static_cast<std::size_t>(in.tellg());
    if (size > max_text_kernel_bytes)
        throw KernelFormatError("text kernel '" + path + "': too large to be a text kernel");
    in.seekg(0);
    std::string s(size, '\0');
    in.read(s.data(), static_cast<std::streamsize>(size));
    return s;
}

}  // namespace

void KernelPool::load_file(const std::string& path) { load_text(read_text_file(path), path); }

void KernelPool::load_text(const std::string& text, const std::string& origin) {
    // Parse into a copy so a bad kernel leaves the pool unchanged.
    std::map<std::string, PoolValue> vars = m_vars;
    Parser(text, origin, vars).run();
    m_vars.swap(vars);
}

const PoolValue* KernelPool::find(const std::string& name) const {
    auto it = m_vars.find(name);
    return it == m_vars.end() ? nullptr : &it->second;
}

std::vector<double> KernelPool::numbers(const std::string& name) const {
    const PoolValue* v = find(name);
    if (!v) return {};
    if (v->is_string())
        throw KernelFormatError("kernel variable '" + name + "' holds strings, numbers expected");
    return v->numbers;
}

std::optional<double> KernelPool::number(const std::string& name) const {
    auto v = numbers(name);
    if (v.empty()) return std::nullopt;
    return v[0];
}

std::vector<std::string> KernelPool::strings(const std::string& name) const {
    const PoolValue* v = find(name);
    if (!v) return {};
    if (!v->is_string() && !v->numbers.empty())
        throw KernelFormatError("kernel variable '" + name + "' holds numbers, strings expected");
    return v->strings;
}

std::vector<std::string> KernelPool::names_with_prefix(const std::string& prefix) const {
    std::vector<std::string> out;
    for (auto it = m_vars.lower_bound(prefix); it != m_vars.end() && it->first.rfind(prefix, 0) == 0; ++it)
        out.push_back(it->first);
    return out;
}

bool looks_like_text_kernel(const std::string& path) {
    if (!regular_file(path)) return false;
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    char head[8] = {};
    in.read(head, 8);
    const std::string h(head, static_cast<std::size_t>(in.gcount()));
    if (h.rfind("KPL/", 0) == 0) return true;
    if (h.rfind("DAF/", 0) == 0 || h.rfind("NAIF/DAF", 0) == 0 || h.rfind("DAS/", 0) == 0) return false;
    // No KPL/ header: look for \begindata in the first megabyte only (never read a big binary whole).
    in.clear();
    in.seekg(0);
    std::string content(1u << 20, '\0');
    in.read(content.data(), static_cast<std::streamsize>(content.size()));
    content.resize(static_cast<std::size_t>(in.gcount()));
    return content.find("\\begindata") != std::string::npos;
}

}  // namespace aga::ephemeris
