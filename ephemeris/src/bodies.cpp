#include "aga/ephemeris/bodies.hpp"

#include <cctype>
#include <charconv>
#include <utility>

namespace aga::ephemeris {

namespace {

// NAIF IDs Required Reading: first name of an id is the canonical one.
const std::vector<std::pair<int, const char*>>& table() {
    static const std::vector<std::pair<int, const char*>> t = {
        {0, "SOLAR SYSTEM BARYCENTER"},
        {0, "SSB"},
        {0, "SOLAR_SYSTEM_BARYCENTER"},
        {1, "MERCURY BARYCENTER"},
        {2, "VENUS BARYCENTER"},
        {3, "EARTH BARYCENTER"},
        {3, "EMB"},
        {3, "EARTH MOON BARYCENTER"},
        {3, "EARTH-MOON BARYCENTER"},
        {4, "MARS BARYCENTER"},
        {5, "JUPITER BARYCENTER"},
        {6, "SATURN BARYCENTER"},
        {7, "URANUS BARYCENTER"},
        {8, "NEPTUNE BARYCENTER"},
        {9, "PLUTO BARYCENTER"},
        {10, "SUN"},
        {199, "MERCURY"},
        {299, "VENUS"},
        {399, "EARTH"},
        {301, "MOON"},
        {499, "MARS"},
        {401, "PHOBOS"},
        {402, "DEIMOS"},
        {599, "JUPITER"},
        {501, "IO"},
        {502, "EUROPA"},
        {503, "GANYMEDE"},
        {504, "CALLISTO"},
        {505, "AMALTHEA"},
        {699, "SATURN"},
        {601, "MIMAS"},
        {602, "ENCELADUS"},
        {603, "TETHYS"},
        {604, "DIONE"},
        {605, "RHEA"},
        {606, "TITAN"},
        {607, "HYPERION"},
        {608, "IAPETUS"},
        {609, "PHOEBE"},
        {799, "URANUS"},
        {701, "ARIEL"},
        {702, "UMBRIEL"},
        {703, "TITANIA"},
        {704, "OBERON"},
        {705, "MIRANDA"},
        {899, "NEPTUNE"},
        {801, "TRITON"},
        {802, "NEREID"},
        {999, "PLUTO"},
        {901, "CHARON"},
        {-74, "MARS RECONNAISSANCE ORBITER"},
        {-74, "MRO"},
        {-74, "MARS RECON ORBITER"},
        {-82, "CASSINI"},
        {-82, "CAS"},
        {-226, "ROSETTA"},
        {-55, "ULYSSES"},
        {-41, "MARS EXPRESS"},
        {-41, "MEX"},
    };
    return t;
}

}  // namespace

std::string normalise_body_name(const std::string& name) {
    std::string out;
    bool blank = false;
    for (char c : name) {
        if (c == '_' || std::isspace(static_cast<unsigned char>(c))) {
            blank = !out.empty();
            continue;
        }
        if (blank) out.push_back(' ');
        blank = false;
        out.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
    }
    return out;
}

std::optional<std::string> builtin_body_name(int id) {
    for (const auto& [i, n] : table())
        if (i == id) return std::string(n);
    return std::nullopt;
}

std::optional<int> builtin_body_id(const std::string& name) {
    const std::string n = normalise_body_name(name);
    for (const auto& [i, nm] : table())
        if (normalise_body_name(nm) == n) return i;
    return std::nullopt;
}

std::optional<int> parse_body(const std::string& s) {
    int v = 0;
    const char* b = s.data();
    const char* e = s.data() + s.size();
    while (b < e && std::isspace(static_cast<unsigned char>(*b))) ++b;
    while (e > b && std::isspace(static_cast<unsigned char>(e[-1]))) --e;
    if (b < e) {
        auto [p, ec] = std::from_chars(b, e, v);
        if (ec == std::errc() && p == e) return v;
    }
    return builtin_body_id(s);
}

}  // namespace aga::ephemeris
