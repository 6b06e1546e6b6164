// `patch` (docs/api.md, docs/patch.md): an interplanetary arrival turned into an entry by B-plane
// targeting, flown as an aerogravity assist (AGA, with the spec's control) and as a gravity assist
// (GA, atmosphere off, as the seed does for its GA columns, Section 8.1), and patched back to the
// heliocentric trajectory. Formulas and sources: docs/patch.md. The spec is read in
// patch_spec.cpp, the leg itself is core's (aga/patch/leg.hpp), the embedded optimisation is in
// patch_optimize.cpp and the result document in patch_result.cpp.
#include <cmath>

#include "aga/api/errors.hpp"
#include "aga/api/jobs.hpp"
#include "aga/constants.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "patch_run.hpp"

namespace aga::api {

namespace patch_job {

namespace eph = aga::ephemeris;
namespace {
constexpr double deg = constants::deg;
}  // namespace

void PatchRun::note_source(const std::string& s) {
    if (sources.find(s) == std::string::npos) sources += (sources.empty() ? "" : ", ") + s;
}

State PatchRun::planet(int id, double et, const std::string& field) {
    try {
        const eph::SourcedState st = e.state(id, 10, et, 1, mode);
        note_source(st.source);
        return st.state;
    } catch (const eph::EphemerisError& ex) {
        throw ValidationError(field, std::string("ephemeris: ") + ex.what() +
                                         (loaded && loaded->has_spk() && choice == "auto"
                                              ? " (kernels are loaded, so the built-in ephemeris is not "
                                                "used; set \"ephemeris\": \"builtin\" to use it)"
                                              : ""));
    }
}

SimulateSpec PatchRun::pass_spec(const patch::LegEntry& en) {
    const State pci = patch::rotate_state(body.equator_from_j2000(en.epoch_tdb_s), en.j2000);
    SimulateSpec s = simulate_spec_at(job.pass, en.epoch_tdb_s, pci, choice, vc);
    if (!s.ephemeris_source.empty()) note_source(s.ephemeris_source);
    return s;
}

namespace {

// An spk arrival: the spacecraft's planetocentric J2000 state from the loaded kernels.
State spk_state(PatchRun& run, const SpkArrival& a, json& arrival_out) {
    const std::string epoch_field = "spec.arrival.epoch";
    const BodyConstants& b = run.body.constants;
    eph::SourcedState st;
    try {
        if (!run.loaded || !run.loaded->has_spk())
            throw ValidationError("spec.arrival.target",
                                  "an 'spk' arrival needs kernels (run agad or aga with --kernels PATH)");
        st = run.loaded->state(a.target, std::to_string(b.naif_id), run.p.epoch_tdb_s, "J2000",
                               eph::EphemerisMode::kernels);
    } catch (const eph::EphemerisError& ex) {
        throw ValidationError(epoch_field, std::string("ephemeris: ") + ex.what());
    }
    run.note_source(st.source);
    const State& rel = st.state;
    const double soi = run.body.sphere_of_influence_m;
    if (rel.head<3>().norm() > soi)
        throw ValidationError(epoch_field, "the spacecraft is " + std::to_string(rel.head<3>().norm()) +
                                               " m from " + b.name + ", outside its sphere of influence (" +
                                               std::to_string(soi) + " m)");
    if (rel.head<3>().dot(rel.tail<3>()) >= 0.0)
        throw ValidationError(
            epoch_field,
            "the spacecraft is already past closest approach at this epoch; give an epoch before it");
    arrival_out["spacecraft_state_j2000"] = {{"position_m", vec(rel.head<3>())},
                                             {"velocity_mps", vec(rel.tail<3>())}};
    return rel;
}

// A Lambert arrival: the heliocentric transfer from the departure body; V-infinity in J2000.
Vec3 lambert_v_inf(PatchRun& run, const LambertArrival& l, json& arrival_out) {
    const double mu_sun = builtin_body("Sun")->mu_m3_s2;
    const double epoch = run.p.epoch_tdb_s;
    const Mat3 ecl = patch::ecliptic_from_j2000();
    int dep_id = 0;
    try {
        dep_id = run.e.body_id(l.departure_body);
    } catch (const eph::EphemerisError& ex) {
        throw ValidationError("spec.arrival.departure_body", ex.what());
    }
    const double t0 = l.departure_epoch_tdb_s;
    const State s0 = patch::rotate_state(ecl, run.planet(dep_id, t0, "spec.arrival.departure_epoch"));
    const State s1 = patch::rotate_state(ecl, run.planet_at_epoch);
    const int n = l.revolutions;
    std::vector<patch::LambertSolution> sols;
    try {
        sols = patch::solve_lambert(s0.head<3>(), s1.head<3>(), epoch - t0, mu_sun, l.retrograde, n);
    } catch (const std::exception& ex) {
        throw ValidationError("spec.arrival", std::string("Lambert: ") + ex.what());
    }
    const patch::LambertSolution* sol = nullptr;
    for (const auto& s : sols) {
        if (s.revolutions != n) continue;
        if (!sol || n == 0)
            sol = &s;
        else if (l.right_branch)
            sol = &s;  // the second of the pair
    }
    if (!sol)
        throw ValidationError(
            "spec.arrival.revolutions",
            "no " + std::to_string(n) + "-revolution Lambert solution for this time of flight");
    arrival_out["lambert"] = {{"departure_v_inf_mps", (sol->v1_mps - s0.tail<3>()).norm()},
                              {"arrival_v_inf_mps", (sol->v2_mps - s1.tail<3>()).norm()},
                              {"departure_velocity_ecliptic_mps", vec(sol->v1_mps)},
                              {"arrival_velocity_ecliptic_mps", vec(sol->v2_mps)},
                              {"revolutions", sol->revolutions},
                              {"time_of_flight_s", epoch - t0}};
    return ecl.transpose() * (sol->v2_mps - s1.tail<3>());
}

}  // namespace

patch::Approach resolve_arrival(PatchRun& run, json& arrival_out) {
    const BodyConstants& b = run.body.constants;
    const double mu = b.mu_m3_s2, epoch = run.p.epoch_tdb_s;
    const Mat3 ecl = patch::ecliptic_from_j2000();
    patch::Approach ap;
    ap.epoch_tdb_s = epoch;
    ap.closest_approach_tdb_s = epoch;
    // A planetocentric J2000 state: V-infinity, the B-plane and the closest approach.
    auto from_planetocentric = [&](const State& rel_j2000, double et, const std::string& field) {
        const auto bp = patch::b_plane_from_state(rel_j2000, mu, run.body.pole_j2000);
        if (!bp)
            throw ValidationError(field, "the arrival is not a hyperbola about " + b.name +
                                             " (V-infinity too small: energy " +
                                             std::to_string(0.5 * rel_j2000.tail<3>().squaredNorm() -
                                                            mu / rel_j2000.head<3>().norm()) +
                                             " J/kg)");
        ap.v_inf_mps = bp->v_inf_mps;
        ap.b_plane_angle_rad = bp->angle_rad;
        ap.b_m = bp->b_m;
        const double rn = rel_j2000.head<3>().norm();
        const bool before = rel_j2000.head<3>().dot(rel_j2000.tail<3>()) < 0.0;
        const double tp = patch::hyperbolic_time_from_periapsis(mu, bp->v_inf, bp->periapsis_radius_m,
                                                                std::max(rn, bp->periapsis_radius_m), before);
        ap.closest_approach_tdb_s = et - tp;
    };
    if (std::holds_alternative<EntryStateArrival>(run.p.arrival)) {
        const State pci = *run.job.entry_state;
        const State j2 = patch::rotate_state(run.body.equator_from_j2000(epoch).transpose(), pci);
        from_planetocentric(j2, epoch, "spec.arrival.initial_state");
        ap.given_entry = pci;
    } else if (const auto* h = std::get_if<HeliocentricArrival>(&run.p.arrival)) {
        State sc = State::Zero();
        sc << h->position_m, h->velocity_mps;
        if (h->ecliptic) sc = patch::rotate_state(ecl.transpose(), sc);
        const State rel = sc - run.planet_at_epoch;
        arrival_out["distance_from_body_m"] = rel.head<3>().norm();
        if (rel.head<3>().norm() < run.body.sphere_of_influence_m)
            from_planetocentric(rel, epoch, "spec.arrival.velocity_mps");
        else
            // Outside the sphere of influence only the relative velocity counts (zero-radius
            // patched conic, closest approach at the given epoch).
            ap.v_inf_mps = rel.tail<3>();
    } else if (const auto* v = std::get_if<VInfinityArrival>(&run.p.arrival)) {
        ap.v_inf_mps = v->v_inf_mps;
        if (v->ecliptic) ap.v_inf_mps = ecl.transpose() * ap.v_inf_mps;
        ap.b_plane_angle_rad = v->b_plane_angle_deg * deg;
    } else if (const auto* s = std::get_if<SpkArrival>(&run.p.arrival)) {
        from_planetocentric(spk_state(run, *s, arrival_out), epoch, "spec.arrival.target");
    } else {
        ap.v_inf_mps = lambert_v_inf(run, std::get<LambertArrival>(run.p.arrival), arrival_out);
    }
    if (!(ap.v_inf_mps.norm() > 1.0))
        throw ValidationError("spec.arrival", "V-infinity of " + std::to_string(ap.v_inf_mps.norm()) +
                                                  " m/s is too small for a hyperbolic pass");
    return ap;
}

}  // namespace patch_job

namespace {

using namespace patch_job;

// The run's ephemeris, body and targeting; then the optimisation (if any), the leg and the result.
JobOutput run_patch(const PatchJob& job, const JobContext& ctx, const IslandChoice& islands = {}) {
    const ValidationContext vc = ctx.validation();
    const json& spec = job.normalized;
    const std::string& choice = job.ephemeris;
    // The job context's kernels (null: none loaded).
    const eph::Ephemeris* loaded = ctx.ephemeris;
    if (choice == "kernels" && !(loaded && loaded->has_spk()))
        throw ValidationError("spec.ephemeris",
                              "'spec.ephemeris' = 'kernels' but no SPK kernels are loaded (start agad or aga "
                              "with --kernels PATH)");
    const eph::Ephemeris& e = (choice != "builtin" && loaded) ? *loaded : builtin_ephemeris();
    const auto mode = choice == "builtin" ? eph::EphemerisMode::builtin : eph::EphemerisMode::automatic;
    const PatchSpec& p = job.p;
    ctx.report(0.0);

    // The body: its constants, NAIF id, spin axis.
    const BodyConstants& body = job.pass.settings.body;
    PatchRun run{job, spec, p, ctx, vc, e, loaded, mode, choice, {}, State::Zero(), "", std::nullopt};
    run.body.constants = body;
    const int body_id = body.naif_id;
    run.body.equator_from_j2000 = [&e, body_id](double et) { return e.body_equator_inertial(body_id, et); };
    run.body.heliocentric_state = [&run, body_id](double et, const std::string& field) {
        return run.planet(body_id, et, field);
    };
    const double epoch = p.epoch_tdb_s;
    run.body.pole_j2000 =
        run.body.equator_from_j2000(epoch).transpose() * Vec3::UnitZ();  // spin axis in J2000
    run.planet_at_epoch = run.planet(body_id, epoch, "spec.arrival.epoch");
    run.body.sphere_of_influence_m = patch::sphere_of_influence_m(
        run.planet_at_epoch.head<3>().norm(), body.mu_m3_s2, builtin_body("Sun")->mu_m3_s2);

    // 1. The arrival as a planetocentric J2000 approach; 2. the targeting (by flight-path angle at
    // the interface or by periapsis altitude).
    json arrival_out = json::object();
    const patch::Approach approach = resolve_arrival(run, arrival_out);
    try {
        const patch::LegTargeting targeting(run.body, approach, p.targeting);
        if (p.optimize && p.optimize->fpa_bounds_rad) {
            // Both ends of the range must be reachable entries (a 400 naming the field, not a job
            // that silently searches a smaller range).
            const std::string fpa_field = "spec.optimize.flight_path_angle_bounds_deg";
            targeting.entry((*p.optimize->fpa_bounds_rad)[0], fpa_field);
            targeting.entry((*p.optimize->fpa_bounds_rad)[1], fpa_field);
        }
        patch::LegEntry entry = targeting.entry();
        ctx.report(0.1);
        ctx.check_cancel();

        // 3. The passes, in the planetocentric inertial frame frozen at the entry epoch (the
        // optimisation's control, when there is one).
        std::optional<Optimised> opt;
        if (p.optimize) {
            opt = optimise_pass(run, targeting, entry, islands);
            if (islands.only) {  // one island as a task: its champion is the task's result
                JobOutput out;
                out.result = opt->document;
                return out;
            }
            entry = opt->entry;
        }
        std::optional<PreparedPass> aga;
        patch::LegPasses passes;
        passes.fly = [&](const patch::LegEntry& en, const State&, bool atmosphere) {
            if (!aga) {
                if (opt) {
                    // The optimised control, complete (it is made of numbers).
                    aga = PreparedPass{run.pass_spec(en), run.models()};
                    aga->spec.control = opt->control;
                } else {
                    aga = run.prepared_pass(en);
                }
            }
            if (!atmosphere) {
                PreparedPass ga = without_atmosphere(*aga);
                // The OEM carries the GA pass as its second segment.
                if (p.oem) ga.spec.settings.record_trajectory = true;
                const SimulationResult r = fly_pass(ga, ctx);
                ctx.report(0.9);
                return r;
            }
            const SimulationResult r = fly_pass(*aga, ctx);
            ctx.report(0.95);
            return r;
        };
        // 4. Out: V-infinity after, patched at the planet or propagated to the sphere of influence;
        // 4b. onward to the next body, two-body about the Sun.
        std::optional<patch::OnwardSettings> onward;
        if (p.onward) {
            int next_id = 0;
            try {
                next_id = e.body_id(p.onward->body);
            } catch (const eph::EphemerisError& ex) {
                throw ValidationError("spec.onward.body", ex.what());
            }
            const auto next_const = builtin_body(p.onward->body);
            if (!next_const)
                throw ValidationError("spec.onward.body", "'spec.onward.body' = '" + p.onward->body +
                                                              "': no gravitational parameter known for it");
            onward = patch::OnwardSettings{
                next_const->mu_m3_s2, p.onward->max_days, p.onward->samples,
                [&run, next_id](double et) { return run.planet(next_id, et, "spec.onward.max_days"); }};
        }
        const patch::LegResult leg =
            patch::fly_leg(run.body, targeting.approach(), entry, p.patching, passes, onward);
        // 5. The result.
        JobOutput out = patch_result(run, targeting, leg, arrival_out, opt ? opt->document : json());
        ctx.report(1.0);
        return out;
    } catch (const patch::LegError& ex) {
        throw ValidationError(ex.field(), ex.what());
    }
}

}  // namespace

namespace {
// The GA and AGA passes, and an embedded optimisation's evaluations (population x
// (generations + 1) per island), one pass each.
double patch_passes(const PatchJob& j, std::size_t islands) {
    double n = 2.0;
    if (j.p.optimize)
        n += static_cast<double>(j.p.optimize->population) *
             static_cast<double>(j.p.optimize->generations + 1) * static_cast<double>(islands);
    return n;
}

}  // namespace

JobType make_patch_job() {
    JobDef<PatchJob> t;
    t.passes = [](const PatchJob& j) { return patch_passes(j, j.p.optimize ? j.p.optimize->islands : 0); };
    t.name = "patch";
    t.description =
        "leg patching: an arrival targeted into the atmosphere, AGA and GA passes, heliocentric before/after";
    t.read = read_patch_job;
    t.normalised = [](const PatchJob& job) { return job.normalized; };
    t.run = [](const PatchJob& job, const JobContext& ctx) { return run_patch(job, ctx); };
    // With optimize.island_tasks, one patch_island task per island; the aggregate
    // takes the islands' champions and flies the leg as the whole run does.
    t.tasks = [](const PatchJob& job, const ValidationContext&) {
        std::vector<json> tasks;
        if (!job.p.optimize || !job.p.optimize->island_tasks) return tasks;
        for (std::size_t k = 0; k < job.p.optimize->islands; ++k)
            tasks.push_back({{"type", "patch_island"}, {"spec", {{"patch", job.normalized}, {"island", k}}}});
        return tasks;
    };
    t.aggregate = [](const PatchJob& job, const std::vector<TaskResult>& results, const JobContext& ctx) {
        std::vector<planning::ScalarResult> champions;
        for (const auto& r : results) {
            if (!r.succeeded) throw_task_failure(r);
            planning::ScalarResult c;
            c.x = r.result.at("x").get<std::vector<double>>();
            c.f = r.result.at("f").get<double>();
            c.evaluations = r.result.at("evaluations").get<long>();
            champions.push_back(std::move(c));
        }
        IslandChoice choice;
        choice.given = &champions;
        return run_patch(job, ctx, choice);
    };
    return erase_job(std::move(t));
}

namespace {
struct PatchIsland {
    PatchJob patch;
    std::size_t island = 0;
};
}  // namespace

// Island k of a patch's embedded optimisation (a task of a patch with optimize.island_tasks):
// {"x", "f", "evaluations", "seed"} of its SADE champion.
JobType make_patch_island_job() {
    JobDef<PatchIsland> t;
    t.passes = [](const PatchIsland& i) { return patch_passes(i.patch, 1); };
    t.name = "patch_island";
    t.description =
        "island k of a patch spec's embedded optimisation (the task of a patch with island_tasks)";
    t.read = [](const json& spec, const ValidationContext& vc) {
        const Reader r(spec, "spec", vc);
        r.allow_only({"patch", "island"});
        PatchIsland i;
        try {
            i.patch = read_patch_job(r.raw("patch"), vc);
        } catch (const ValidationError& e) {
            throw ValidationError("spec.patch" + e.field().substr(std::min<std::size_t>(4, e.field().size())),
                                  e.what());
        }
        if (!i.patch.p.optimize)
            r.fail("patch",
                   "'spec.patch' has no 'optimize': a patch_island runs an island of its optimisation");
        (void)r.raw("island");  // required
        i.island =
            r.whole("island", 0.0, Range::closed(0.0, static_cast<double>(i.patch.p.optimize->islands - 1)));
        return i;
    };
    t.normalised = [](const PatchIsland& i) {
        return json{{"patch", i.patch.normalized}, {"island", i.island}};
    };
    t.run = [](const PatchIsland& i, const JobContext& ctx) {
        IslandChoice choice;
        choice.only = i.island;
        return run_patch(i.patch, ctx, choice);
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
