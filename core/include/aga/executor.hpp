#pragma once
// The one place the project's computations start threads (tests/architecture/check_architecture.py
// enforces it; agad's worker pool and HTTP poller are services with threads of their own).
//
// parallel_for runs body(i) for every i in [0, count). The threads take the indices in
// increasing order from one shared counter (a free thread takes the next one), so uneven bodies
// keep every thread busy. Each index runs at most once, on one thread, and nothing about which
// thread ran it is visible: a body that writes its result to slot i, and draws any randomness from
// i rather than from the thread, gives the same results whatever the thread count.
//
// Failures: after a body throws, no further index is started; the bodies already running finish,
// then the exception of the *lowest* failed index is rethrown in the caller. Because indices are
// taken in increasing order, every index below a failed one was started, so (with bodies that
// depend only on their index) that is the exception a plain loop over the indices would throw,
// on any number of threads.
#include <cstddef>
#include <functional>

namespace aga {

// What the calling thread sees of a run while it supervises it (ParallelOptions::supervise).
class ParallelRun {
public:
    virtual ~ParallelRun() = default;
    // Bodies that returned normally so far.
    virtual std::size_t done() const = 0;
    // True once no body is running and none will start: every index ran, or the run stopped
    // (a failure, or `cancelled`).
    virtual bool finished() const = 0;
};

struct ParallelOptions {
    // Threads running bodies: 0 = std::thread::hardware_concurrency() (at least 1); never more
    // than `count`. Without `supervise` the calling thread is one of them, and with 1 the bodies
    // run inline on it, in index order, with no thread started.
    unsigned threads = 0;
    // Asked before each index is taken, on the thread about to take it (so possibly from several
    // threads at once): true starts no further index. Bodies already running are not interrupted;
    // they poll cancellation of their own (a simulation's `cancelled`) if they are long.
    std::function<bool()> cancelled;
    // When set, the calling thread runs supervise(run) while `threads` threads of their own run
    // the bodies, and joins them when it returns: for callbacks that must stay on the calling
    // thread (a job's progress and cancellation) or a scheduler of its own. It must return once
    // run.finished() or once it has stopped the run through `cancelled`. Not called when
    // count == 0. If it throws, no further index starts and its exception is rethrown after the
    // bodies running have finished.
    std::function<void(const ParallelRun& run)> supervise;
};

// Options with only the thread count set.
inline ParallelOptions with_threads(unsigned threads) {
    ParallelOptions o;
    o.threads = threads;
    return o;
}

// Runs body(i) for i in [0, count) as described above. Returns true if every index ran, false if
// `cancelled` stopped the run first; throws the lowest failed index's exception.
bool parallel_for(std::size_t count, const std::function<void(std::size_t)>& body,
                  const ParallelOptions& options = {});

// `threads` as parallel_for resolves it before capping it at the count: 0 is the hardware
// concurrency (at least 1).
unsigned resolve_threads(unsigned threads);

}  // namespace aga
