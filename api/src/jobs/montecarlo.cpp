// `montecarlo` (docs/api.md): a guided pass flown through dispersions of the entry state, the
// atmosphere and the aerodynamics (Section 9.3), in parallel, with end-condition statistics
// against the reference in the layout of Table 9.1.
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <random>
#include <thread>
#include <variant>

#include "aga/api/errors.hpp"
#include "aga/api/file_policy.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/atmosphere.hpp"
#include "aga/computation_error.hpp"
#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/density_perturbation.hpp"
#include "aga/executor.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/planning/planner.hpp"
#include "aga/statistics.hpp"

namespace aga::api {

namespace {

// The nominal control's drag-tracking gains (the law's defaults for other laws, which ignore them).
guidance::DragTrackingSettings tracking_gains(const ControlSpec& c) {
    const auto* t = guidance::drag_tracking(c);
    return t ? t->tracking : guidance::DragTrackingSettings{};
}

constexpr double deg = constants::deg;

// Dispersed quantities: a bias (offset) plus a normal 1-sigma spread.
const std::vector<std::string> dispersion_keys = {"flight_path_angle_deg", "velocity_mps", "density_scale",
                                                  "cl_scale", "cd_scale"};

struct MonteCarloSpec {
    json base;  // the simulate spec (with control) every sample starts from
    SimulateSpec nominal;
    SimulateSpec sample_base;  // `base` read: the settings every sample's draws are applied to
    std::size_t samples = 100;
    unsigned seed = 1;
    std::size_t threads = 0;
    bool keep_samples = true;
    // The daemon runs the samples as tasks of this many each (chunks any host may
    // lease); 0 runs them in the job itself. The samples and the result do not depend on it.
    std::size_t chunk_samples = 0;
    std::vector<double> sigma, offset;  // per dispersion key
    // Density perturbations correlated in altitude (aga/density_perturbation.hpp), one profile per
    // sample from its own engine seeded by (seed, sample index).
    std::optional<GaussMarkovDensitySettings> density_perturbation;
    // Density profiles read from tables (one drawn per sample from its own engine), in place of
    // the nominal atmosphere, with the density-scale dispersion and the perturbation on top.
    std::vector<TabulatedAtmosphere> profiles;
    std::vector<std::string> profile_names;
    // Optional tuning of the drag tracker's ζ and ω before the run (Section 9.1: SADE, population
    // 15, 100 generations, to match the reference's atmospheric bending angle).
    struct Tune {
        bool enabled = false;
        double zeta_lo = 0.1, zeta_hi = 2.0, omega_lo = 0.01, omega_hi = 0.5;
        std::size_t population = 15, generations = 100, cases = 10;
        unsigned seed = 1;
    } tune;
    // What makes a sample a success: it leaves on a hyperbola inside every limit given, with its
    // bending angle, inclination (and, when a tolerance is given, |V-inf out|) within the
    // tolerances of the target. The target is the pass of `reference` (a control flown in the
    // nominal model) when given, else the law's own targets (predictor-corrector) or the
    // reference pass of the result; target_* override each figure.
    struct Success {
        double bending_tol_deg = 0.1, inclination_tol_deg = 0.1;
        std::optional<double> v_inf_tol_mps;
        std::optional<double> max_g_load, max_heat_flux_w_cm2, max_heat_load_j_cm2;
        std::optional<double> target_bending_deg, target_inclination_deg, target_v_inf_mps;
        std::optional<SimulateSpec> reference;
    } success;
    json normalized;
    // What the samples' specs are read under: the job's (its files, limits and ephemeris).
    ValidationContext vc;
};

// spec.dispersions.density_perturbation: one sigma and L, or one per altitude band; the settings
// and their normalised form.
std::pair<GaussMarkovDensitySettings, json> read_density_perturbation(const Reader& g) {
    json out;
    g.allow_only({"sigma", "correlation_length_m", "step_m", "top_altitude_m", "bands"});
    GaussMarkovDensitySettings gm;
    double shortest_l = 0.0;
    json bn = json::array();
    if (g.has("bands")) {
        // A sigma and L per altitude band, the bands' tops increasing (the last band reaches
        // the grid's top).
        if (g.has("sigma") || g.has("correlation_length_m"))
            g.fail(g.has("sigma") ? "sigma" : "correlation_length_m",
                   "'" + g.field("bands") + "' gives sigma and correlation_length_m per band; not both");
        const json& bands = g.raw("bands");
        if (!bands.is_array() || bands.empty() || bands.size() > 100)
            g.fail("bands", "'" + g.field("bands") +
                                "' must be a list of 1 to 100 {\"top_altitude_m\", \"sigma\", "
                                "\"correlation_length_m\"}");
        for (std::size_t i = 0; i < bands.size(); ++i) {
            const std::string f = g.field("bands") + "[" + std::to_string(i) + "]";
            if (!bands[i].is_object()) throw ValidationError(f, "'" + f + "' must be an object");
            const Reader br = g.reader(bands[i], f);
            br.allow_only({"top_altitude_m", "sigma", "correlation_length_m"});
            GaussMarkovBand b;
            b.top_m = br.number("top_altitude_m", Range{0.0, 1e7, false, true});
            b.sigma = br.number("sigma", Range::closed(0.0, 1.0));
            b.correlation_length_m = br.number("correlation_length_m", Range{0.0, 1e7, false, true});
            if (i > 0 && !(b.top_m > gm.bands.back().top_m))
                br.fail("top_altitude_m", "'" + br.field("top_altitude_m") +
                                              "' must exceed the band below's top (" +
                                              std::to_string(gm.bands.back().top_m) + " m)");
            shortest_l = i == 0 ? b.correlation_length_m : std::min(shortest_l, b.correlation_length_m);
            gm.bands.push_back(b);
            bn.push_back({{"top_altitude_m", b.top_m},
                          {"sigma", b.sigma},
                          {"correlation_length_m", b.correlation_length_m}});
        }
    } else {
        gm.sigma = g.number("sigma", Range::closed(0.0, 1.0));
        gm.correlation_length_m = g.number("correlation_length_m", Range{0.0, 1e7, false, true});
        shortest_l = gm.correlation_length_m;
    }
    gm.step_m = g.number("step_m", std::min(1000.0, shortest_l / 4.0), Range{0.0, 1e7, false, true});
    gm.top_m = g.number("top_altitude_m", 300e3, Range{0.0, 1e7, false, true});
    if (gm.top_m / gm.step_m > 1e5)
        g.fail("step_m", "'" + g.field("step_m") + "' gives more than 100000 grid points up to " +
                             g.field("top_altitude_m"));
    if (gm.bands.empty())
        out = {{"sigma", gm.sigma},
               {"correlation_length_m", gm.correlation_length_m},
               {"step_m", gm.step_m},
               {"top_altitude_m", gm.top_m}};
    else
        out = {{"bands", bn}, {"step_m", gm.step_m}, {"top_altitude_m", gm.top_m}};
    return {gm, out};
}

// The column names and altitude unit of a tool's CSV export (docs/guidance.md, "Density profiles
// from tables"); `columns` and `altitude_unit` override them.
struct ProfileFormat {
    const char* name;
    const char* altitude;
    const char* density;
    const char* temperature;
    const char* altitude_unit;
};
constexpr std::array<ProfileFormat, 2> profile_formats = {{
    {"aga", "altitude_m", "density_kg_m3", "temperature_k", "m"},
    {"gram_suite", "Height_km", "Density_kgm3", "Temperature_K", "km"},
}};
constexpr std::size_t max_profile_files = 10000, max_profile_rows = 100000, max_profile_cells = 2000000;

// spec.dispersions.density_profiles: {"folder" | "profiles", "format", "columns", "altitude_unit"}.
// The folder's CSV files are read under the job's file policy (agad: inside --data-dir only) and
// the normalised spec carries them inline ("profiles"), so a stored job and its chunks re-run
// without the files.
json read_profiles(const Reader& pr, MonteCarloSpec& m) {
    pr.allow_only({"folder", "profiles", "format", "columns", "altitude_unit"});
    std::vector<std::string> names;
    for (const auto& f : profile_formats) names.emplace_back(f.name);
    const std::string format = pr.choice("format", "aga", names);
    const ProfileFormat& pf = *std::find_if(profile_formats.begin(), profile_formats.end(),
                                            [&](const auto& f) { return format == f.name; });
    ProfileColumns c;
    c.altitude = pf.altitude;
    c.density = pf.density;
    c.temperature = pf.temperature;
    if (auto cr = pr.optional_object("columns")) {
        cr->allow_only({"altitude", "density", "temperature"});
        c.altitude = cr->string("altitude", c.altitude);
        c.density = cr->string("density", c.density);
        c.temperature = cr->string("temperature", c.temperature);
    }
    const std::string unit = pr.choice("altitude_unit", pf.altitude_unit, {"m", "km"});
    c.altitude_scale_m = unit == "km" ? 1000.0 : 1.0;
    c.max_rows = max_profile_rows;
    // Without a temperature column, the body's isothermal temperature (Table 3.3) fills it.
    const double t_fill = m.nominal.settings.body.atmosphere.temperature_k > 0.0
                              ? m.nominal.settings.body.atmosphere.temperature_k
                              : 200.0;
    std::size_t cells = 0;
    const auto check = [&](TabulatedAtmosphere& t, const std::string& field, const std::string& what) {
        if (t.temperature_k.empty()) t.temperature_k.assign(t.altitude_m.size(), t_fill);
        if (t.altitude_m.size() < 2)
            pr.fail(field, "'" + pr.field(field) + "': " + what + " has fewer than 2 rows");
        cells += t.altitude_m.size();
        if (cells > max_profile_cells)
            pr.fail(field, "'" + pr.field(field) + "': more than " + std::to_string(max_profile_cells) +
                               " rows in all profiles together");
        AtmosphereSettings as;
        as.model = AtmosphereSettings::Model::tabulated;
        as.table = t;
        try {
            check_atmosphere_settings(as);  // positive densities and temperatures
        } catch (const std::invalid_argument& e) {
            pr.fail(field, "'" + pr.field(field) + "': " + what + ": " + e.what());
        }
    };
    json profiles = json::array();
    if (pr.has("profiles")) {
        // The inline form (the normalised spec's): [{"source_file", "altitude_m", "density_kg_m3",
        // "temperature_k"}].
        const json& list = pr.raw("profiles");
        if (!list.is_array() || list.empty() || list.size() > max_profile_files)
            pr.fail("profiles", "'" + pr.field("profiles") + "' must be a list of 1 to " +
                                    std::to_string(max_profile_files) + " profiles");
        for (std::size_t i = 0; i < list.size(); ++i) {
            const std::string f = pr.field("profiles") + "[" + std::to_string(i) + "]";
            if (!list[i].is_object()) throw ValidationError(f, "'" + f + "' must be an object");
            const Reader one = pr.reader(list[i], f);
            one.allow_only({"source_file", "altitude_m", "density_kg_m3", "temperature_k"});
            TabulatedAtmosphere t;
            t.altitude_m = one.numbers("altitude_m", 2);
            t.density_kg_m3 = one.numbers("density_kg_m3", 2, Range::positive());
            if (one.has("temperature_k"))
                t.temperature_k = one.numbers("temperature_k", 2, Range::positive());
            if (t.altitude_m.size() > max_profile_rows)
                one.fail("altitude_m", "'" + one.field("altitude_m") + "' has more than " +
                                           std::to_string(max_profile_rows) + " rows");
            for (std::size_t k = 1; k < t.altitude_m.size(); ++k)
                if (!(t.altitude_m[k] > t.altitude_m[k - 1]))
                    one.fail("altitude_m", "'" + one.field("altitude_m") + "' must increase (entry " +
                                               std::to_string(k) + ")");
            if (t.density_kg_m3.size() != t.altitude_m.size() ||
                (!t.temperature_k.empty() && t.temperature_k.size() != t.altitude_m.size()))
                one.fail("density_kg_m3", "'" + f + "': the columns have different lengths");
            const std::string name = one.has("source_file") ? one.string("source_file") : f;
            check(t, "profiles", name);
            m.profiles.push_back(std::move(t));
            m.profile_names.push_back(name);
        }
    } else {
        const std::string folder = pr.string("folder");
        const auto files =
            list_spec_folder(pr.context().files, folder, pr.field("folder"), ".csv", max_profile_files,
                             "the profiles inline (spec.dispersions.density_profiles.profiles)");
        for (const auto& file : files) {
            const std::string text = read_spec_file(pr.context().files, file, pr.field("folder"), "");
            TabulatedAtmosphere t;
            try {
                t = parse_density_profile_csv(text, c);
            } catch (const std::invalid_argument& e) {
                pr.fail("folder", "'" + pr.field("folder") + "': " + file + ": " + e.what());
            }
            check(t, "folder", file);
            m.profiles.push_back(std::move(t));
            m.profile_names.push_back(file);
        }
    }
    for (std::size_t i = 0; i < m.profiles.size(); ++i)
        profiles.push_back({{"source_file", m.profile_names[i]},
                            {"altitude_m", m.profiles[i].altitude_m},
                            {"density_kg_m3", m.profiles[i].density_kg_m3},
                            {"temperature_k", m.profiles[i].temperature_k}});
    json out = {
        {"format", format},
        {"columns", {{"altitude", c.altitude}, {"density", c.density}, {"temperature", c.temperature}}},
        {"altitude_unit", unit},
        {"profiles", std::move(profiles)}};
    if (pr.has("folder")) out["folder"] = pr.string("folder");
    return out;
}

void read_success(const Reader& r, const ValidationContext& vc, MonteCarloSpec& m) {
    static const json empty = json::object();
    const Reader sr = r.reader(r.has("success") ? r.raw("success") : empty, "spec.success");
    sr.allow_only({"bending_tolerance_deg", "inclination_tolerance_deg", "v_inf_tolerance_mps", "max_g_load",
                   "max_heat_flux_w_cm2", "max_heat_load_j_cm2", "target_bending_deg",
                   "target_inclination_deg", "target_v_inf_mps", "reference"});
    auto& su = m.success;
    su.bending_tol_deg = sr.number("bending_tolerance_deg", 0.1, Range::positive());
    su.inclination_tol_deg = sr.number("inclination_tolerance_deg", 0.1, Range::positive());
    su.v_inf_tol_mps = sr.optional_number("v_inf_tolerance_mps", Range::positive());
    // The limits default to those the law bounds its command by (the predictor-corrector's).
    const auto* pc = std::get_if<guidance::PredictorCorrectorSettings>(&m.nominal.control);
    const auto law_limit = [](double v) { return v > 0.0 ? std::optional<double>(v) : std::nullopt; };
    su.max_g_load = sr.optional_number("max_g_load", Range::positive());
    if (!su.max_g_load && pc) su.max_g_load = law_limit(pc->max_g_load);
    su.max_heat_flux_w_cm2 = sr.optional_number("max_heat_flux_w_cm2", Range::positive());
    if (!su.max_heat_flux_w_cm2 && pc) su.max_heat_flux_w_cm2 = law_limit(pc->max_heat_flux_w_m2 * 1e-4);
    su.max_heat_load_j_cm2 = sr.optional_number("max_heat_load_j_cm2", Range::positive());
    if (!su.max_heat_load_j_cm2 && pc) su.max_heat_load_j_cm2 = law_limit(pc->max_heat_load_j_m2 * 1e-4);
    su.target_bending_deg = sr.optional_number("target_bending_deg", Range{0.0, 180.0, false, false});
    su.target_inclination_deg = sr.optional_number("target_inclination_deg", Range::closed(0.0, 180.0));
    su.target_v_inf_mps = sr.optional_number("target_v_inf_mps", Range::positive());
    const auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
    json sn = {{"bending_tolerance_deg", su.bending_tol_deg},
               {"inclination_tolerance_deg", su.inclination_tol_deg},
               {"v_inf_tolerance_mps", opt(su.v_inf_tol_mps)},
               {"max_g_load", opt(su.max_g_load)},
               {"max_heat_flux_w_cm2", opt(su.max_heat_flux_w_cm2)},
               {"max_heat_load_j_cm2", opt(su.max_heat_load_j_cm2)}};
    for (const auto& [k, v] : {std::pair{"target_bending_deg", &su.target_bending_deg},
                               {"target_inclination_deg", &su.target_inclination_deg},
                               {"target_v_inf_mps", &su.target_v_inf_mps}})
        if (*v) sn[k] = **v;
    if (sr.has("reference")) {
        // The target pass: the control given here flown in the nominal model (the spec's
        // state, atmosphere, vehicle and integrator), read as the spec's own control is.
        json rs = m.nominal.normalized;
        rs["control"] = sr.raw("reference");
        try {
            su.reference = read_simulate_spec(rs, vc);
        } catch (ValidationError& e) {
            std::string f = e.field();
            if (f.rfind("spec.control", 0) == 0) f = "spec.success.reference" + f.substr(12);
            throw ValidationError(f, e.what());
        }
        sn["reference"] = su.reference->normalized["control"];
    }
    m.normalized["success"] = sn;
}

MonteCarloSpec read_montecarlo_spec(const json& spec, const ValidationContext& vc) {
    if (!spec.is_object()) throw ValidationError("spec", "'spec' must be an object");
    MonteCarloSpec m;
    json base = json::object();
    for (auto it = spec.begin(); it != spec.end(); ++it)
        if (it.key() != "samples" && it.key() != "seed" && it.key() != "threads" &&
            it.key() != "dispersions" && it.key() != "keep_samples" && it.key() != "tune" &&
            it.key() != "chunk_samples" && it.key() != "success")
            base[it.key()] = it.value();
    const Reader r(spec, "spec", vc);
    m.vc = vc.nested();
    m.nominal = read_simulate_spec(base, vc);
    m.base = m.nominal.normalized;
    m.normalized = m.nominal.normalized;
    m.samples = r.whole("samples", 100.0, Range::closed(1.0, 1e6));
    check_limit(r, "samples", static_cast<double>(m.samples), static_cast<double>(vc.limits.max_samples),
                "agad --max-samples");
    m.seed = static_cast<unsigned>(r.whole("seed", 1.0, Range::closed(0.0, 4294967295.0)));
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const double th = r.number("threads", static_cast<double>(hw), Range::closed(1.0, 1024.0));
    m.threads = std::min<std::size_t>(static_cast<std::size_t>(th), hw);
    m.keep_samples = r.boolean("keep_samples", true);
    m.normalized["samples"] = m.samples;
    m.normalized["seed"] = m.seed;
    m.normalized["threads"] = m.threads;
    m.normalized["keep_samples"] = m.keep_samples;
    if (r.has("chunk_samples")) {
        m.chunk_samples = r.whole("chunk_samples", 0, Range::closed(1.0, 1e6));
        m.normalized["chunk_samples"] = m.chunk_samples;  // only when given: older results keep their keys
    }

    static const json empty = json::object();
    const Reader d = r.reader(r.has("dispersions") ? r.raw("dispersions") : empty, "spec.dispersions");
    d.allow_only({"flight_path_angle_deg", "velocity_mps", "density_scale", "cl_scale", "cd_scale",
                  "atmosphere", "perturbations", "density_perturbation", "density_profiles"});
    json dn = json::object();
    if (!m.base["initial_state"].contains("flight_path_angle_deg") &&
        (d.has("flight_path_angle_deg") || d.has("velocity_mps")))
        d.fail(d.has("flight_path_angle_deg") ? "flight_path_angle_deg" : "velocity_mps",
               "entry-state dispersions need spec.initial_state in flight parameters, not position/velocity");
    for (const auto& k : dispersion_keys) {
        double sg = 0.0, off = 0.0;
        if (d.has(k)) {
            const json& v = d.raw(k);
            if (v.is_number()) {
                sg = d.number(k, Range::non_negative());
            } else {
                const Reader kr = d.object(k);
                kr.allow_only({"sigma", "offset"});
                sg = kr.number("sigma", 0.0, Range::non_negative());
                off = kr.number("offset", 0.0);
            }
        }
        m.sigma.push_back(sg);
        m.offset.push_back(off);
        dn[k] = {{"sigma", sg}, {"offset", off}};
    }
    // Whole-model swaps for every sample: a tabulated (or other) atmosphere in place of the
    // nominal one, J2 and the Sun on or off. Checked here by reading the swapped spec once.
    if (d.has("atmosphere")) {
        m.base["atmosphere"] = d.raw("atmosphere");
        dn["atmosphere"] = d.raw("atmosphere");
    }
    if (d.has("perturbations")) {
        m.base["perturbations"] = d.raw("perturbations");
        dn["perturbations"] = d.raw("perturbations");
    }
    m.sample_base = m.nominal;
    if (d.has("atmosphere") || d.has("perturbations")) {
        try {
            m.sample_base = read_simulate_spec(m.base, vc);
            m.base = m.sample_base.normalized;
            // The predictor-corrector's onboard model stays the nominal one (as the drag
            // tracker's scale height does): the swap is the truth the samples fly in.
            auto* pc = std::get_if<guidance::PredictorCorrectorSettings>(&m.sample_base.control);
            const auto* nominal_pc = std::get_if<guidance::PredictorCorrectorSettings>(&m.nominal.control);
            if (pc && nominal_pc) pc->onboard = nominal_pc->onboard;
        } catch (ValidationError& e) {
            std::string f = e.field();
            if (f.rfind("spec.atmosphere", 0) == 0 || f.rfind("spec.perturbations", 0) == 0)
                f = "spec.dispersions." + f.substr(5);
            throw ValidationError(f, e.what());
        }
    }
    if (auto g = d.optional_object("density_perturbation")) {
        auto [gm, gn] = read_density_perturbation(*g);
        dn["density_perturbation"] = gn;
        m.density_perturbation = gm;
    }
    if (auto pr = d.optional_object("density_profiles")) dn["density_profiles"] = read_profiles(*pr, m);
    m.normalized["dispersions"] = dn;
    if (auto t = r.optional_object("tune")) {
        t->allow_only({"zeta_bounds", "omega_bounds_rad_s", "population", "generations", "cases", "seed"});
        if (!guidance::drag_tracking(m.nominal.control))
            r.fail("tune",
                   "'spec.tune' tunes the drag-tracking gains: spec.control must be of type drag_tracking");
        auto& tu = m.tune;
        tu.enabled = true;
        if (auto b = t->interval("zeta_bounds", Range::positive()))
            tu.zeta_lo = (*b)[0], tu.zeta_hi = (*b)[1];
        if (auto b = t->interval("omega_bounds_rad_s", Range::positive()))
            tu.omega_lo = (*b)[0], tu.omega_hi = (*b)[1];
        tu.population = t->whole("population", 15, Range::closed(7, 1000));  // pagmo's SADE needs at least 7
        tu.generations = t->whole("generations", 100, Range::closed(1, 100000));
        tu.cases = t->whole("cases", static_cast<double>(std::min<std::size_t>(m.samples, 10)),
                            Range::closed(1, 1e6));
        if (tu.cases > m.samples)
            t->fail("cases", "'spec.tune.cases' = " + std::to_string(tu.cases) + " exceeds spec.samples (" +
                                 std::to_string(m.samples) + ")");
        // Each evaluation of the tuner flies `cases` passes: the same work bound as optimize's.
        check_limit(*t, "generations",
                    static_cast<double>(tu.population) * static_cast<double>(tu.generations + 1) *
                        static_cast<double>(tu.cases),
                    vc.limits.max_evaluations,
                    "population x (generations + 1) x cases; agad --max-evaluations");
        tu.seed = static_cast<unsigned>(t->whole("seed", m.seed, Range::closed(0, 4294967295.0)));
        m.normalized["tune"] = {{"zeta_bounds", {tu.zeta_lo, tu.zeta_hi}},
                                {"omega_bounds_rad_s", {tu.omega_lo, tu.omega_hi}},
                                {"population", tu.population},
                                {"generations", tu.generations},
                                {"cases", tu.cases},
                                {"seed", tu.seed}};
    }
    read_success(r, vc, m);
    return m;
}

const std::vector<std::string> stat_keys = {"velocity_bending_deg", "atmospheric_bending_deg",
                                            "v_inf_out_mps",        "inclination_out_deg",
                                            "max_g_load",           "max_heat_flux_w_cm2"};

// One sample's outcome as the result lists it (and as a chunk task stores it): index, the
// dispersed values and the end conditions of stat_keys with the exit reason.
json sample_entry(std::size_t i, const json& summary, const json& dispersed) {
    json e = {{"index", i}, {"dispersed", dispersed}};
    for (const auto& k : stat_keys) e[k] = summary.contains(k) ? summary[k] : json(nullptr);
    e["exit_reason"] = summary.contains("exit_reason") ? summary["exit_reason"] : json(nullptr);
    return e;
}

// The atmosphere's settings as the simulate reader fills them from the normalised spec's
// "atmosphere" (api/src/simulate_spec.cpp, read_atmosphere), so that a sample's density scale
// builds the model the reader would build from the edited spec.
AtmosphereSettings atmosphere_settings(const json& an, const BodyConstants& body) {
    AtmosphereSettings as;
    as.gas = gas_properties(body.composition, body.ratio_of_specific_heats);
    as.exponential = body.atmosphere;
    const std::string model = an.at("model").get<std::string>();
    if (model == "none") {
        as.model = AtmosphereSettings::Model::none;
    } else if (model == "exponential") {
        as.model = AtmosphereSettings::Model::exponential;
        as.exponential.rho0_kg_m3 = an.at("rho0_kg_m3").get<double>();
        as.exponential.h0_m = an.at("h0_m").get<double>();
        as.exponential.scale_height_m = an.at("scale_height_m").get<double>();
        as.exponential.temperature_k = an.at("temperature_k").get<double>();
    } else {
        as.model = AtmosphereSettings::Model::tabulated;
        as.table.altitude_m = an.at("altitude_m").get<std::vector<double>>();
        as.table.density_kg_m3 = an.at("density_kg_m3").get<std::vector<double>>();
        as.table.temperature_k = an.at("temperature_k").get<std::vector<double>>();
        if (an.contains("pressure_pa"))
            as.table.pressure_pa = an.at("pressure_pa").get<std::vector<double>>();
    }
    as.density_scale = an.at("density_scale").get<double>();
    return as;
}

// A sample's draws applied to the settings of the spec every sample starts from (no edit of the
// spec and no second reading of it per sample). Each value is the one the simulate
// reader computed from the spec edited by the same draws (the old way, kept in reread() for a draw
// outside the reader's ranges, so that the sample fails with the reader's own error): the entry
// state from its flight parameters (read_initial_state), the density scale into a model built
// from the same settings, and the coefficient scales.
class Dispersion {
public:
    // `base`: m.sample_base completed with its models, where every sample starts.
    Dispersion(const MonteCarloSpec& m, PreparedPass base)
        : m_m(m), m_base(std::move(base.spec)), m_models(std::move(base.models)) {
        m_base.normalized = json();  // not needed by a sample, and a deep copy each time
        const json& an = m.base["atmosphere"];
        m_density0 = an.at("density_scale").get<double>();
        m_cl0 = m.base["vehicle"].at("cl_scale").get<double>();
        m_cd0 = m.base["vehicle"].at("cd_scale").get<double>();
        if (on(2)) m_atmosphere = atmosphere_settings(an, m.sample_base.settings.body);
        const BodyConstants& body = m.sample_base.settings.body;
        m_gas = gas_properties(body.composition, body.ratio_of_specific_heats);
    }

    // The sample's spec and its dispersed values (the result's "dispersed"), and its models:
    // the nominal's aerodynamics, its own atmosphere where the draws change it.
    struct Drawn {
        SimulateSpec spec;
        json dispersed;
        PassModels models;
    };
    Drawn apply(const std::vector<double>& dr, std::size_t index) const {
        auto [spec, dispersed] = apply_draws(dr);
        Drawn out{std::move(spec), std::move(dispersed), m_models};
        if (!m_m.profiles.empty()) {
            // The sample's own engine picks its profile: the same whatever the threads or chunks.
            std::seed_seq seq{m_m.seed, static_cast<unsigned>(index & 0xffffffffu),
                              static_cast<unsigned>(index >> 32), 0x50726f66u};
            std::mt19937_64 rng(seq);
            const std::size_t k = static_cast<std::size_t>(rng() % m_m.profiles.size());
            AtmosphereSettings as;
            as.model = AtmosphereSettings::Model::tabulated;
            as.gas = m_gas;
            as.table = m_m.profiles[k];
            as.density_scale = out.dispersed.at("density_scale").get<double>();
            out.spec.settings.atmosphere = std::move(as);
            out.dispersed["density_profile"] = m_m.profile_names[k];
        }
        if (!(out.spec.settings.atmosphere == m_base.settings.atmosphere))
            out.models.atmosphere = build_atmosphere(out.spec.settings.atmosphere);
        if (const auto& gm = m_m.density_perturbation) {
            // The sample's own engine: the same profile whatever the threads or chunks.
            std::seed_seq seq{m_m.seed, static_cast<unsigned>(index & 0xffffffffu),
                              static_cast<unsigned>(index >> 32), 0x47617573u};
            std::mt19937_64 rng(seq);
            std::vector<double> x = gauss_markov_profile(*gm, rng);
            double rms = 0.0;
            for (double v : x) rms += v * v;
            out.dispersed["density_perturbation_rms"] = std::sqrt(rms / static_cast<double>(x.size()));
            out.models.atmosphere = perturbed_atmosphere(out.models.atmosphere, gm->step_m, std::move(x));
        }
        return out;
    }

    std::pair<SimulateSpec, json> apply_draws(const std::vector<double>& dr) const {
        const MonteCarloSpec& m = m_m;
        const json& st = m.base["initial_state"];
        const auto factor = [](double v) { return std::max(0.05, 1.0 + v); };
        const json fpa0 = st.value("flight_path_angle_deg", json(nullptr));
        const json v0 = st.value("velocity_mps", json(nullptr));
        const double fpa = on(0) ? fpa0.get<double>() + dr[0] : 0.0;
        const double v = on(1) ? v0.get<double>() + dr[1] : 0.0;
        const double density = on(2) ? m_density0 * factor(dr[2]) : m_density0;
        const double cl = on(3) ? m_cl0 * factor(dr[3]) : m_cl0;
        const double cd = on(4) ? m_cd0 * factor(dr[4]) : m_cd0;
        json dj = {{"flight_path_angle_deg", on(0) ? json(fpa) : fpa0},
                   {"velocity_mps", on(1) ? json(v) : v0},
                   {"density_scale", density},
                   {"cl_scale", cl},
                   {"cd_scale", cd}};
        // The reader's ranges (simulate_spec.cpp): outside them its error names the field.
        const bool in_range = (!on(0) || (fpa >= -90.0 && fpa <= 90.0)) &&
                              (!on(1) || (v >= 1.0 && v <= 1e6)) && (!on(3) || (cl > 0.0 && cl <= 100.0)) &&
                              (!on(4) || (cd > 0.0 && cd <= 100.0));
        if (!in_range) return {reread(dr), dj};
        SimulateSpec s = m_base;
        if (on(0) || on(1)) {
            FlightParameters fp;
            fp.altitude_m = st.at("altitude_m").get<double>();
            fp.speed_mps = on(1) ? v : v0.get<double>();
            fp.latitude_rad = st.at("latitude_deg").get<double>() * deg;
            fp.longitude_rad = st.at("longitude_deg").get<double>() * deg;
            fp.flight_path_angle_rad = (on(0) ? fpa : fpa0.get<double>()) * deg;
            fp.heading_rad = st.at("heading_deg").get<double>() * deg;
            const BodyConstants& body = s.settings.body;
            const double reference_radius =
                body.geodetic_altitude
                    ? radius_at_altitude_m(body, fp.latitude_rad, fp.altitude_m) - fp.altitude_m
                    : body.radius_m;
            s.settings.initial_state = inertial_state(
                fp, 0.0, body.rotation_rate_rad_s, reference_radius,
                st.at("velocity_frame") == "inertial" ? VelocityFrame::inertial : VelocityFrame::rotating);
        }
        if (on(2)) {
            AtmosphereSettings as = *m_atmosphere;
            as.density_scale = density;
            s.settings.atmosphere = as;
        }
        s.settings.vehicle.cl_scale = cl;
        s.settings.vehicle.cd_scale = cd;
        return {std::move(s), dj};
    }

private:
    bool on(std::size_t k) const { return m_m.sigma[k] > 0 || m_m.offset[k] != 0; }

    // The spec edited by the draws and read again: the reader's error for a value out of range.
    SimulateSpec reread(const std::vector<double>& dr) const {
        const MonteCarloSpec& m = m_m;
        json sj = m.base;
        auto& st = sj["initial_state"];
        if (on(0)) st["flight_path_angle_deg"] = st["flight_path_angle_deg"].get<double>() + dr[0];
        if (on(1)) st["velocity_mps"] = st["velocity_mps"].get<double>() + dr[1];
        auto scale = [&](json& obj, const char* key, double v) {
            obj[key] = (obj.contains(key) ? obj[key].get<double>() : 1.0) * std::max(0.05, 1.0 + v);
        };
        if (on(2)) scale(sj["atmosphere"], "density_scale", dr[2]);
        if (on(3)) scale(sj["vehicle"], "cl_scale", dr[3]);
        if (on(4)) scale(sj["vehicle"], "cd_scale", dr[4]);
        return complete_control(read_simulate_spec(sj, m.vc), m_models, m.vc);
    }

    const MonteCarloSpec& m_m;
    SimulateSpec m_base;
    PassModels m_models;
    double m_density0 = 1.0, m_cl0 = 1.0, m_cd0 = 1.0;
    std::optional<AtmosphereSettings> m_atmosphere;
    GasProperties m_gas;
};

// What the statistics need of a sample: its end conditions of stat_keys (absent: not a number)
// and its exit reason. A run that does not keep its samples holds only these, not a
// JSON entry per sample (~1.8 kB each, 16 MB for 10,000).
struct SampleStats {
    std::array<std::optional<double>, 6> values;
    std::optional<std::string> exit_reason;
    bool success = false;
    std::optional<double> correction_dv_mps;
};

SampleStats stats_of(const json& entry) {
    SampleStats st;
    for (std::size_t k = 0; k < stat_keys.size(); ++k)
        if (entry.contains(stat_keys[k]) && entry[stat_keys[k]].is_number())
            st.values[k] = entry[stat_keys[k]].get<double>();
    if (entry.contains("exit_reason") && entry["exit_reason"].is_string())
        st.exit_reason = entry["exit_reason"].get<std::string>();
    st.success = entry.value("success", false);
    if (entry.contains("correction_dv_mps") && entry["correction_dv_mps"].is_number())
        st.correction_dv_mps = entry["correction_dv_mps"].get<double>();
    return st;
}

// The samples of a run in order: their statistics, and their entries when they are kept.
struct Outcomes {
    std::vector<SampleStats> stats;
    std::vector<json> entries;
};

// What every sample shares: the reference pass, the drag profile and the dispersions drawn.
// Built the same way by the whole job and by each chunk of it, so a chunk flies exactly the
// samples the whole job would.
class Samples {
public:
    Samples(MonteCarloSpec& m, std::size_t draws_needed, const JobContext& ctx)
        : m_m(m),
          m_nominal(prepare_nominal(m, ctx)),
          m_dispersion(m, prepare_sample_base(m, m_nominal, ctx)) {
        // The reference: the drag profile is recorded once on the nominal pass (nominal state,
        // atmosphere and coefficients) and shared by every sample.
        SimulateSpec& nom = m.nominal;
        try {
            m_drag_ref = resolve_drag_reference(nom.control, nom.settings, m_nominal);
        } catch (const guidance::DragReferenceError& e) {
            throw RunError(e.what());
        }
        SimulationSettings ref_settings = nom.settings;
        ref_settings.record_trajectory = false;
        const auto* tracking = guidance::drag_tracking(nom.control);
        auto ref_ctl = tracking && tracking->reference_control
                           ? make_controller(*tracking->reference_control, ref_settings, m_nominal)
                           : make_controller(nom.control, ref_settings, m_nominal);
        const SimulationResult ref_result = simulate(ref_settings, m_nominal, *ref_ctl);
        if (ref_result.summary.exit_reason == ExitReason::step_size_collapsed)
            throw RunError("the reference pass: " + ref_result.message);
        reference_summary = ref_result.summary;
        reference = summary_json(ref_result.summary, nom.body_name);
        ctx.check_cancel();
        set_target(m);
        // Every sample's dispersions from one engine, in sample order: the same seed gives the
        // same samples whatever the number of threads or chunks (a chunk draws the samples
        // before its own and drops them; the normal distribution's rejection sampling makes the
        // engine's use per draw variable, so the sequence cannot be skipped).
        std::mt19937_64 rng(m.seed);
        std::normal_distribution<double> normal(0.0, 1.0);
        m_draws.assign(draws_needed, std::vector<double>(dispersion_keys.size()));
        for (auto& row : m_draws)
            for (std::size_t k = 0; k < row.size(); ++k) row[k] = m.offset[k] + m.sigma[k] * normal(rng);
    }

    PassSummary reference_summary;
    json reference;  // reference_summary as the result lists it
    json target;     // what a sample is judged against (the result's summary.success.criteria)
    std::atomic<bool> stop{false};

    // A sample's verdict added to its entry: "success" (spec.success's criteria) and
    // "correction_dv_mps", the impulse that turns its V-inf out vector into the target's (the
    // heliocentric velocity it misses by, in the patched-conic picture; null when it does not
    // leave on a hyperbola or the target does not).
    void judge(const PassSummary& s, json& entry) const {
        const auto& su = m_m.success;
        const bool left = s.exit_reason == ExitReason::exited_atmosphere && s.conic_out.hyperbolic();
        json dv = nullptr;
        if (left && m_target_vector) {
            const Vec3 v = s.conic_out.v_inf_mps * outgoing_asymptote(s.conic_out);
            dv = (v - *m_target_vector).norm();
        }
        bool ok = left;
        ok = ok && std::abs(s.velocity_bending_rad / deg - m_bending_deg) <= su.bending_tol_deg;
        ok = ok && std::abs(s.conic_out.inclination_rad / deg - m_inclination_deg) <= su.inclination_tol_deg;
        if (su.v_inf_tol_mps) ok = ok && std::abs(s.conic_out.v_inf_mps - m_v_inf_mps) <= *su.v_inf_tol_mps;
        if (su.max_g_load) ok = ok && s.max_g_load <= *su.max_g_load;
        if (su.max_heat_flux_w_cm2) ok = ok && s.max_heat_flux_w_m2 * 1e-4 <= *su.max_heat_flux_w_cm2;
        if (su.max_heat_load_j_cm2) ok = ok && s.heat_load_j_m2 * 1e-4 <= *su.max_heat_load_j_cm2;
        entry["success"] = ok;
        entry["correction_dv_mps"] = dv;
    }

    bool tracking() const { return m_drag_ref != nullptr; }

    // One dispersed sample flown with the tracker's gains (ζ, ω): its pass summary and dispersed values.
    std::pair<PassSummary, json> fly(std::size_t i, double zeta, double omega) {
        const SimulateSpec& nom = m_m.nominal;
        auto [s, dj, models] = m_dispersion.apply(m_draws[i], i);
        if (m_drag_ref) {
            auto& t = std::get<guidance::DragTrackingLawSettings>(s.control);
            t.drag_reference = m_drag_ref;
            // the guidance's own model stays nominal
            t.tracking.model = std::get<guidance::DragTrackingLawSettings>(nom.control).tracking.model;
            t.tracking.zeta = zeta;
            t.tracking.omega_rad_s = omega;
        }
        s.settings.record_trajectory = false;
        s.settings.cancelled = [&] { return stop.load(); };
        // The predictor-corrector's onboard model is the nominal atmosphere (the spec's as read),
        // not the sample's dispersed truth.
        if (auto* pc = std::get_if<guidance::PredictorCorrectorSettings>(&s.control))
            if (!pc->onboard.atmosphere) pc->onboard.atmosphere = m_nominal.atmosphere;
        auto c = make_controller(s.control, s.settings, models);
        const SimulationResult r = simulate(s.settings, models, *c);
        if (r.summary.exit_reason == ExitReason::step_size_collapsed) throw RunError(r.message);
        return {r.summary, dj};
    }

    // Samples [first, first + count) on the spec's threads, in order (their entries only when
    // `keep`); reports progress0 .. progress0 + span. Throws Cancelled, RunError naming the
    // lowest-numbered sample that failed for a reason written for users, or a bug's own exception
    // as it is (the executor rethrows the failure of the lowest index, aga/executor.hpp).
    Outcomes fly_range(std::size_t first, std::size_t count, double zeta, double omega, const JobContext& ctx,
                       double progress0, double span, bool keep) {
        Outcomes out;
        out.stats.resize(count);
        if (keep) out.entries.resize(count);
        bool cancelled = false;
        ParallelOptions on_threads;
        on_threads.threads = static_cast<unsigned>(m_m.threads);
        on_threads.cancelled = [&] { return stop.load(); };
        // The job's own callbacks are used from this thread only.
        on_threads.supervise = [&](const ParallelRun& run) {
            while (!run.finished() && !stop) {
                std::this_thread::sleep_for(std::chrono::milliseconds(20));
                if (ctx.cancelled && ctx.cancelled()) {
                    cancelled = true;
                    stop = true;  // the samples in flight stop too (their simulations poll it)
                }
                ctx.report(progress0 + span * static_cast<double>(run.done()) / static_cast<double>(count));
                ctx.report_detail({{"phase", "samples"}, {"samples_done", run.done()}, {"samples", count}});
            }
        };
        const auto sample = [&](std::size_t j) {
            try {
                const auto [summary, dispersed] = fly(first + j, zeta, omega);
                json entry = sample_entry(first + j, summary_json(summary, m_m.nominal.body_name), dispersed);
                judge(summary, entry);
                out.stats[j] = stats_of(entry);
                if (keep) out.entries[j] = std::move(entry);
            } catch (const RunError& e) {
                throw RunError("sample " + std::to_string(first + j) + ": " + e.what());
            } catch (const aga::ComputationError& e) {
                throw RunError("sample " + std::to_string(first + j) + ": " + e.what());
            }
        };
        std::exception_ptr failure;  // a sample's; cancellation is reported before it
        try {
            parallel_for(count, sample, on_threads);
        } catch (...) {
            failure = std::current_exception();
        }
        if (cancelled || (ctx.cancelled && ctx.cancelled())) throw Cancelled();
        if (failure) std::rethrow_exception(failure);
        return out;
    }

private:
    // The nominal pass's models; m.nominal completed with them.
    static PassModels prepare_nominal(MonteCarloSpec& m, const JobContext& ctx) {
        PreparedPass p = prepare_pass(m.nominal, ctx);
        m.nominal = std::move(p.spec);
        return p.models;
    }
    // The samples' start: the nominal's models but for an atmosphere swapped in by the dispersions.
    static PreparedPass prepare_sample_base(const MonteCarloSpec& m, const PassModels& nominal,
                                            const JobContext& ctx) {
        PassModels models = nominal;
        if (!(m.sample_base.settings.atmosphere == m.nominal.settings.atmosphere))
            models.atmosphere = build_pass_models(m.sample_base, ctx.build_progress()).atmosphere;
        SimulateSpec base = complete_control(m.sample_base, models, m.vc);
        // The predictor-corrector's onboard model stays the nominal one (read_montecarlo_spec).
        auto* pc = std::get_if<guidance::PredictorCorrectorSettings>(&base.control);
        const auto* nominal_pc = std::get_if<guidance::PredictorCorrectorSettings>(&m.nominal.control);
        if (pc && nominal_pc) pc->onboard = nominal_pc->onboard;
        return {std::move(base), std::move(models)};
    }

    // The target: the pass of spec.success.reference, else the law's own targets (the
    // predictor-corrector's; its default inclination is the one it starts with) and the nominal
    // pass, else the result's reference pass; spec.success's target_* override each figure.
    void set_target(const MonteCarloSpec& m) {
        const auto& su = m.success;
        PassSummary tp = reference_summary;
        std::string source = "reference";
        if (su.reference) {
            // The nominal's settings with another control: the nominal's models complete and fly it.
            SimulateSpec ref;
            try {
                ref = complete_control(*su.reference, m_nominal, m.vc);
            } catch (ValidationError& e) {
                std::string f = e.field();
                if (f.rfind("spec.control", 0) == 0) f = "spec.success.reference" + f.substr(12);
                throw ValidationError(f, e.what());
            }
            SimulationSettings rs = ref.settings;
            rs.record_trajectory = false;
            auto c = make_controller(ref.control, rs, m_nominal);
            const SimulationResult r = simulate(rs, m_nominal, *c);
            if (r.summary.exit_reason != ExitReason::exited_atmosphere || !r.summary.conic_out.hyperbolic())
                throw RunError("spec.success.reference: the target pass does not leave on a hyperbola (" +
                               std::string(exit_reason_name(r.summary.exit_reason)) + ")");
            tp = r.summary;
            source = "success.reference";
        }
        m_bending_deg = tp.velocity_bending_rad / deg;
        m_inclination_deg = tp.conic_out.inclination_rad / deg;
        m_v_inf_mps = tp.conic_out.v_inf_mps;
        if (tp.exit_reason == ExitReason::exited_atmosphere && tp.conic_out.hyperbolic())
            m_target_vector = tp.conic_out.v_inf_mps * outgoing_asymptote(tp.conic_out);
        const auto* pc = std::get_if<guidance::PredictorCorrectorSettings>(&m.nominal.control);
        if (pc && !su.reference) {
            m_bending_deg = pc->target_bending_rad / deg;
            m_inclination_deg = pc->target_inclination_rad ? *pc->target_inclination_rad / deg
                                                           : reference_summary.conic_in.inclination_rad / deg;
            source = "control";
        }
        if (su.target_bending_deg) m_bending_deg = *su.target_bending_deg;
        if (su.target_inclination_deg) m_inclination_deg = *su.target_inclination_deg;
        if (su.target_v_inf_mps) m_v_inf_mps = *su.target_v_inf_mps;
        target = m.normalized.at("success");
        target.erase("reference");
        target["velocity_bending_deg"] = finite_or_null(m_bending_deg);
        target["inclination_out_deg"] = finite_or_null(m_inclination_deg);
        target["v_inf_out_mps"] = finite_or_null(m_v_inf_mps);
        target["target_from"] = source;
    }

    MonteCarloSpec& m_m;
    PassModels m_nominal;
    double m_bending_deg = 0.0, m_inclination_deg = 0.0, m_v_inf_mps = 0.0;
    std::optional<Vec3> m_target_vector;
    Dispersion m_dispersion;
    std::shared_ptr<const guidance::DragReference> m_drag_ref;
    std::vector<std::vector<double>> m_draws;
};

// The result from every sample's entry in order: the statistics of Table 9.1 against the
// reference, the exit reasons, and the samples when kept. The whole job and the aggregate of its
// chunks both end here, so the two give the same document.
// Percentiles 50, 90, 99 (aga/statistics.hpp: linear between order statistics), the largest
// value, and their count; nulls without values.
json percentiles(const std::vector<double>& v) {
    json out = {{"count", v.size()}};
    for (const auto& [key, p] : {std::pair{"p50", 50.0}, {"p90", 90.0}, {"p99", 99.0}})
        out[key] = v.empty() ? json(nullptr) : json(percentile(v, p));
    out["max"] = v.empty() ? json(nullptr) : json(*std::max_element(v.begin(), v.end()));
    return out;
}

// The success statistics: the fraction of all samples that succeeded with its exact (Clopper-
// Pearson) 95 % interval, the percentiles of the absolute errors against the target of the
// samples that left the atmosphere, and of the correction impulse.
void success_statistics(const MonteCarloSpec& m, const json& target, const Outcomes& outcomes,
                        json& summary) {
    std::size_t k = 0;
    std::vector<double> dv;
    std::array<std::vector<double>, 3> errors;  // bending, |V-inf out|, inclination
    const std::array<std::pair<std::size_t, const char*>, 3> error_keys = {
        {{0, "velocity_bending_deg"}, {2, "v_inf_out_mps"}, {3, "inclination_out_deg"}}};
    for (const auto& o : outcomes.stats) {
        if (o.success) ++k;
        if (o.correction_dv_mps) dv.push_back(*o.correction_dv_mps);
        if (o.exit_reason != "exited_atmosphere") continue;
        for (std::size_t e = 0; e < error_keys.size(); ++e) {
            const auto& [index, key] = error_keys[e];
            const json& t = target.at(key);
            if (o.values[index] && t.is_number())
                errors[e].push_back(std::abs(*o.values[index] - t.get<double>()));
        }
    }
    const auto ci = clopper_pearson(k, m.samples);
    summary["successes"] = k;
    summary["success_fraction"] = static_cast<double>(k) / static_cast<double>(m.samples);
    summary["success_ci95"] = {ci[0], ci[1]};
    json ej = json::object();
    for (std::size_t e = 0; e < error_keys.size(); ++e) ej[error_keys[e].second] = percentiles(errors[e]);
    json dj = percentiles(dv);
    double mean = 0.0;
    for (double x : dv) mean += x;
    dj["mean"] = dv.empty() ? json(nullptr) : json(mean / static_cast<double>(dv.size()));
    // One object beside the per-quantity statistics (which a reader lays out as one matrix).
    summary["success"] = {{"criteria", target}, {"errors", ej}, {"correction_dv_mps", dj}};
}

JobOutput assemble(const MonteCarloSpec& m, const json& reference, const json& target,
                   const Outcomes& outcomes, const json& tuning, double zeta, double omega, double wall_s) {
    json stats = json::object();
    for (std::size_t i = 0; i < stat_keys.size(); ++i) {
        const std::string& k = stat_keys[i];
        std::vector<double> v;
        for (const auto& o : outcomes.stats)
            if (o.values[i]) v.push_back(*o.values[i]);
        json st = {{"reference", reference[k]}, {"count", v.size()}};
        if (!v.empty()) {
            double mean = 0.0;
            for (double x : v) mean += x;
            mean /= static_cast<double>(v.size());
            double var = 0.0;
            for (double x : v) var += (x - mean) * (x - mean);
            const double sd = v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0;
            st["mean"] = mean;
            st["std"] = sd;
            st["min"] = *std::min_element(v.begin(), v.end());
            st["max"] = *std::max_element(v.begin(), v.end());
            if (reference[k].is_number()) {
                const double ref = reference[k].get<double>();
                st["difference"] = mean - ref;
                st["difference_pct"] =
                    ref != 0.0 ? finite_or_null(100.0 * (mean - ref) / ref) : json(nullptr);
            }
        } else {
            st["mean"] = st["std"] = st["min"] = st["max"] = nullptr;
        }
        stats[k] = st;
    }
    json exits = json::object();
    for (const auto& o : outcomes.stats) {
        const std::string e = o.exit_reason.value_or("?");
        exits[e] = exits.value(e, 0) + 1;
    }
    json summary = stats;
    summary["samples"] = m.samples;
    summary["exit_reasons"] = exits;
    summary["threads"] = m.threads;
    summary["wall_s"] = wall_s;
    success_statistics(m, target, outcomes, summary);
    JobOutput res;
    res.result = {{"summary", summary}, {"reference", reference}, {"spec", m.normalized}};
    // The dispersed passes' answer: how many left the atmosphere, the spread of the bending and
    // V-infinity out, and the worst load and heat flux of any sample.
    const auto stat = [&](const char* key, const char* which) { return summary.at(key).at(which); };
    const double left = static_cast<double>(exits.value("exited_atmosphere", 0));
    res.result["headline"] = json::array(
        {headline_item("samples", "samples", m.samples),
         headline_item("exited_fraction", "left the atmosphere", m.samples ? left / m.samples : 0.0,
                       "fraction"),
         headline_item("velocity_bending_mean_deg", "velocity bending, mean",
                       stat("velocity_bending_deg", "mean"), "deg"),
         headline_item("velocity_bending_std_deg", "velocity bending, standard deviation",
                       stat("velocity_bending_deg", "std"), "deg"),
         headline_item("v_inf_out_mean_mps", "V-infinity out, mean", stat("v_inf_out_mps", "mean"), "m/s"),
         headline_item("max_g_load_max", "peak load, worst sample", stat("max_g_load", "max"), "g0"),
         headline_item("max_heat_flux_max_w_cm2", "peak heat flux, worst sample",
                       stat("max_heat_flux_w_cm2", "max"), "W/cm^2")});
    if (!tuning.is_null()) {
        res.result["tuning"] = tuning;
        res.result["summary"]["zeta"] = zeta;
        res.result["summary"]["omega_rad_s"] = omega;
    }
    if (m.keep_samples) res.result["samples"] = outcomes.entries;
    return res;
}

// The chunks of a montecarlo with chunk_samples: [first, first + count) each. Not with
// tuning: the tuned gains are an input of every sample, so the chunks would each repeat the
// tuning; such a run stays one job.
std::vector<std::pair<std::size_t, std::size_t>> chunks_of(const MonteCarloSpec& m) {
    std::vector<std::pair<std::size_t, std::size_t>> out;
    if (m.chunk_samples == 0 || m.tune.enabled) return out;
    for (std::size_t first = 0; first < m.samples; first += m.chunk_samples)
        out.emplace_back(first, std::min(m.chunk_samples, m.samples - first));
    return out;
}

// The samples, the nominal pass, and the tuner's evaluations (each flies tune.cases passes).
double montecarlo_passes(const MonteCarloSpec& m) {
    double n = static_cast<double>(m.samples) + 1.0;
    if (m.tune.enabled)
        n += static_cast<double>(m.tune.population) * static_cast<double>(m.tune.generations + 1) *
             static_cast<double>(m.tune.cases);
    return n;
}

struct ChunkSpec {
    MonteCarloSpec m;
    std::size_t first = 0, count = 0;
    json normalized;
};

ChunkSpec read_chunk_spec(const json& spec, const ValidationContext& vc) {
    const Reader r(spec, "spec", vc);
    r.allow_only({"montecarlo", "first", "count"});
    ChunkSpec c;
    try {
        c.m = read_montecarlo_spec(r.raw("montecarlo"), vc);
    } catch (const ValidationError& e) {
        throw ValidationError(
            "spec.montecarlo" + e.field().substr(std::min<std::size_t>(4, e.field().size())), e.what());
    }
    if (c.m.tune.enabled) r.fail("montecarlo", "a chunk of a montecarlo with 'tune' is not run on its own");
    const double n = static_cast<double>(c.m.samples);
    (void)r.raw("first");  // both required
    (void)r.raw("count");
    c.first = r.whole("first", 0.0, Range::closed(0.0, n - 1.0));
    c.count = r.whole("count", 1.0, Range::closed(1.0, n - static_cast<double>(c.first)));
    c.normalized = {{"montecarlo", c.m.normalized}, {"first", c.first}, {"count", c.count}};
    return c;
}

}  // namespace

JobType make_montecarlo_job() {
    JobDef<MonteCarloSpec> t;
    t.passes = montecarlo_passes;
    t.name = "montecarlo";
    t.description =
        "a guided pass through dispersions of entry state, density, aerodynamics and perturbations";
    t.read = read_montecarlo_spec;
    t.normalised = [](const MonteCarloSpec& m) { return m.normalized; };
    t.warnings = [](const MonteCarloSpec& m) { return entry_warnings(m.nominal, false); };
    t.run = [](const MonteCarloSpec& spec, const JobContext& ctx) {
        const auto t0 = std::chrono::steady_clock::now();
        MonteCarloSpec m = spec;
        ctx.report(0.0);
        Samples samples(m, m.samples, ctx);
        const SimulateSpec& nom = m.nominal;

        // Tuning (Section 9.1): SADE over (ζ, ω) minimising the mean |θ - θ_ref| of the first
        // `cases` dispersed samples (180° for a sample that does not leave the atmosphere).
        double zeta = tracking_gains(nom.control).zeta, omega = tracking_gains(nom.control).omega_rad_s;
        json tuning;
        if (m.tune.enabled && samples.tracking()) {
            const auto& tu = m.tune;
            // θ in degrees as the result lists it (summary_json): the same numbers as the samples'.
            const double theta_ref = samples.reference_summary.atmospheric_bending_rad / deg;
            // SADE on one island of planning::run_islands: the objective runs in its thread, the
            // job's callbacks stay on this one (poll).
            std::atomic<long> evals{0};
            const double total = static_cast<double>(tu.population * (tu.generations + 1));
            auto objective = [&](const std::vector<double>& x) {
                if (samples.stop) return 1e12;
                ++evals;
                double sum = 0.0;
                for (std::size_t i = 0; i < tu.cases; ++i) {
                    const PassSummary o = samples.fly(i, x[0], x[1]).first;
                    const bool left = o.exit_reason == ExitReason::exited_atmosphere;
                    sum += left ? std::abs(o.atmospheric_bending_rad / deg - theta_ref) : 180.0;
                }
                return sum / static_cast<double>(tu.cases);
            };
            auto poll = [&] {
                if (ctx.cancelled && ctx.cancelled()) samples.stop = true;
                ctx.report(0.5 * std::min(1.0, static_cast<double>(evals.load()) / total));
                ctx.report_detail({{"phase", "tuning"},
                                   {"evaluations", evals.load()},
                                   {"evaluations_total", static_cast<long>(total)}});
            };
            const auto best =
                planning::minimise_sade(objective, {tu.zeta_lo, tu.omega_lo}, {tu.zeta_hi, tu.omega_hi},
                                        tu.population, tu.generations, tu.seed, poll);
            if (!samples.stop && ctx.cancelled && ctx.cancelled()) samples.stop = true;
            if (samples.stop) throw Cancelled();
            zeta = best.x[0];
            omega = best.x[1];
            tuning = {{"zeta", zeta},
                      {"omega_rad_s", omega},
                      {"mean_abs_theta_error_deg", best.f},
                      {"cases", tu.cases},
                      {"evaluations", evals.load()},
                      {"passes", evals.load() * static_cast<long>(tu.cases)}};
        }
        const double progress0 = tuning.is_null() ? 0.0 : 0.5;
        const Outcomes entries =
            samples.fly_range(0, m.samples, zeta, omega, ctx, progress0, 0.99 - progress0, m.keep_samples);
        JobOutput res =
            assemble(m, samples.reference, samples.target, entries, tuning, zeta, omega,
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        ctx.report(1.0);
        return res;
    };
    // With chunk_samples, the daemon stores one montecarlo_chunk task per chunk, which
    // any host may lease; the aggregate joins their samples in order. Without it (or with
    // tuning) there are no tasks and the job runs as above.
    t.tasks = [](const MonteCarloSpec& m, const ValidationContext&) {
        std::vector<json> tasks;
        for (const auto& [first, count] : chunks_of(m))
            tasks.push_back({{"type", "montecarlo_chunk"},
                             {"spec", {{"montecarlo", m.normalized}, {"first", first}, {"count", count}}}});
        return tasks;
    };
    t.aggregate = [](const MonteCarloSpec& m, const std::vector<TaskResult>& results, const JobContext&) {
        const auto chunks = chunks_of(m);
        if (results.size() != chunks.size())
            throw std::logic_error("montecarlo: " + std::to_string(results.size()) + " chunk outcomes for " +
                                   std::to_string(chunks.size()) + " chunks");
        Outcomes entries;
        entries.stats.reserve(m.samples);
        double wall_s = 0.0;
        for (std::size_t c = 0; c < results.size(); ++c) {
            // A failed sample fails the whole run, as it does without chunks.
            if (!results[c].succeeded) throw_task_failure(results[c]);
            const json& samples = results[c].result.at("samples");
            if (samples.size() != chunks[c].second)
                throw std::logic_error("montecarlo: chunk " + std::to_string(c) + " has " +
                                       std::to_string(samples.size()) + " samples");
            for (const auto& e : samples) {
                entries.stats.push_back(stats_of(e));
                if (m.keep_samples) entries.entries.push_back(e);
            }
            wall_s += results[c].result.value("wall_s", 0.0);
        }
        // wall_s: the chunks' own run times added (their work; the hosts ran them in parallel).
        return assemble(m, results.front().result.at("reference"), results.front().result.at("target"),
                        entries, json(), tracking_gains(m.nominal.control).zeta,
                        tracking_gains(m.nominal.control).omega_rad_s, wall_s);
    };
    return erase_job(std::move(t));
}

// One chunk of a montecarlo's samples (a task of a fanned-out montecarlo): its sample entries,
// the reference pass and its own run time.
JobType make_montecarlo_chunk_job() {
    JobDef<ChunkSpec> t;
    t.passes = [](const ChunkSpec& c) { return static_cast<double>(c.count); };
    t.name = "montecarlo_chunk";
    t.description =
        "samples [first, first + count) of a montecarlo spec (the task of a montecarlo with chunk_samples)";
    t.read = read_chunk_spec;
    t.normalised = [](const ChunkSpec& c) { return c.normalized; };
    t.run = [](const ChunkSpec& spec, const JobContext& ctx) {
        const auto t0 = std::chrono::steady_clock::now();
        ChunkSpec c = spec;
        ctx.report(0.0);
        Samples samples(c.m, c.first + c.count, ctx);
        const auto tr = tracking_gains(c.m.nominal.control);
        json entries =
            samples.fly_range(c.first, c.count, tr.zeta, tr.omega_rad_s, ctx, 0.0, 0.99, true).entries;
        JobOutput out;
        out.result = {
            {"samples", std::move(entries)},
            {"reference", samples.reference},
            {"target", samples.target},
            {"first", c.first},
            {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
        ctx.report(1.0);
        return out;
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
