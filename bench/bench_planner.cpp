// Google Benchmark: the chapter-7 planner and the chapter-9 Monte Carlo on this machine.
//   BM_PlannerGeneration       one MOEA/D generation of 100 trajectories (10 nodes, Mars 9 km/s)
//   BM_PlannerIslands/N        10 generations of population 100 on N thread islands (speed-up)
//   BM_PlannerFullRun          population 100, 10 nodes, 300 generations, 4 seeds (minutes:
//                              run it alone with --benchmark_filter=FullRun)
//   BM_PlannerScheduleReplay/G the CPU time of every island step of the full run's 4 islands
//                              (G generations each, an island per thread; 300 is the full
//                              run: minutes), replayed on 2 threads with a per-generation
//                              barrier and without one (the island runner's scheduler): the
//                              makespans and speed-ups as counters (load-independent, as they
//                              use each step's own CPU time)
//   BM_PlannerGenerationRk4, BM_PlannerFullRunRk4, BM_PlannerScheduleReplayRk4/G
//                              the same with RK4(3) (IntegratorMethod::rk4)
//   BM_PlannerMethodsAgree/G   one island, G generations, RKF4(5) and RK4(3): their answers' gaps
//   BM_MonteCarlo1000          1,000 drag-tracking samples with dispersions
// Figures are recorded in docs/guidance.md and docs/performance.md.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/planning/planner.hpp"

namespace {

using aga::api::json;

json mars_9kms() {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    return json::parse(in);
}

// method: "rkf78", the RKF7(8) examples/mars_9kms.json names (the baseline of the planner figures
// in docs/performance.md), "rkf45", the default chosen by evidence, or "rk4", RK4(3) on the
// instants (set in the core's settings: the spec reader offers it or not).
aga::planning::PlannerSettings planner(std::size_t generations, std::size_t islands,
                                       const std::string& method = "rkf78") {
    json spec = mars_9kms()["spec"];
    spec.erase("control");
    spec["integrator"].erase("method");
    aga::planning::PlannerSettings p;
    p.simulation = aga::api::read_simulate_spec(spec, {}, "spec", false).settings;
    p.simulation.integrator.method = aga::integrator_method_from_name(method).value();
    p.nodes = 10;
    p.population = 100;
    p.neighbourhood = 20;
    p.generations = generations;
    p.fpa_min_rad = -14.0 * std::numbers::pi / 180;
    p.fpa_max_rad = -10.0 * std::numbers::pi / 180;
    p.objectives = {{aga::planning::Objective::Kind::max_atmospheric_bending},
                    {aga::planning::Objective::Kind::min_inclination_error}};
    p.seeds.clear();
    for (std::size_t i = 0; i < islands; ++i) p.seeds.push_back(static_cast<unsigned>(1 + i));
    return p;
}

void run_planner(benchmark::State& state, std::size_t generations, std::size_t islands,
                 const std::string& method = "rkf78") {
    const auto p = planner(generations, islands, method);
    long evals = 0;
    aga::planning::PlannerResult res;
    for (auto _ : state) {
        res = aga::planning::plan(p);
        evals = res.evaluations;
        benchmark::DoNotOptimize(res.chosen.fitness.data());
    }
    // The answer, to compare methods for the same seeds: the chosen solution's objectives (the
    // atmospheric bending and the inclination error, deg), its velocity bending delta and V-inf+,
    // and the best bending on the front.
    if (res.chosen.objectives.size() == 2) {
        state.counters["chosen_bending_deg"] = -res.chosen.objectives[0];
        state.counters["chosen_incl_err_deg"] = res.chosen.objectives[1];
        state.counters["chosen_delta_deg"] =
            res.chosen.summary.velocity_bending_rad * 180.0 / std::numbers::pi;
        state.counters["chosen_vinf_mps"] = res.chosen.summary.conic_out.v_inf_mps;
    }
    if (!res.pareto.empty()) {
        state.counters["front_size"] = static_cast<double>(res.pareto.size());
        state.counters["front_best_bending_deg"] = -res.pareto.front().objectives[0];
    }
    state.counters["evaluations"] = static_cast<double>(evals);
    state.counters["evaluations_per_s"] =
        benchmark::Counter(static_cast<double>(evals), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_PlannerGeneration(benchmark::State& state) { run_planner(state, 1, 1); }
BENCHMARK(BM_PlannerGeneration)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
void BM_PlannerGenerationRkf45(benchmark::State& state) { run_planner(state, 1, 1, "rkf45"); }
BENCHMARK(BM_PlannerGenerationRkf45)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
void BM_PlannerGenerationRk4(benchmark::State& state) { run_planner(state, 1, 1, "rk4"); }
BENCHMARK(BM_PlannerGenerationRk4)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

// One island (seed 1), G generations, with RKF4(5) and with RK4(3): the same search with the two
// methods, and how far their answers are apart (the chosen solution's objectives, delta, V-inf+;
// the front's best bending; same_x = 1 when the chosen decision vectors are identical).
void BM_PlannerMethodsAgree(benchmark::State& state) {
    const auto g = static_cast<std::size_t>(state.range(0));
    aga::planning::PlannerResult a, b;
    for (auto _ : state) {
        a = aga::planning::plan(planner(g, 1, "rkf45"));
        b = aga::planning::plan(planner(g, 1, "rk4"));
    }
    if (a.chosen.objectives.size() != 2 || b.chosen.objectives.size() != 2 || a.pareto.empty() ||
        b.pareto.empty()) {
        state.SkipWithError("no chosen solution");
        return;
    }
    const double r2d = 180.0 / std::numbers::pi;
    state.counters["chosen_bending_deg"] = -a.chosen.objectives[0];
    state.counters["d_chosen_bending_deg"] = std::abs(a.chosen.objectives[0] - b.chosen.objectives[0]);
    state.counters["d_chosen_incl_err_deg"] = std::abs(a.chosen.objectives[1] - b.chosen.objectives[1]);
    state.counters["d_chosen_delta_deg"] =
        std::abs(a.chosen.summary.velocity_bending_rad - b.chosen.summary.velocity_bending_rad) * r2d;
    state.counters["d_chosen_vinf_mps"] =
        std::abs(a.chosen.summary.conic_out.v_inf_mps - b.chosen.summary.conic_out.v_inf_mps);
    state.counters["d_front_best_bending_deg"] =
        std::abs(a.pareto.front().objectives[0] - b.pareto.front().objectives[0]);
    state.counters["front_sizes_equal"] = a.pareto.size() == b.pareto.size() ? 1.0 : 0.0;
    state.counters["same_x"] = a.chosen.x == b.chosen.x ? 1.0 : 0.0;
    // RKF4(5)'s chosen pass flown by each method against RKF7(8) at 1e-13 (bench_methods' reference).
    auto ref_settings = planner(g, 1, "rkf78");
    ref_settings.simulation.integrator.tolerance = {1e-13, 1e-13};
    const aga::PassSummary ref = aga::planning::evaluate(ref_settings, a.chosen.x).summary;
    for (const char* m : {"rkf45", "rk4"}) {
        const aga::PassSummary p = aga::planning::evaluate(planner(g, 1, m), a.chosen.x).summary;
        const std::string k(m);
        state.counters["err_" + k + "_vinf_mps"] = std::abs(p.conic_out.v_inf_mps - ref.conic_out.v_inf_mps);
        state.counters["err_" + k + "_delta_deg"] =
            std::abs(p.velocity_bending_rad - ref.velocity_bending_rad) * r2d;
        state.counters["err_" + k + "_heat_rel"] = std::abs(p.heat_load_j_m2 / ref.heat_load_j_m2 - 1.0);
    }
}
BENCHMARK(BM_PlannerMethodsAgree)->Arg(40)->Arg(300)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_PlannerIslands(benchmark::State& state) {
    run_planner(state, 10, static_cast<std::size_t>(state.range(0)));
}
BENCHMARK(BM_PlannerIslands)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_PlannerFullRun(benchmark::State& state) { run_planner(state, 300, 4); }
BENCHMARK(BM_PlannerFullRun)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
void BM_PlannerFullRunRkf45(benchmark::State& state) { run_planner(state, 300, 4, "rkf45"); }
BENCHMARK(BM_PlannerFullRunRkf45)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
void BM_PlannerFullRunRk4(benchmark::State& state) { run_planner(state, 300, 4, "rk4"); }
BENCHMARK(BM_PlannerFullRunRk4)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

double thread_cpu_s() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Makespan of `steps[k][g]` (island k, step g: CPU seconds) on `threads` threads. With the barrier
// (every island waits for the others at each generation, the baseline the replay compares with):
// every island's step g ends before any step g + 1 starts, a free thread taking the next island in
// order. Without: a free thread takes the idle island with the fewest steps done, as the scheduler
// in core/src/planning/module/pagmo_islands.cpp does.
double makespan(const std::vector<std::vector<double>>& steps, std::size_t threads, bool barrier) {
    const std::size_t n = steps.size(), g_count = steps.front().size();
    if (barrier) {
        double total = 0.0;
        for (std::size_t g = 0; g < g_count; ++g) {
            std::vector<double> free_at(threads, 0.0);
            for (std::size_t k = 0; k < n; ++k) {
                auto t = std::min_element(free_at.begin(), free_at.end());
                *t += steps[k][g];
            }
            total += *std::max_element(free_at.begin(), free_at.end());
        }
        return total;
    }
    std::vector<std::size_t> done(n, 0);
    std::vector<double> island_free(n, 0.0), thread_free(threads, 0.0);
    for (std::size_t left = n * g_count; left > 0; --left) {
        auto t = std::min_element(thread_free.begin(), thread_free.end());
        // The idle islands when this thread frees up (else the one that frees first), fewest done.
        std::size_t best = n;
        for (std::size_t k = 0; k < n; ++k) {
            if (done[k] == g_count) continue;
            const bool idle = island_free[k] <= *t;
            if (best == n) {
                best = k;
                continue;
            }
            const bool best_idle = island_free[best] <= *t;
            if (idle != best_idle ? idle : (idle ? done[k] < done[best] : island_free[k] < island_free[best]))
                best = k;
        }
        const double start = std::max(*t, island_free[best]);
        *t = island_free[best] = start + steps[best][done[best]++];
    }
    return *std::max_element(thread_free.begin(), thread_free.end());
}

// Island k of the planner alone (as plan() wires the problem and MOEA/D, one generation per
// step): the CPU time of each step, summed over its passes, and the equations-of-motion
// evaluations. MOEA/D evaluates one offspring per individual per generation, so fitness call i
// belongs to step i / population (step 0: the initial population).
struct IslandSteps {
    std::vector<double> cpu_s;  // per step
    long eom = 0;
    bool ok = false;
};
IslandSteps island_steps(const std::shared_ptr<const aga::planning::PlannerSettings>& p, std::size_t k) {
    auto calls = std::make_shared<std::vector<double>>();
    auto eom = std::make_shared<long>(0);
    aga::planning::Problem prob;
    std::tie(prob.lo, prob.hi) = aga::planning::bounds(*p);
    prob.objectives = p->objectives.size();
    prob.fitness = [p, calls, eom](const std::vector<double>& x) {
        const double t0 = thread_cpu_s();
        const aga::planning::Evaluation e = aga::planning::evaluate(*p, x);
        calls->push_back(thread_cpu_s() - t0);
        *eom += e.summary.function_evaluations;
        return e.fitness;
    };
    aga::planning::Moead m;
    m.generations = 1;
    m.neighbourhood = p->neighbourhood;
    m.cr = p->cr;
    m.f = p->f;
    aga::planning::IslandsSettings is;
    is.algorithm = m;
    is.population = p->population;
    is.seeds = {p->seeds[k]};
    is.steps = p->generations;
    is.threads = 1;
    aga::planning::run_islands(prob, is);
    IslandSteps out;
    out.ok = calls->size() == p->population * (p->generations + 1);
    out.eom = *eom;
    out.cpu_s.assign(p->generations + 1, 0.0);
    if (out.ok)
        for (std::size_t i = 0; i < calls->size(); ++i) out.cpu_s[i / p->population] += (*calls)[i];
    return out;
}

void schedule_replay(benchmark::State& state, const std::string& method) {
    const auto generations = static_cast<std::size_t>(state.range(0));
    const auto p = std::make_shared<const aga::planning::PlannerSettings>(planner(generations, 4, method));
    std::vector<std::vector<double>> steps(p->seeds.size());
    long eom_total = 0;
    for (auto _ : state) {
        // Two islands at a time, each on its own thread (its steps' CPU time is its thread's).
        std::vector<IslandSteps> r(p->seeds.size());
        for (std::size_t k = 0; k < r.size(); k += 2) {
            std::thread other;
            if (k + 1 < r.size()) other = std::thread([&, k] { r[k + 1] = island_steps(p, k + 1); });
            r[k] = island_steps(p, k);
            if (other.joinable()) other.join();
        }
        for (std::size_t k = 0; k < r.size(); ++k) {
            if (!r[k].ok) {
                state.SkipWithError("unexpected number of fitness calls per generation");
                return;
            }
            steps[k] = r[k].cpu_s;
            eom_total += r[k].eom;
        }
    }
    double total = 0.0;
    for (const auto& isl : steps)
        for (double c : isl) total += c;
    const double one = makespan(steps, 1, true), barrier = makespan(steps, 2, true),
                 free = makespan(steps, 2, false);
    const double passes = static_cast<double>(p->seeds.size() * p->population * (generations + 1));
    double first = 0.0, last = 0.0;
    for (const auto& isl : steps) {
        first += isl.front();
        last += isl.back();
    }
    const double per_step = static_cast<double>(p->seeds.size() * p->population);
    state.counters["cpu_s"] = total;
    state.counters["pass_cpu_ms"] = 1e3 * total / passes;
    state.counters["pass_cpu_ms_first_gen"] = 1e3 * first / per_step;
    state.counters["pass_cpu_ms_last_gen"] = 1e3 * last / per_step;
    state.counters["eom_per_pass"] = static_cast<double>(eom_total) / passes;
    state.counters["ns_per_eom"] = 1e9 * total / static_cast<double>(eom_total);
    state.counters["makespan_barrier_2t_s"] = barrier;
    state.counters["makespan_free_2t_s"] = free;
    state.counters["speedup_barrier"] = one / barrier;
    state.counters["speedup_free"] = one / free;
    // Two islands on two threads (BM_PlannerIslands/2): the barrier waits for the slower each step.
    const std::vector<std::vector<double>> two(steps.begin(), steps.begin() + 2);
    state.counters["speedup_barrier_2_islands"] = makespan(two, 1, true) / makespan(two, 2, true);
}
// Generations replayed: 20 and 60 for A/B runs, 300 for the whole run (minutes).
void schedule_replay_args(benchmark::internal::Benchmark* b) {
    b->Arg(20)->Arg(60)->Arg(300)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
}
void BM_PlannerScheduleReplay(benchmark::State& state) { schedule_replay(state, "rkf45"); }
BENCHMARK(BM_PlannerScheduleReplay)->Apply(schedule_replay_args);
void BM_PlannerScheduleReplayRk4(benchmark::State& state) { schedule_replay(state, "rk4"); }
BENCHMARK(BM_PlannerScheduleReplayRk4)->Apply(schedule_replay_args);

void BM_MonteCarlo1000(benchmark::State& state) {
    json job = mars_9kms();
    job["type"] = "montecarlo";
    const json ref = {{"type", "nodes"},
                      {"bank_deg", {110, 110, 110, 110, 110, 110}},
                      {"reversal", {{"threshold_deg", 1.0}}}};
    job["spec"]["control"] = {{"type", "drag_tracking"}, {"reference", ref}};
    job["spec"]["initial_state"]["flight_path_angle_deg"] = -11.5;
    job["spec"]["samples"] = 1000;
    job["spec"]["keep_samples"] = false;
    job["spec"]["dispersions"] = {{"flight_path_angle_deg", 0.1},
                                  {"velocity_mps", 10.0},
                                  {"density_scale", 0.1},
                                  {"cl_scale", 0.05},
                                  {"cd_scale", 0.05}};
    for (auto _ : state) {
        const auto out = aga::api::run_job(job);
        benchmark::DoNotOptimize(out.result);
    }
    state.counters["samples_per_s"] =
        benchmark::Counter(1000.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_MonteCarlo1000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
