#pragma once
// High-level ephemeris service: loads SPK and text kernels (files, folders, meta-kernels),
// answers states of any target relative to any observer by chaining segments through their
// centres, SPICE-style priority (the last loaded file wins; within a file the later segment wins),
// and falls back to the built-in ERFA ephemeris only when no SPK is loaded or the caller asks.
//
// Loading is not thread-safe; once loaded, every const member may be called from many threads
// at once (kernels are read through read-only memory maps; scratch space is thread_local).
// Copies share the mapped files.
#include <Eigen/Dense>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aga/ephemeris/body_frames.hpp"
#include "aga/ephemeris/spk.hpp"
#include "aga/ephemeris/text_kernel.hpp"
#include "aga/ephemeris/time_scales.hpp"
#include "aga/frames.hpp"

namespace aga::ephemeris {

/// A state as the ephemeris serves it: core's state value (aga::State, [x y z vx vy vz] in m and
/// m/s, in the frame asked for) beside what served it. Core and the ephemeris share one state
/// type, so callers use `state` as it comes, without a conversion.
struct SourcedState {
    aga::State state = aga::State::Zero();
    std::string source;  ///< "builtin" or the kernel file name(s) that served the segments
    aga::Vec3 position_m() const { return state.head<3>(); }
    aga::Vec3 velocity_mps() const { return state.tail<3>(); }
};

/// Which data a request may use.
enum class EphemerisMode {
    automatic,  ///< kernels if any SPK is loaded, else the built-in ephemeris
    kernels,    ///< loaded SPKs only (error if none)
    builtin,    ///< the built-in ERFA ephemeris only
};

/// One segment as `segments()` lists it (coverage in TDB seconds past J2000).
struct SegmentSummary {
    std::string file;
    int target = 0, center = 0, frame = 0, type = 0;
    double start_tdb_s = 0, stop_tdb_s = 0;
    std::string name;
};

class Ephemeris {
public:
    Ephemeris();

    /// An ephemeris that always answers from the built-in models.
    static Ephemeris builtin();

    /// Loads an SPK, a text kernel (LSK, PCK, body names), a meta-kernel (KERNELS_TO_LOAD with
    /// PATH_SYMBOLS/PATH_VALUES), or every *.bsp/*.tls/*.tpc/*.tk of a folder (sorted by name).
    /// Throws KernelFormatError naming the file.
    void load(const std::string& path);

    bool has_spk() const { return !m_spk.empty(); }
    const std::vector<std::string>& loaded_files() const { return m_loaded; }
    /// Kernels skipped while loading a folder (unsupported kinds), with the reason.
    const std::vector<std::string>& warnings() const { return m_warnings; }

    /// State of `target` relative to `observer` at `et_tdb_s` in `frame` ("J2000", "ECLIPJ2000",
    /// another built-in inertial frame name, "IAU_<BODY>", or a frame id as text). Names or ids.
    SourcedState state(const std::string& target, const std::string& observer, double et_tdb_s,
                       const std::string& frame = "J2000",
                       EphemerisMode mode = EphemerisMode::automatic) const;
    SourcedState state(int target, int observer, double et_tdb_s, int frame_id = 1,
                       EphemerisMode mode = EphemerisMode::automatic) const;

    /// Segments of the loaded files (all of them, or of the file whose path or name is `file`).
    std::vector<SegmentSummary> segments(const std::string& file = "") const;
    /// Segments of any SPK file on disk, without loading it.
    static std::vector<SegmentSummary> segments_of_file(const std::string& path);

    /// Body name or id text -> NAIF id (kernel NAIF_BODY_NAME/CODE first, then built-in names).
    /// Throws UnknownBodyError.
    int body_id(const std::string& name_or_id) const;
    /// Canonical name of an id, or the id as text.
    std::string body_name(int id) const;

    /// LSK model if one is loaded, else ERFA.
    const LeapSecondModel& time_model() const { return m_time; }
    /// An epoch string (docs/api.md, "Conventions") -> TDB seconds past J2000.
    double parse_epoch(const std::string& text) const { return parse_epoch_tdb(text, m_time); }

    /// Body constants: loaded PCKs override the built-in IAU 2009 / DE431 values item by item.
    BodyConstants body_constants(int body) const;
    std::optional<RotationModel> rotation_model(int body) const;
    /// J2000 -> IAU_<body> (throws UnknownBodyError without a rotation model for the body).
    FrameTransform body_fixed(int body, double et_tdb_s) const;
    /// J2000 -> the planetocentric inertial frame of docs/api.md ("Conventions") frozen at
    /// `epoch_tdb_s`.
    Eigen::Matrix3d body_equator_inertial(int body, double epoch_tdb_s) const;
    /// Resolves a frame name/id to a J2000 -> frame transform at `et` (rate zero for inertial).
    FrameTransform frame_transform(const std::string& frame, double et_tdb_s) const;

    /// Human-readable coverage of a body in the loaded SPKs ("none" if absent).
    std::string coverage_text(int body) const;

private:
    struct SegmentRef {
        std::size_t file;
        std::size_t segment;
    };
    struct Link {  // one step of a chain: state of `body` wrt `center`, J2000, km and km/s
        int body;
        int center;
        std::array<double, 6> state;
        std::size_t file;
    };
    const SegmentRef* find_segment(int body, double et) const;
    std::vector<Link> chain(int body, double et) const;
    SourcedState kernel_state(int target, int observer, double et) const;
    SourcedState state_in(int target, int observer, double et, const FrameTransform& to_frame,
                          EphemerisMode mode) const;
    SourcedState builtin_state(int target, int observer, double et) const;
    void load_spk(const std::string& path);
    void load_text(const std::string& path);
    void load_folder(const std::string& path);
    std::string describe(int body) const;

    std::vector<std::shared_ptr<const SpkFile>> m_spk;
    std::map<int, std::vector<SegmentRef>> m_by_target;  // highest priority first
    KernelPool m_pool;
    LeapSecondModel m_time = LeapSecondModel::builtin();
    std::map<std::string, int> m_extra_names;  // from NAIF_BODY_NAME / NAIF_BODY_CODE
    std::vector<std::string> m_loaded;
    std::vector<std::string> m_warnings;
    bool m_force_builtin = false;
    int m_load_depth = 0;
};

/// The epoch parser (docs/api.md, "Conventions"): uses the LSK of `lsk_source_or_null` if it has one, else
/// ERFA.
double parse_epoch_tdb(const std::string& text, const Ephemeris* lsk_source_or_null);

}  // namespace aga::ephemeris
