#include "aga/ephemeris/ephemeris.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "aga/body.hpp"
#include "aga/ephemeris/bodies.hpp"
#include "aga/ephemeris/builtin.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/frames.hpp"

namespace aga::ephemeris {

namespace fs = std::filesystem;

namespace {

constexpr int max_chain = 100;  // guards against cyclic centre graphs in bad kernels

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

std::string calendar_text(double et, int decimals) {
    try {
        return format_calendar(j2000_seconds_to_calendar(et), decimals);
    } catch (const InvalidInputError&) {
        return "out of calendar range";
    }
}

std::string epoch_text(double et) {
    std::ostringstream os;
    os.setf(std::ios::fixed);
    os.precision(3);
    os << et << " s TDB (" << calendar_text(et, 3) << " TDB)";
    return os.str();
}

std::string interval_text(double a, double b) {
    std::ostringstream os;
    os.setf(std::ios::fixed);
    os.precision(3);
    os << "[" << a << ", " << b << "] s TDB (" << calendar_text(a, 0) << " .. " << calendar_text(b, 0) << ")";
    return os.str();
}

std::array<double, 6> rotate_state(const Eigen::Matrix3d& r, const std::array<double, 6>& s) {
    const Eigen::Vector3d p = r * Eigen::Vector3d(s[0], s[1], s[2]);
    const Eigen::Vector3d v = r * Eigen::Vector3d(s[3], s[4], s[5]);
    return {p[0], p[1], p[2], v[0], v[1], v[2]};
}

}  // namespace

Ephemeris::Ephemeris() = default;

Ephemeris Ephemeris::builtin() {
    Ephemeris e;
    e.m_force_builtin = true;
    return e;
}

void Ephemeris::load(const std::string& path) {
    if (++m_load_depth > 8) {
        m_load_depth = 0;
        throw KernelFormatError("kernel '" + path + "': meta-kernels nested deeper than 8 levels");
    }
    struct DepthGuard {
        int& d;
        ~DepthGuard() { --d; }
    } guard{m_load_depth};
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        load_folder(path);
        return;
    }
    if (!fs::exists(path, ec)) throw KernelFormatError("kernel '" + path + "': no such file or directory");
    // A FIFO or a device would block the open or never end (a FIFO as --kernels would hang agad's
    // start-up waiting for a writer); a kernel is a regular file.
    if (!fs::is_regular_file(path, ec))
        throw KernelFormatError("kernel '" + path + "': not a regular file (nor a folder of kernels)");
    if (looks_like_text_kernel(path))
        load_text(path);
    else
        load_spk(path);
}

void Ephemeris::load_folder(const std::string& path) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(path)) {
        if (!entry.is_regular_file()) continue;
        const std::string ext = upper(entry.path().extension().string());
        if (ext == ".BSP" || ext == ".TLS" || ext == ".TPC" || ext == ".TK" || ext == ".TF")
            files.push_back(entry.path());
        else if (ext == ".BPC" || ext == ".BC" || ext == ".TSC" || ext == ".TI")
            m_warnings.push_back(entry.path().string() + ": kernel kind not supported, skipped");
    }
    // Text kernels first (so an LSK is there for everything else), then SPKs by name: later names
    // take priority, as if loaded in that order.
    std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
        const bool ta = upper(a.extension().string()) != ".BSP", tb = upper(b.extension().string()) != ".BSP";
        if (ta != tb) return ta;
        return a.filename().string() < b.filename().string();
    });
    if (files.empty())
        throw KernelFormatError("kernel folder '" + path + "' holds no .bsp/.tls/.tpc/.tk kernels");
    for (const auto& f : files) load(f.string());
}

void Ephemeris::load_spk(const std::string& path) {
    auto spk = std::make_shared<const SpkFile>(path);
    const std::size_t file = m_spk.size();
    m_spk.push_back(spk);
    const auto& segs = spk->segments();
    // SPICE priority: later files first; within a file, later segments first.
    for (std::size_t i = segs.size(); i-- > 0;) {
        auto& list = m_by_target[segs[i].target];
        list.insert(list.begin() +
                        static_cast<long>(std::count_if(list.begin(), list.end(),
                                                        [&](const SegmentRef& r) { return r.file == file; })),
                    SegmentRef{file, i});
    }
    m_loaded.push_back(path);
}

void Ephemeris::load_text(const std::string& path) {
    KernelPool local;
    local.load_file(path);
    if (local.has("KERNELS_TO_LOAD")) {
        // Meta-kernel (Kernel RR, "Meta-Kernels"): $SYMBOL in names -> PATH_VALUES; a string
        // ending in '+' continues in the next one.
        const auto symbols = local.strings("PATH_SYMBOLS");
        const auto values = local.strings("PATH_VALUES");
        if (symbols.size() != values.size())
            throw KernelFormatError("meta-kernel '" + path +
                                    "': PATH_SYMBOLS and PATH_VALUES differ in length");
        std::vector<std::string> names;
        std::string pending;
        for (const auto& s : local.strings("KERNELS_TO_LOAD")) {
            if (!s.empty() && s.back() == '+') {
                pending += s.substr(0, s.size() - 1);
                continue;
            }
            names.push_back(pending + s);
            pending.clear();
        }
        if (!pending.empty()) names.push_back(pending);
        for (std::string name : names) {
            for (std::size_t i = 0; i < symbols.size(); ++i) {
                const std::string key = "$" + symbols[i];
                for (std::size_t at; (at = name.find(key)) != std::string::npos;)
                    name.replace(at, key.size(), values[i]);
            }
            fs::path p(name);
            std::error_code ec;
            if (p.is_relative() && !fs::exists(p, ec))
                p = fs::path(path).parent_path() / p;  // relative to the meta-kernel
            load(p.string());
        }
        m_loaded.push_back(path);
        return;
    }
    m_pool.load_file(path);
    if (local.has("DELTET/DELTA_AT")) m_time = LeapSecondModel::from_pool(m_pool, path);
    const auto names = m_pool.strings("NAIF_BODY_NAME");
    const auto codes = m_pool.numbers("NAIF_BODY_CODE");
    if (names.size() != codes.size())
        throw KernelFormatError("text kernel '" + path +
                                "': NAIF_BODY_NAME and NAIF_BODY_CODE differ in length");
    for (std::size_t i = 0; i < names.size(); ++i)
        m_extra_names[normalise_body_name(names[i])] = static_cast<int>(codes[i]);
    m_loaded.push_back(path);
}

int Ephemeris::body_id(const std::string& name_or_id) const {
    auto it = m_extra_names.find(normalise_body_name(name_or_id));
    if (it != m_extra_names.end()) return it->second;
    if (auto id = parse_body(name_or_id)) return *id;
    throw UnknownBodyError("unknown body '" + name_or_id + "' (not a NAIF id nor a known name)");
}

std::string Ephemeris::body_name(int id) const {
    for (const auto& [n, i] : m_extra_names)
        if (i == id) return n;
    if (auto n = builtin_body_name(id)) return *n;
    return std::to_string(id);
}

std::string Ephemeris::describe(int body) const {
    const std::string name = body_name(body);
    return name == std::to_string(body) ? "body " + name : "body " + name + " (" + std::to_string(body) + ")";
}

const Ephemeris::SegmentRef* Ephemeris::find_segment(int body, double et) const {
    auto it = m_by_target.find(body);
    if (it == m_by_target.end()) return nullptr;
    for (const SegmentRef& r : it->second) {
        const SpkSegmentInfo& s = m_spk[r.file]->segments()[r.segment];
        if (et >= s.start_tdb_s && et <= s.stop_tdb_s && spk_type_supported(s.type)) return &r;
    }
    return nullptr;
}

std::vector<Ephemeris::Link> Ephemeris::chain(int body, double et) const {
    std::vector<Link> out;
    int current = body;
    for (int depth = 0; depth < max_chain; ++depth) {
        const SegmentRef* r = find_segment(current, et);
        if (!r) return out;
        const SpkFile& f = *m_spk[r->file];
        const SpkSegmentInfo& s = f.segments()[r->segment];
        std::array<double, 6> st = f.evaluate(r->segment, et);
        if (s.frame != frame_j2000) st = rotate_state(rotation_from_j2000(s.frame).transpose(), st);
        out.push_back(Link{current, s.center, st, r->file});
        current = s.center;
    }
    throw KernelFormatError("SPK centre chain from " + describe(body) + " longer than 100 links (cycle?)");
}

std::string Ephemeris::coverage_text(int body) const {
    auto it = m_by_target.find(body);
    if (it == m_by_target.end()) return "none";
    std::string out;
    for (const SegmentRef& r : it->second) {
        const SpkSegmentInfo& s = m_spk[r.file]->segments()[r.segment];
        if (!out.empty()) out += "; ";
        out += interval_text(s.start_tdb_s, s.stop_tdb_s) + " wrt " + std::to_string(s.center) + " in " +
               m_spk[r.file]->file_name() +
               (spk_type_supported(s.type) ? "" : " (unsupported type " + std::to_string(s.type) + ")");
    }
    return out;
}

SourcedState Ephemeris::kernel_state(int target, int observer, double et) const {
    const std::vector<Link> t = chain(target, et);
    const std::vector<Link> o = chain(observer, et);
    // Nodes of each chain: body, its centre, its centre's centre, ...
    auto nodes = [](int start, const std::vector<Link>& c) {
        std::vector<int> n{start};
        for (const Link& l : c) n.push_back(l.center);
        return n;
    };
    const std::vector<int> tn = nodes(target, t), on = nodes(observer, o);
    std::size_t ti = 0, oi = 0;
    bool found = false;
    for (ti = 0; ti < tn.size() && !found; ++ti) {
        for (oi = 0; oi < on.size(); ++oi)
            if (tn[ti] == on[oi]) {
                found = true;
                break;
            }
        if (found) break;
    }
    if (!found) {
        auto explain = [&](int start, const std::vector<int>& n) {
            std::string path;
            for (int b : n) path += (path.empty() ? "" : " -> ") + std::to_string(b);
            const int last = n.back();
            return describe(start) + ": chain " + path + ", then no segment for " + describe(last) +
                   " at that epoch (loaded coverage of " + std::to_string(last) + ": " + coverage_text(last) +
                   ")";
        };
        const bool target_unknown =
            !m_by_target.count(target) && t.empty() && target != 0 &&
            std::none_of(m_by_target.begin(), m_by_target.end(), [&](const auto& kv) {
                return std::any_of(kv.second.begin(), kv.second.end(), [&](const SegmentRef& r) {
                    return m_spk[r.file]->segments()[r.segment].center == target;
                });
            });
        const bool observer_unknown =
            !m_by_target.count(observer) && o.empty() && observer != 0 &&
            std::none_of(m_by_target.begin(), m_by_target.end(), [&](const auto& kv) {
                return std::any_of(kv.second.begin(), kv.second.end(), [&](const SegmentRef& r) {
                    return m_spk[r.file]->segments()[r.segment].center == observer;
                });
            });
        std::string files;
        for (const auto& f : m_spk) files += (files.empty() ? "" : ", ") + f->file_name();
        const std::string where = " at epoch " + epoch_text(et) + "; loaded SPKs: " + files;
        if (target_unknown || observer_unknown) {
            const int missing = target_unknown ? target : observer;
            std::string hint;
            if (missing > 100 && missing % 100 == 99 && m_by_target.count(missing / 100))
                hint = " (its system barycentre " + describe(missing / 100) +
                       " is loaded: ask for that, or load a satellite SPK such as mar097.bsp that gives " +
                       std::to_string(missing) + " wrt " + std::to_string(missing / 100) + ")";
            throw UnknownBodyError(describe(missing) + " is in no loaded SPK" + hint + where +
                                   "; requested " + describe(target) + " relative to " + describe(observer));
        }
        throw CoverageError("no ephemeris data connects " + describe(target) + " to " + describe(observer) +
                            where + ". Target " + explain(target, tn) + ". Observer " +
                            explain(observer, on) + ".");
    }
    std::array<double, 6> sum{};
    std::vector<std::size_t> used;
    for (std::size_t k = 0; k < ti; ++k) {
        for (int c = 0; c < 6; ++c) sum[c] += t[k].state[c];
        used.push_back(t[k].file);
    }
    for (std::size_t k = 0; k < oi; ++k) {
        for (int c = 0; c < 6; ++c) sum[c] -= o[k].state[c];
        used.push_back(o[k].file);
    }
    SourcedState s;
    s.state.head<3>() = Eigen::Vector3d(sum[0], sum[1], sum[2]) * 1000.0;
    s.state.tail<3>() = Eigen::Vector3d(sum[3], sum[4], sum[5]) * 1000.0;
    std::vector<std::string> names;
    for (std::size_t f : used) {
        const std::string n = m_spk[f]->file_name();
        if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    }
    for (const auto& n : names) s.source += (s.source.empty() ? "" : ", ") + n;
    if (s.source.empty())
        s.source = m_spk.empty() ? "builtin" : m_spk.back()->file_name();  // target == observer
    return s;
}

SourcedState Ephemeris::builtin_state(int target, int observer, double et) const {
    Eigen::Vector3d pt, vt, po, vo;
    builtin_heliocentric_state(target, et, pt, vt);
    builtin_heliocentric_state(observer, et, po, vo);
    SourcedState s;
    s.state << pt - po, vt - vo;
    s.source = "builtin";
    return s;
}

SourcedState Ephemeris::state(int target, int observer, double et, int frame_id, EphemerisMode mode) const {
    FrameTransform tr;
    if (frame_id != frame_j2000) tr.rotation = rotation_from_j2000(frame_id);  // throws for non-inertial ids
    return state_in(target, observer, et, tr, mode);
}

FrameTransform Ephemeris::frame_transform(const std::string& frame, double et) const {
    FrameTransform tr;
    const std::string u = upper(frame);
    if (u.rfind("IAU_", 0) == 0) return body_fixed(body_id(u.substr(4)), et);
    std::optional<int> id = inertial_frame_id(u);
    if (!id) {
        int v = 0;
        std::istringstream is(u);
        if (is >> v && is.eof()) id = v;
    }
    if (!id)
        throw InvalidInputError(
            "unknown frame '" + frame +
            "' (supported: J2000, ECLIPJ2000, the other SPICE built-in inertial frames, IAU_<body>)");
    tr.rotation = rotation_from_j2000(*id);
    return tr;
}

SourcedState Ephemeris::state(const std::string& target, const std::string& observer, double et,
                              const std::string& frame, EphemerisMode mode) const {
    if (!std::isfinite(et)) throw InvalidInputError("epoch is not a finite number");
    const int t = body_id(target), o = body_id(observer);
    return state_in(t, o, et, frame_transform(frame, et), mode);
}

SourcedState Ephemeris::state_in(int t, int o, double et, const FrameTransform& tr,
                                 EphemerisMode mode) const {
    if (!std::isfinite(et)) throw InvalidInputError("epoch is not a finite number");
    bool use_builtin = m_force_builtin || mode == EphemerisMode::builtin;
    if (mode == EphemerisMode::kernels && m_spk.empty())
        throw CoverageError("no SPK kernel is loaded (requested " + describe(t) + " relative to " +
                            describe(o) + " at epoch " + epoch_text(et) + " from kernels only)");
    if (mode == EphemerisMode::automatic && m_spk.empty()) use_builtin = true;
    SourcedState s = use_builtin ? builtin_state(t, o, et) : kernel_state(t, o, et);
    const Eigen::Vector3d p0 = s.position_m(), v0 = s.velocity_mps();
    const Eigen::Vector3d p = tr.rotation * p0;
    const Eigen::Vector3d v = tr.rotation * v0 + tr.rate * p0;
    s.state << p, v;
    return s;
}

std::vector<SegmentSummary> Ephemeris::segments_of_file(const std::string& path) {
    SpkFile f(path);
    std::vector<SegmentSummary> out;
    for (const auto& s : f.segments())
        out.push_back(SegmentSummary{f.file_name(), s.target, s.center, s.frame, s.type, s.start_tdb_s,
                                     s.stop_tdb_s, s.name});
    return out;
}

std::vector<SegmentSummary> Ephemeris::segments(const std::string& file) const {
    std::vector<SegmentSummary> out;
    for (const auto& f : m_spk) {
        if (!file.empty() && f->path() != file && f->file_name() != file) continue;
        for (const auto& s : f->segments())
            out.push_back(SegmentSummary{f->file_name(), s.target, s.center, s.frame, s.type, s.start_tdb_s,
                                         s.stop_tdb_s, s.name});
    }
    return out;
}

BodyConstants Ephemeris::body_constants(int body) const {
    BodyConstants c = body_constants_from_pool(m_pool, body);
    BodyConstants b = body_constants_from_pool(builtin_constants_pool(), body);
    // The Sun and the planets: core's table is the one source of their GM and radii.
    if (const auto core_body = aga::builtin_body(body)) {
        b.gm_m3_s2 = core_body->mu_m3_s2;
        b.radii_m = Eigen::Vector3d(core_body->equatorial_radius_m, core_body->equatorial_radius_m,
                                    core_body->polar_radius_m);
    }
    if (!c.radii_m) c.radii_m = b.radii_m;
    if (!c.gm_m3_s2) c.gm_m3_s2 = b.gm_m3_s2;
    if (!c.rotation) c.rotation = b.rotation;
    return c;
}

std::optional<RotationModel> Ephemeris::rotation_model(int body) const {
    if (auto m = RotationModel::from_pool(m_pool, body)) return m;
    return RotationModel::from_pool(builtin_constants_pool(), body);
}

FrameTransform Ephemeris::body_fixed(int body, double et) const {
    auto m = rotation_model(body);
    if (!m) throw UnknownBodyError("no rotation model (pole RA/Dec, prime meridian) for " + describe(body));
    return body_fixed_transform(*m, et);
}

Eigen::Matrix3d Ephemeris::body_equator_inertial(int body, double epoch) const {
    return body_fixed(body, epoch).rotation;
}

double parse_epoch_tdb(const std::string& text, const Ephemeris* lsk_source_or_null) {
    if (lsk_source_or_null) return lsk_source_or_null->parse_epoch(text);
    static const LeapSecondModel erfa = LeapSecondModel::builtin();
    return parse_epoch_tdb(text, erfa);
}

}  // namespace aga::ephemeris
