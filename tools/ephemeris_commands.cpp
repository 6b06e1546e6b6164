#include "ephemeris_commands.hpp"

#include <filesystem>
#include <nlohmann/json.hpp>

#include "aga/ephemeris/bodies.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/frames.hpp"
#include "aga/ephemeris/text_kernel.hpp"
#include "aga/ephemeris/time_scales.hpp"

namespace eph = aga::ephemeris;
using nlohmann::json;

namespace {

const char* state_usage =
    "usage: aga state --target NAME|ID --observer NAME|ID [--epoch EPOCH] [--frame J2000|ECLIPJ2000]\n"
    "                 [--kernels PATH]... [--builtin]\n"
    "  EPOCH: \"2007-02-25T01:54:00 UTC\", \"... TDB\", or TDB seconds past J2000 (default 0)\n";

std::string tdb_text(double et) {
    return eph::format_calendar(eph::j2000_seconds_to_calendar(et), 3) + " TDB";
}

}  // namespace

int aga_state_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
    std::string target, observer, epoch = "0", frame = "J2000";
    std::vector<std::string> kernels;
    bool builtin = false;
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&](std::string& dst) {
            if (i + 1 >= args.size()) {
                err << "aga state: " << a << " needs a value\n" << state_usage;
                return false;
            }
            dst = args[++i];
            return true;
        };
        if (a == "--target") {
            if (!value(target)) return 2;
        } else if (a == "--observer") {
            if (!value(observer)) return 2;
        } else if (a == "--epoch") {
            if (!value(epoch)) return 2;
        } else if (a == "--frame") {
            if (!value(frame)) return 2;
        } else if (a == "--kernels") {
            std::string k;
            if (!value(k)) return 2;
            kernels.push_back(k);
        } else if (a == "--builtin") {
            builtin = true;
        } else if (a == "--help" || a == "-h") {
            out << state_usage;
            return 0;
        } else {
            err << "aga state: unknown argument '" << a << "'\n" << state_usage;
            return 2;
        }
    }
    if (target.empty() || observer.empty()) {
        err << "aga state: --target and --observer are required\n" << state_usage;
        return 2;
    }
    eph::Ephemeris ephem;
    try {
        for (const auto& k : kernels) ephem.load(k);
    } catch (const std::exception& e) {
        err << "aga state: " << e.what() << "\n";
        return 1;
    }
    double et = 0;
    int target_id = 0, observer_id = 0;
    try {
        et = ephem.parse_epoch(epoch);
        target_id = ephem.body_id(target);
        observer_id = ephem.body_id(observer);
        ephem.frame_transform(frame, et);  // validates the frame
    } catch (const eph::EphemerisError& e) {
        err << "aga state: " << e.what() << "\n";
        return 2;
    }
    try {
        const eph::SourcedState s =
            ephem.state(target, observer, et, frame,
                        builtin ? eph::EphemerisMode::builtin : eph::EphemerisMode::automatic);
        std::string frame_name = frame;
        for (char& c : frame_name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        json j = {{"target", ephem.body_name(target_id)},
                  {"target_id", target_id},
                  {"observer", ephem.body_name(observer_id)},
                  {"observer_id", observer_id},
                  {"frame", frame_name},
                  {"epoch_tdb_s", et},
                  {"epoch_tdb", tdb_text(et)},
                  {"position_m", {s.state[0], s.state[1], s.state[2]}},
                  {"velocity_mps", {s.state[3], s.state[4], s.state[5]}},
                  {"source", s.source}};
        out << j.dump(2) << "\n";
        return 0;
    } catch (const std::exception& e) {
        err << "aga state: " << e.what() << "\n";
        return 1;
    }
}

int aga_kernels_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
    std::vector<std::string> files;
    for (const auto& a : args) {
        if (a == "--help" || a == "-h") {
            out << "usage: aga kernels FILE|FOLDER|META-KERNEL...\n";
            return 0;
        }
        if (!a.empty() && a[0] == '-') {
            err << "aga kernels: unknown option '" << a << "'\nusage: aga kernels FILE...\n";
            return 2;
        }
        files.push_back(a);
    }
    if (files.empty()) {
        err << "aga kernels: no file given\nusage: aga kernels FILE...\n";
        return 2;
    }
    // A folder or a meta-kernel stands for the SPKs it loads.
    std::vector<std::string> spks;
    try {
        for (const auto& f : files) {
            std::error_code ec;
            if (std::filesystem::is_directory(f, ec) || eph::looks_like_text_kernel(f)) {
                eph::Ephemeris e;
                e.load(f);
                for (const auto& loaded : e.loaded_files())
                    if (!std::filesystem::is_directory(loaded, ec) && !eph::looks_like_text_kernel(loaded))
                        spks.push_back(loaded);
            } else {
                spks.push_back(f);
            }
        }
    } catch (const std::exception& e) {
        err << "aga kernels: " << e.what() << "\n";
        return 1;
    }
    json result = json::array();
    try {
        for (const auto& f : spks) {
            eph::SpkFile spk(f);
            json segs = json::array();
            for (const auto& s : spk.segments()) {
                segs.push_back(
                    {{"target", s.target},
                     {"target_name", eph::builtin_body_name(s.target).value_or(std::to_string(s.target))},
                     {"center", s.center},
                     {"center_name", eph::builtin_body_name(s.center).value_or(std::to_string(s.center))},
                     {"frame", s.frame},
                     {"frame_name", eph::inertial_frame_name(s.frame)},
                     {"type", s.type},
                     {"supported", eph::spk_type_supported(s.type)},
                     {"start_tdb_s", s.start_tdb_s},
                     {"stop_tdb_s", s.stop_tdb_s},
                     {"start_tdb", tdb_text(s.start_tdb_s)},
                     {"stop_tdb", tdb_text(s.stop_tdb_s)},
                     {"name", s.name}});
            }
            result.push_back(
                {{"file", f},
                 {"format",
                  spk.daf().byte_order() == eph::ByteOrder::little_endian ? "LTL-IEEE" : "BIG-IEEE"},
                 {"internal_name", spk.daf().internal_name()},
                 {"segments", segs}});
        }
    } catch (const std::exception& e) {
        err << "aga kernels: " << e.what() << "\n";
        return 1;
    }
    // One SPK named on the command line: its object; otherwise a list of them.
    const bool single = files.size() == 1 && spks.size() == 1 && spks[0] == files[0];
    out << (single ? result[0] : result).dump(2) << "\n";
    return 0;
}
