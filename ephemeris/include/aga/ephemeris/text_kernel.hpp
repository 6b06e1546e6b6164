#pragma once
// Text kernels after NAIF's "Kernel Required Reading": \begindata / \begintext blocks,
// assignments NAME = VALUE and NAME += VALUE, scalars or parenthesised arrays of numbers
// (Fortran D exponents allowed), quoted strings ('' is a quote) or @calendar dates (stored as
// seconds past J2000 without leap seconds, as SPICE does).
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace aga::ephemeris {

struct PoolValue {
    std::vector<double> numbers;
    std::vector<std::string> strings;
    bool is_string() const { return !strings.empty(); }
};

class KernelPool {
public:
    /// Reads a text kernel file (throws KernelFormatError naming the file and line).
    void load_file(const std::string& path);
    /// Parses kernel text; `origin` names it in error messages.
    void load_text(const std::string& text, const std::string& origin);

    const PoolValue* find(const std::string& name) const;
    bool has(const std::string& name) const { return find(name) != nullptr; }
    /// Numeric values of a variable (empty if absent; throws if it holds strings).
    std::vector<double> numbers(const std::string& name) const;
    std::optional<double> number(const std::string& name) const;
    std::vector<std::string> strings(const std::string& name) const;
    /// Names of all variables starting with `prefix`.
    std::vector<std::string> names_with_prefix(const std::string& prefix) const;
    const std::map<std::string, PoolValue>& variables() const { return m_vars; }

private:
    std::map<std::string, PoolValue> m_vars;
};

/// Is the file a text kernel (starts with "KPL/" or contains \begindata)?
bool looks_like_text_kernel(const std::string& path);

}  // namespace aga::ephemeris
