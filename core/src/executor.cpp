#include "aga/executor.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

namespace aga {

namespace {

class Run final : public ParallelRun {
public:
    Run(std::size_t count, const std::function<void(std::size_t)>& body, const ParallelOptions& options,
        unsigned workers)
        : m_count(count), m_body(body), m_options(options), m_workers(workers) {}

    std::size_t done() const override { return m_done.load(); }
    bool finished() const override { return m_workers.load() == 0; }

    // One thread's share: indices from the shared counter until they run out or the run stops.
    void work() {
        while (!m_stopped.load()) {
            if (m_options.cancelled && m_options.cancelled()) {
                m_stopped = true;
                break;
            }
            // Taken, then run unconditionally: every index below one that fails has been taken
            // before it, so it runs too (the header's argument for the lowest failed index).
            const std::size_t i = m_next.fetch_add(1);
            if (i >= m_count) break;
            try {
                m_body(i);
                ++m_done;
            } catch (...) {
                fail(i, std::current_exception());
            }
        }
        --m_workers;
    }

    void fail(std::size_t index, std::exception_ptr e) {
        std::lock_guard lock(m_mutex);
        if (index < m_failed_index) {
            m_failed_index = index;
            m_failure = std::move(e);
        }
        m_stopped = true;
    }

    void stop() { m_stopped = true; }

    // After every thread has joined.
    bool result() const {
        if (m_failure) std::rethrow_exception(m_failure);
        return m_done.load() == m_count;
    }

private:
    const std::size_t m_count;
    const std::function<void(std::size_t)>& m_body;
    const ParallelOptions& m_options;
    std::atomic<std::size_t> m_next{0};
    std::atomic<std::size_t> m_done{0};
    std::atomic<unsigned> m_workers;  // threads still in work()
    std::atomic<bool> m_stopped{false};
    std::mutex m_mutex;
    std::size_t m_failed_index = std::numeric_limits<std::size_t>::max();
    std::exception_ptr m_failure;
};

// Joins on every way out, so that no thread outlives the Run it works on.
struct Joiner {
    std::vector<std::thread>& threads;
    ~Joiner() {
        for (auto& t : threads)
            if (t.joinable()) t.join();
    }
};

}  // namespace

unsigned resolve_threads(unsigned threads) {
    return threads ? threads : std::max(1u, std::thread::hardware_concurrency());
}

bool parallel_for(std::size_t count, const std::function<void(std::size_t)>& body,
                  const ParallelOptions& options) {
    if (count == 0) return true;
    const auto workers =
        static_cast<unsigned>(std::min<std::size_t>(resolve_threads(options.threads), count));
    Run run(count, body, options, workers);
    const bool caller_works = !options.supervise;
    std::vector<std::thread> threads;
    std::exception_ptr supervisor_failure;
    {
        const Joiner joiner{threads};
        try {
            threads.reserve(workers);
            for (unsigned t = caller_works ? 1 : 0; t < workers; ++t)
                threads.emplace_back([&run] { run.work(); });
        } catch (...) {
            // A thread that could not be started: stop the ones that were, then report it.
            run.stop();
            throw;
        }
        if (caller_works) {
            run.work();
        } else {
            try {
                options.supervise(run);
            } catch (...) {
                run.stop();
                supervisor_failure = std::current_exception();
            }
        }
    }
    if (supervisor_failure) std::rethrow_exception(supervisor_failure);
    return run.result();
}

}  // namespace aga
