#pragma once
#include <array>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace aga_test {

inline std::string kernel(const std::string& name) {
    return std::string(AGA_TEST_DATA_DIR) + "/kernels/" + name;
}

struct ReferenceState {
    std::size_t segment = 0;  // index in the file
    int center = 0, target = 0;
    double et = 0;
    std::array<double, 6> state{};  // km, km/s
};

/// Runs tests/ephemeris/jplephem_reference.py (python3-jplephem) on `file`; empty on failure.
inline std::vector<ReferenceState> jplephem_reference(const std::string& file, int count,
                                                      std::string& error) {
    const std::string cmd = std::string(AGA_PYTHON3) + " '" + AGA_JPLEPHEM_SCRIPT + "' '" + file + "' " +
                            std::to_string(count) + " 2>&1";
    std::vector<ReferenceState> out;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) {
        error = "cannot run " + cmd;
        return out;
    }
    std::string text;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) text += buf;
    const int rc = ::pclose(p);
    if (rc != 0) {
        error = "'" + cmd + "' failed: " + text.substr(0, 2000);
        return {};
    }
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        ReferenceState r;
        ls >> r.segment >> r.center >> r.target >> r.et;
        for (double& v : r.state) ls >> v;
        if (!ls) {
            error = "bad reference line: " + line;
            return {};
        }
        out.push_back(r);
    }
    if (out.empty()) error = "no reference output from " + cmd;
    return out;
}

}  // namespace aga_test
