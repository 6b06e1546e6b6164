// `montecarlo` (CONTRACT.md): a guided pass flown through dispersions of the entry state, the
// atmosphere and the aerodynamics (Section 9.3), in parallel, with end-condition statistics
// against the reference in the layout of Table 9.1.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <random>
#include <thread>

#include "aga/api/jobs.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/constants.hpp"
#include "aga/planning/planner.hpp"

namespace aga::api {

namespace {

constexpr double deg = constants::deg;

// Dispersed quantities: a bias (offset) plus a normal 1-sigma spread.
const std::vector<std::string> dispersion_keys = {"flight_path_angle_deg", "velocity_mps", "density_scale",
                                                  "cl_scale", "cd_scale"};

struct MonteCarloSpec {
    json base;  // the simulate spec (with control) every sample starts from
    SimulateSpec nominal;
    std::size_t samples = 100;
    unsigned seed = 1;
    std::size_t threads = 0;
    bool keep_samples = true;
    std::vector<double> sigma, offset;  // per dispersion key
    // Optional tuning of the drag tracker's ζ and ω before the run (Section 9.1: SADE, population
    // 15, 100 generations, to match the reference's atmospheric bending angle).
    struct Tune {
        bool enabled = false;
        double zeta_lo = 0.1, zeta_hi = 2.0, omega_lo = 0.01, omega_hi = 0.5;
        std::size_t population = 15, generations = 100, cases = 10;
        unsigned seed = 1;
    } tune;
    json normalized;
};

MonteCarloSpec read_montecarlo_spec(const json& spec) {
    if (!spec.is_object()) throw ValidationError("spec", "'spec' must be an object");
    MonteCarloSpec m;
    json base = json::object();
    for (auto it = spec.begin(); it != spec.end(); ++it)
        if (it.key() != "samples" && it.key() != "seed" && it.key() != "threads" &&
            it.key() != "dispersions" && it.key() != "keep_samples" && it.key() != "tune")
            base[it.key()] = it.value();
    const Reader r(spec, "spec");
    m.nominal = read_simulate_spec(base, "spec", true);
    m.base = m.nominal.normalized;
    m.normalized = m.nominal.normalized;
    m.samples = r.whole("samples", 100.0, Range::closed(1.0, 1e6));
    check_limit(r, "samples", static_cast<double>(m.samples),
                static_cast<double>(current_limits().max_samples), "agad --max-samples");
    m.seed = static_cast<unsigned>(r.whole("seed", 1.0, Range::closed(0.0, 4294967295.0)));
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const double th = r.number("threads", static_cast<double>(hw), Range::closed(1.0, 1024.0));
    m.threads = std::min<std::size_t>(static_cast<std::size_t>(th), hw);
    m.keep_samples = r.boolean("keep_samples", true);
    m.normalized["samples"] = m.samples;
    m.normalized["seed"] = m.seed;
    m.normalized["threads"] = m.threads;
    m.normalized["keep_samples"] = m.keep_samples;

    static const json empty = json::object();
    const Reader d(r.has("dispersions") ? r.raw("dispersions") : empty, "spec.dispersions");
    d.allow_only({"flight_path_angle_deg", "velocity_mps", "density_scale", "cl_scale", "cd_scale",
                  "atmosphere", "perturbations"});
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
    if (d.has("atmosphere") || d.has("perturbations")) {
        try {
            m.base = read_simulate_spec(m.base, "spec", true).normalized;
        } catch (ValidationError& e) {
            std::string f = e.field();
            if (f.rfind("spec.atmosphere", 0) == 0 || f.rfind("spec.perturbations", 0) == 0)
                f = "spec.dispersions." + f.substr(5);
            throw ValidationError(f, e.what());
        }
    }
    m.normalized["dispersions"] = dn;
    if (auto t = r.optional_object("tune")) {
        t->allow_only({"zeta_bounds", "omega_bounds_rad_s", "population", "generations", "cases", "seed"});
        if (m.nominal.control.type != "drag_tracking")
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
                    current_limits().max_evaluations,
                    "population x (generations + 1) x cases; agad --max-evaluations");
        tu.seed = static_cast<unsigned>(t->whole("seed", m.seed, Range::closed(0, 4294967295.0)));
        m.normalized["tune"] = {{"zeta_bounds", {tu.zeta_lo, tu.zeta_hi}},
                                {"omega_bounds_rad_s", {tu.omega_lo, tu.omega_hi}},
                                {"population", tu.population},
                                {"generations", tu.generations},
                                {"cases", tu.cases},
                                {"seed", tu.seed}};
    }
    return m;
}

const std::vector<std::string> stat_keys = {"velocity_bending_deg", "atmospheric_bending_deg",
                                            "v_inf_out_mps",        "inclination_out_deg",
                                            "max_g_load",           "max_heat_flux_w_cm2"};

}  // namespace

JobType make_montecarlo_job() {
    JobType t;
    t.name = "montecarlo";
    t.description =
        "a guided pass through dispersions of entry state, density, aerodynamics and perturbations";
    t.validate = [](const json& spec) { return read_montecarlo_spec(spec).normalized; };
    t.run = [](const json& spec, const JobContext& ctx) {
        const auto t0 = std::chrono::steady_clock::now();
        MonteCarloSpec m = read_montecarlo_spec(spec);
        ctx.report(0.0);
        // The reference: the drag profile is recorded once on the nominal pass (nominal state,
        // atmosphere and coefficients) and shared by every sample.
        SimulateSpec& nom = m.nominal;
        const auto drag_ref = resolve_drag_reference(nom.control, nom.settings);
        const ControlSpec& ref_control =
            nom.control.reference_control ? *nom.control.reference_control : nom.control;
        SimulationSettings ref_settings = nom.settings;
        ref_settings.record_trajectory = false;
        auto ref_ctl = make_controller(ref_control, ref_settings);
        const json reference = summary_json(simulate(ref_settings, *ref_ctl).summary, nom.body_name);
        ctx.check_cancel();

        // Draw every sample's dispersions up front from one engine: the same seed gives the same
        // samples whatever the number of threads.
        std::mt19937_64 rng(m.seed);
        std::normal_distribution<double> normal(0.0, 1.0);
        std::vector<std::vector<double>> draws(m.samples, std::vector<double>(dispersion_keys.size()));
        for (auto& row : draws)
            for (std::size_t k = 0; k < row.size(); ++k) row[k] = m.offset[k] + m.sigma[k] * normal(rng);

        struct Outcome {
            json summary;
            json dispersed;
        };
        std::atomic<bool> stop{false};
        // One dispersed sample flown with the tracker's gains (ζ, ω).
        auto fly_sample = [&](std::size_t i, double zeta, double omega) {
            Outcome o;
            json sj = m.base;
            const auto& dr = draws[i];
            json dj = json::object();
            auto& st = sj["initial_state"];
            if (m.sigma[0] > 0 || m.offset[0] != 0)
                st["flight_path_angle_deg"] = st["flight_path_angle_deg"].get<double>() + dr[0];
            if (m.sigma[1] > 0 || m.offset[1] != 0)
                st["velocity_mps"] = st["velocity_mps"].get<double>() + dr[1];
            auto scale = [&](json& obj, const char* key, double v) {
                obj[key] = (obj.contains(key) ? obj[key].get<double>() : 1.0) * std::max(0.05, 1.0 + v);
            };
            if (m.sigma[2] > 0 || m.offset[2] != 0) scale(sj["atmosphere"], "density_scale", dr[2]);
            if (m.sigma[3] > 0 || m.offset[3] != 0) scale(sj["vehicle"], "cl_scale", dr[3]);
            if (m.sigma[4] > 0 || m.offset[4] != 0) scale(sj["vehicle"], "cd_scale", dr[4]);
            SimulateSpec s = read_simulate_spec(sj);
            if (drag_ref) {
                s.control.drag_reference = drag_ref;
                s.control.tracking.model =
                    nom.control.tracking.model;  // the guidance's own model stays nominal
                s.control.tracking.zeta = zeta;
                s.control.tracking.omega_rad_s = omega;
            }
            s.settings.record_trajectory = false;
            s.settings.cancelled = [&] { return stop.load(); };
            auto c = make_controller(s.control, s.settings);
            const SimulationResult r = simulate(s.settings, *c);
            o.summary = summary_json(r.summary, nom.body_name);
            dj["flight_path_angle_deg"] = st.value("flight_path_angle_deg", json(nullptr));
            dj["velocity_mps"] = st.value("velocity_mps", json(nullptr));
            dj["density_scale"] = sj["atmosphere"].value("density_scale", 1.0);
            dj["cl_scale"] = sj["vehicle"].value("cl_scale", 1.0);
            dj["cd_scale"] = sj["vehicle"].value("cd_scale", 1.0);
            o.dispersed = dj;
            return o;
        };

        // Tuning (Section 9.1): SADE over (ζ, ω) minimising the mean |θ - θ_ref| of the first
        // `cases` dispersed samples (180° for a sample that does not leave the atmosphere).
        double zeta = nom.control.tracking.zeta, omega = nom.control.tracking.omega_rad_s;
        json tuning;
        if (m.tune.enabled && drag_ref) {
            const auto& tu = m.tune;
            const double theta_ref = reference["atmospheric_bending_deg"].get<double>();
            long evals = 0;
            const double total = static_cast<double>(tu.population * (tu.generations + 1));
            auto objective = [&](const std::vector<double>& x) {
                if (stop || (ctx.cancelled && ctx.cancelled())) {
                    stop = true;
                    return 1e12;
                }
                ctx.report(0.5 * std::min(1.0, static_cast<double>(++evals) / total));
                double sum = 0.0;
                for (std::size_t i = 0; i < tu.cases; ++i) {
                    const Outcome o = fly_sample(i, x[0], x[1]);
                    const bool left = o.summary.value("exit_reason", "") == "exited_atmosphere";
                    sum += left ? std::abs(o.summary["atmospheric_bending_deg"].get<double>() - theta_ref)
                                : 180.0;
                }
                return sum / static_cast<double>(tu.cases);
            };
            const auto best =
                planning::minimise_sade(objective, {tu.zeta_lo, tu.omega_lo}, {tu.zeta_hi, tu.omega_hi},
                                        tu.population, tu.generations, tu.seed);
            if (stop) throw Cancelled();
            zeta = best.x[0];
            omega = best.x[1];
            tuning = {
                {"zeta", zeta},      {"omega_rad_s", omega}, {"mean_abs_theta_error_deg", best.f},
                {"cases", tu.cases}, {"evaluations", evals}, {"passes", evals * static_cast<long>(tu.cases)}};
        }
        const double progress0 = tuning.is_null() ? 0.0 : 0.5;

        std::vector<Outcome> out(m.samples);
        std::atomic<std::size_t> next{0}, done{0};
        std::mutex err_mutex;
        std::string error;
        auto worker = [&] {
            while (!stop) {
                const std::size_t i = next++;
                if (i >= m.samples) break;
                try {
                    out[i] = fly_sample(i, zeta, omega);
                } catch (const std::exception& e) {
                    std::lock_guard<std::mutex> lk(err_mutex);
                    if (error.empty()) error = "sample " + std::to_string(i) + ": " + e.what();
                    stop = true;
                }
                ++done;
            }
        };
        std::vector<std::thread> pool;
        for (std::size_t k = 0; k < m.threads; ++k) pool.emplace_back(worker);
        // The job's own callbacks are used from this thread only.
        bool cancelled = false;
        while (done < m.samples && !stop) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            if (ctx.cancelled && ctx.cancelled()) {
                cancelled = true;
                stop = true;
            }
            ctx.report(progress0 + (0.99 - progress0) * static_cast<double>(done.load()) /
                                       static_cast<double>(m.samples));
        }
        for (auto& th : pool) th.join();
        if (cancelled || (ctx.cancelled && ctx.cancelled())) throw Cancelled();
        if (!error.empty()) throw std::runtime_error(error);

        json stats = json::object();
        for (const auto& k : stat_keys) {
            std::vector<double> v;
            for (const auto& o : out)
                if (o.summary.contains(k) && o.summary[k].is_number())
                    v.push_back(o.summary[k].get<double>());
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
        for (const auto& o : out) {
            const std::string e = o.summary.value("exit_reason", "?");
            exits[e] = exits.value(e, 0) + 1;
        }
        json summary = stats;
        summary["samples"] = m.samples;
        summary["exit_reasons"] = exits;
        summary["threads"] = m.threads;
        summary["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        JobOutput res;
        res.result = {{"summary", summary}, {"reference", reference}, {"spec", m.normalized}};
        if (!tuning.is_null()) {
            res.result["tuning"] = tuning;
            res.result["summary"]["zeta"] = zeta;
            res.result["summary"]["omega_rad_s"] = omega;
        }
        if (m.keep_samples) {
            json samples = json::array();
            for (std::size_t i = 0; i < out.size(); ++i) {
                json e = {{"index", i}, {"dispersed", out[i].dispersed}};
                for (const auto& k : stat_keys) e[k] = out[i].summary[k];
                e["exit_reason"] = out[i].summary["exit_reason"];
                samples.push_back(e);
            }
            res.result["samples"] = samples;
        }
        ctx.report(1.0);
        return res;
    };
    return t;
}

}  // namespace aga::api
