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

#include "aga/executor.hpp"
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

// The steps of every island on a pool of threads, with no barrier between steps: a free thread
// takes the step of the idle island that has done the fewest (step 0 builds its population, step
// g > 0 is its g-th evolve), so the islands advance together and a thread waits only at the very
// end: the islands' generations are of unequal cost (their passes differ), and a barrier after
// every step would make the threads wait for the slowest island at every generation. An island is
// only ever worked on by one thread at a time, in step order, so its outcome does not depend on
// the threads.
//
// The calling thread makes the callbacks in step order: `after_step(g)` once every island has
// done step g (with their populations as they were after it, kept until then), `cancelled`
// before the islands go past that step (a cancelled run returns the populations after the last
// step every island finished), `poll` about every 20 ms.
class Scheduler {
public:
    Scheduler(std::vector<Slot>& slots, const Problem& problem, const IslandsSettings& s)
        : m_slots(slots),
          m_problem(problem),
          m_s(s),
          m_done(slots.size(), 0),
          m_busy(slots.size(), false),
          m_snapshots(s.steps + 1, std::vector<Island>(slots.size())),
          m_limit(s.steps) {}

    // `threads` workers (at most one per island) on the executor, this thread supervising.
    void run(unsigned threads, IslandsResult& out) {
        ParallelOptions o;
        o.threads = threads;
        o.supervise = [&](const ParallelRun&) { supervise(out); };
        parallel_for(
            std::min<std::size_t>(resolve_threads(threads), m_slots.size()), [this](std::size_t) { work(); },
            o);
    }

private:
    static constexpr std::size_t none = static_cast<std::size_t>(-1);
    // Steps done by island k: m_done[k] (0 = nothing yet, step g done = g + 1).
    // An island more than `window` steps ahead of the slowest waits (it would not finish the run
    // sooner, and the populations kept for after_step stay few).
    static constexpr std::size_t window = 16;
    std::size_t next_island() const {
        const std::size_t least = least_done();
        std::size_t best = none;
        for (std::size_t k = 0; k < m_slots.size(); ++k) {
            if (m_busy[k] || m_done[k] > m_limit || m_done[k] > least + window) continue;
            if (best == none || m_done[k] < m_done[best]) best = k;
        }
        return best;
    }

    void step(Slot& sl, std::size_t g) {
        if (g == 0) {
            sl.pop.emplace(m_prob, static_cast<pagmo::population::size_type>(m_s.population), sl.seed);
            sl.algo.emplace(make_algorithm(m_s.algorithm, sl.seed));
        } else {
            sl.pop = sl.algo->evolve(*sl.pop);
        }
    }

    void work() {
        std::unique_lock<std::mutex> lk(m_mu);
        for (;;) {
            std::size_t k = none;
            m_cv.wait(lk, [&] { return m_stop || (k = next_island()) != none || all_done(); });
            if (m_stop || k == none) return;
            m_busy[k] = true;
            const std::size_t g = m_done[k];
            lk.unlock();
            Slot& sl = m_slots[k];
            bool ok = true;
            Island snap;
            try {
                step(sl, g);
                snap = report(sl, m_single);
            } catch (...) {
                sl.failure = std::current_exception();
                ok = false;
            }
            lk.lock();
            m_busy[k] = false;
            if (ok) {
                m_snapshots[g][k] = std::move(snap);
                m_done[k] = g + 1;
            } else {
                m_stop = true;
            }
            m_cv.notify_all();
        }
    }

    bool all_done() const {
        for (std::size_t k = 0; k < m_slots.size(); ++k)
            if (m_done[k] <= m_limit) return false;
        return true;
    }
    std::size_t least_done() const {
        std::size_t least = m_done.empty() ? 0 : m_done.front();
        for (std::size_t d : m_done) least = std::min(least, d);
        return least;
    }

    // The calling thread: callbacks in step order, cancellation, polling.
    void supervise(IslandsResult& out) {
        std::size_t reported = 0;  // steps 0..reported-1 handled
        std::unique_lock<std::mutex> lk(m_mu);
        for (;;) {
            while (!m_stop && reported < least_done()) {
                const std::size_t g = reported++;
                if (g > 0) {
                    out.steps_done = g;
                    if (m_s.after_step) {
                        const std::vector<Island> now = m_snapshots[g];
                        lk.unlock();
                        m_s.after_step(g, now);
                        lk.lock();
                    }
                }
                if (g < m_s.steps && m_s.cancelled) {
                    lk.unlock();
                    const bool cancel = m_s.cancelled();
                    lk.lock();
                    if (cancel) {
                        out.cancelled = true;
                        m_limit = g;  // no island starts a step past g
                    }
                }
                if (g + 1 > m_limit || g == m_s.steps) {
                    finish(out, g);
                    m_stop = true;
                    m_cv.notify_all();
                    return;
                }
                if (g > 0) std::vector<Island>().swap(m_snapshots[g - 1]);  // no longer needed
                m_cv.notify_all();
            }
            if (m_stop) return;  // a step failed: the caller rethrows it
            m_cv.wait_for(lk, std::chrono::milliseconds(20));
            if (!m_stop && reported >= least_done() && m_s.poll) {
                lk.unlock();
                m_s.poll();
                lk.lock();
            }
        }
    }

    void finish(IslandsResult& out, std::size_t g) { out.islands = m_snapshots[g]; }

    std::vector<Slot>& m_slots;
    const Problem& m_problem;
    const IslandsSettings& m_s;
    const pagmo::problem m_prob{ErasedProblem{m_problem}};
    const bool m_single = m_problem.objectives == 1;
    std::mutex m_mu;
    std::condition_variable m_cv;
    std::vector<std::size_t> m_done;
    std::vector<bool> m_busy;
    std::vector<std::vector<Island>> m_snapshots;  // [step][island]
    std::size_t m_limit;  // the last step run (s.steps, or where the run was cancelled)
    bool m_stop = false;
};

void rethrow_first(const std::vector<Slot>& slots) {
    for (const auto& sl : slots)
        if (sl.failure) std::rethrow_exception(sl.failure);
}

void run(const Problem& problem, const IslandsSettings& s, IslandsResult& out) {
    std::vector<Slot> slots(s.seeds.size());
    for (std::size_t k = 0; k < slots.size(); ++k) slots[k].seed = s.seeds[k];
    if (slots.empty()) return;
    Scheduler(slots, problem, s).run(static_cast<unsigned>(s.threads), out);
    rethrow_first(slots);
}

}  // namespace

}  // namespace aga::planning

extern "C" __attribute__((visibility("default"))) void aga_planning_run_islands_v1(
    const aga::planning::Problem* problem, const aga::planning::IslandsSettings* settings,
    aga::planning::IslandsResult* out) {
    aga::planning::run(*problem, *settings, *out);
}
