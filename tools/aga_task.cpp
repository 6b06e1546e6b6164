// `aga-task` (run as `aga task`, docs/api.md): claims stored tasks of fan-out jobs and runs them
// with agad's worker code (WorkerPool::drain), under leases, fenced by attempt. A program of its
// own so that only it loads the store's libraries (tools/aga.cpp execs it).
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "aga/api/job.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/server/config.hpp"
#include "aga/server/database_lock.hpp"
#include "aga/server/log.hpp"
#include "aga/server/metrics.hpp"
#include "aga/server/service.hpp"
#include "aga/server/store.hpp"
#include "aga/server/worker_pool.hpp"

namespace {

using aga::api::json;

void task_usage(std::ostream& os) {
    os << "usage: aga task --db PATH|URI [--job ID] [--until-empty] [flags]\n"
          "Claims a stored task of a fan-out job (sweep case, Monte Carlo chunk, island, corridor cell)\n"
          "and runs it as an agad worker would: under a lease renewed every --heartbeat-ms, its result\n"
          "fenced by attempt, the job's table made after its last task. No HTTP port.\n"
          "  --job ID        tasks of this job only (default: of any job agad's own workers run)\n"
          "  --until-empty   go on until the job has no task left unfinished (waiting for cases that run\n"
          "                  elsewhere, to take them over if their lease lapses); without --job, until no\n"
          "                  task is queued. Default: one task.\n"
          "  --db, --lease-ms, --heartbeat-ms, --max-attempts, --host-id, --store-pool, --kernels,\n"
          "  --data-dir, --max-file-bytes, --max-samples, --max-evaluations, --max-grid-points,\n"
          "  --max-sweep-cases, --max-trajectory-points: as for agad (agad --help).\n"
          "Exit status: 0 done (also when no task was left), 2 bad arguments or no such job, 1 a store\n"
          "error (message on stderr), 143 stopped by SIGTERM or SIGINT (the running task re-queued).\n";
}

// `aga task`: WorkerPool::drain in this process, so a case runs through the code agad's workers
// run it with (leases, fencing, retries, aggregation).
int cmd_task(const std::vector<std::string>& args) {
    using namespace aga::server;
    std::optional<std::string> job_id;
    bool until_empty = false;
    std::vector<std::string> rest;
    for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--help" || args[i] == "-h") {
            task_usage(std::cout);
            return 0;
        }
        if (args[i] == "--until-empty") {
            until_empty = true;
        } else if (args[i] == "--job" || args[i].rfind("--job=", 0) == 0) {
            if (args[i] == "--job" && i + 1 >= args.size()) {
                std::cerr << "aga task: --job needs a job id\n";
                return 2;
            }
            job_id = args[i] == "--job" ? args[++i] : args[i].substr(6);
            if (job_id->empty() || job_id->size() > 64) {
                std::cerr << "aga task: --job expects a job id (32 hex digits), got '" << *job_id << "'\n";
                return 2;
            }
        } else {
            rest.push_back(args[i]);
        }
    }
    if (std::find_if(rest.begin(), rest.end(), [](const std::string& a) {
            return a == "--db" || a.rfind("--db=", 0) == 0;
        }) == rest.end()) {
        std::cerr << "aga task: --db is required (the store agad uses)\n";
        task_usage(std::cerr);
        return 2;
    }
    std::optional<ServerConfig> parsed;
    try {
        parsed = parse_args(rest);
    } catch (const std::exception& e) {
        std::cerr << "aga task: " << e.what() << "\n";
        return 2;
    }
    if (!parsed) return 0;
    ServerConfig config = std::move(*parsed);
    if (config.kernels_path) {
        try {
            auto eph = std::make_shared<aga::ephemeris::Ephemeris>();
            eph->load(*config.kernels_path);
            config.ephemeris = std::move(eph);
        } catch (const std::exception& e) {
            std::cerr << "aga task: --kernels " << *config.kernels_path << ": " << e.what() << "\n";
            return 2;
        }
    }
    // SIGTERM (scancel, a Slurm time limit or pre-emption) and SIGINT are taken on one thread,
    // which asks the pool to stop: the running task goes back to the queue, not counted as an
    // attempt, and another worker takes it.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    std::atomic<bool> signalled{false};
    try {
        DatabaseLock lock(config.db_path);
        auto store = open_store(config.db_path, {.readers = std::max(1, config.store_pool),
                                                 .host_id = config.host_id,
                                                 .lease_ms = config.lease_ms});
        if (job_id && !store->get(*job_id)) {
            std::cerr << "aga task: no job with id '" << *job_id << "' in the store\n";
            return 2;
        }
        const auto [requeued, failed] = store->recover(config.max_attempts);
        log_event("task_worker.started", {{"db", redacted_db(config.db_path)},
                                          {"host_id", config.host_id},
                                          {"job", job_id ? json(*job_id) : json(nullptr)},
                                          {"until_empty", until_empty},
                                          {"recovered_requeued", requeued},
                                          {"recovered_failed", failed}});
        Metrics metrics;
        WorkerPool pool(*store, config, metrics);
        std::thread waiter([&] {
            int sig = 0;
            sigwait(&signals, &sig);
            signalled = true;
            log_event("shutdown.signal", {{"signal", sig == SIGTERM ? "SIGTERM" : "SIGINT"}});
            pool.request_stop();
        });
        waiter.detach();  // blocked in sigwait until the process ends
        const std::size_t ran = pool.drain(job_id, until_empty);
        log_event("task_worker.done", {{"tasks", ran}, {"stopped_by_signal", signalled.load()}});
        return signalled ? 143 : 0;
    } catch (const std::exception& e) {
        std::cerr << "aga task: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace

int main(int argc, char** argv) { return cmd_task(std::vector<std::string>(argv + 1, argv + argc)); }
