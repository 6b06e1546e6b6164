// libaga_pagmo.so: the island runner of aga/planning/islands.hpp on pagmo2. The only code of the
// project that includes pagmo; aga_core loads it with dlopen on the first run_islands call
// (islands.cpp), so that programs which never optimise do not pay libpagmo's start-up.
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/moead.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <thread>

#include "aga/planning/islands.hpp"

namespace aga::planning {

namespace {

// The type-erased problem as a pagmo UDP; each population holds its own copy.
struct ErasedProblem {
    Problem p;
    std::vector<double> fitness(const std::vector<double>& x) const { return p.fitness(x); }
    std::pair<std::vector<double>, std::vector<double>> get_bounds() const { return {p.lo, p.hi}; }
    std::vector<double>::size_type get_nobj() const { return p.objectives; }
    std::string get_name() const { return "aga problem"; }
};

pagmo::algorithm make_algorithm(const Algorithm& a, unsigned seed) {
    if (const auto* m = std::get_if<Moead>(&a)) {
        const char* weights = m->weights == Moead::Weights::grid ? "grid" : "low discrepancy";
        return pagmo::algorithm{pagmo::moead(m->generations, weights, "tchebycheff", m->neighbourhood, m->cr,
                                             m->f, m->eta_m, m->realb, m->limit, m->preserve_diversity,
                                             seed)};
    }
    const Sade& s = std::get<Sade>(a);
    return pagmo::algorithm{
        pagmo::sade(s.generations, s.variant, s.variant_adptv, s.ftol, s.xtol, s.memory, seed)};
}

// One island: its population and algorithm, both seeded by the island's seed (as
// pagmo::archipelago::push_back(island, algorithm, problem, size, seed) makes them).
struct Slot {
    unsigned seed = 0;
    std::optional<pagmo::population> pop;
    std::optional<pagmo::algorithm> algo;
    std::exception_ptr failure;
};

Island report(const Slot& s, bool single_objective) {
    Island i;
    i.seed = s.seed;
    i.x = s.pop->get_x();
    i.f = s.pop->get_f();
    i.evaluations = static_cast<long>(s.pop->get_problem().get_fevals());
    if (single_objective && s.pop->size() > 0) {
        i.champion_x = s.pop->champion_x();
        i.champion_f = s.pop->champion_f();
    }
    return i;
}

// Runs job(k) for every island k on `threads` threads while the calling thread polls; the
// failures stay in the slots.
template <class Job>
void on_pool(std::vector<Slot>& slots, std::size_t threads, const IslandsSettings& s, Job job) {
    std::mutex mu;
    std::condition_variable cv;
    std::size_t next = 0, finished = 0;
    auto worker = [&] {
        for (;;) {
            std::size_t k;
            {
                std::lock_guard<std::mutex> lk(mu);
                if (next >= slots.size()) return;
                k = next++;
            }
            try {
                job(slots[k]);
            } catch (...) {
                slots[k].failure = std::current_exception();
            }
            {
                std::lock_guard<std::mutex> lk(mu);
                ++finished;
            }
            cv.notify_all();
        }
    };
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < std::min(threads, slots.size()); ++t) pool.emplace_back(worker);
    {
        std::unique_lock<std::mutex> lk(mu);
        while (finished < slots.size()) {
            cv.wait_for(lk, std::chrono::milliseconds(20), [&] { return finished == slots.size(); });
            if (finished < slots.size() && s.poll) {
                lk.unlock();
                s.poll();
                lk.lock();
            }
        }
    }
    for (auto& t : pool) t.join();
}

void rethrow_first(const std::vector<Slot>& slots) {
    for (const auto& sl : slots)
        if (sl.failure) std::rethrow_exception(sl.failure);
}

void run(const Problem& problem, const IslandsSettings& s, IslandsResult& out) {
    const std::size_t hw = std::max(1u, std::thread::hardware_concurrency());
    const std::size_t threads = s.threads ? s.threads : hw;
    const pagmo::problem prob{ErasedProblem{problem}};
    std::vector<Slot> slots(s.seeds.size());
    for (std::size_t k = 0; k < slots.size(); ++k) slots[k].seed = s.seeds[k];
    // The initial populations (their fitness evaluations run in the islands' threads too).
    on_pool(slots, threads, s, [&](Slot& sl) {
        sl.pop.emplace(prob, static_cast<pagmo::population::size_type>(s.population), sl.seed);
        sl.algo.emplace(make_algorithm(s.algorithm, sl.seed));
    });
    rethrow_first(slots);
    const bool single = problem.objectives == 1;
    for (std::size_t step = 0; step < s.steps; ++step) {
        if (s.cancelled && s.cancelled()) {
            out.cancelled = true;
            break;
        }
        on_pool(slots, threads, s, [&](Slot& sl) { sl.pop = sl.algo->evolve(*sl.pop); });
        rethrow_first(slots);
        out.steps_done = step + 1;
        if (s.after_step) {
            std::vector<Island> now;
            for (const auto& sl : slots) now.push_back(report(sl, single));
            s.after_step(step + 1, now);
        }
    }
    for (const auto& sl : slots) out.islands.push_back(report(sl, single));
}

}  // namespace

}  // namespace aga::planning

extern "C" __attribute__((visibility("default"))) void aga_planning_run_islands_v1(
    const aga::planning::Problem* problem, const aga::planning::IslandsSettings* settings,
    aga::planning::IslandsResult* out) {
    aga::planning::run(*problem, *settings, *out);
}
