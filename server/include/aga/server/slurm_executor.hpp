#pragma once
// agad --executor slurm: a fan-out job's tasks run as one Slurm job array (docs/scale.md,
// "Slurm"). The store is the only channel between agad and the array: agad submits the job with
// its tasks (marked for this executor, so agad's own workers never claim them), this executor
// hands each such job to sbatch and records the Slurm job id on it, and every element runs
// `aga task --job ID --until-empty` against the same store, with the leases, fencing and retries
// of agad's workers (WorkerPool::drain). Progress is the store's count of finished tasks, as for
// any fan-out job; DELETE cancels the job in the store and the array with scancel.
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "aga/server/config.hpp"
#include "aga/server/store.hpp"

namespace aga::server {

// A command run without a shell: its exit status (-1 when it could not be started or was killed
// at the timeout), its standard output and error together, and the reason it could not start.
struct CommandResult {
    int status = -1;
    std::string output;
    std::string error;
};
CommandResult run_command(const std::vector<std::string>& argv, double timeout_s);

// Elements in the array of a job of `tasks` tasks: each element runs tasks until none is left,
// so more elements than run at once only replace those that end early (killed, pre-empted):
// K running and K waiting with --slurm-max-parallel K, one per task (at most 1000) without.
std::size_t slurm_array_size(std::size_t tasks, int max_parallel);

// The sbatch command that submits the job's array (argv, no shell).
std::vector<std::string> sbatch_command(const ServerConfig& config, const std::string& job_id,
                                        std::size_t tasks);

class SlurmExecutor {
public:
    SlurmExecutor(Store& store, const ServerConfig& config);
    ~SlurmExecutor();
    SlurmExecutor(const SlurmExecutor&) = delete;
    SlurmExecutor& operator=(const SlurmExecutor&) = delete;

    void start();
    void stop();
    void notify();  // a job for this executor was stored
    // The job was cancelled or purged in the store: its array (once submitted) is cancelled.
    void cancel(const JobRecord& rec);

private:
    void loop();
    // sbatch for the job's tasks: all of them, or after `ended_array` ended, the unfinished ones.
    void hand_over(const JobRecord& rec, const std::optional<std::string>& ended_array);
    void watch();
    static std::optional<bool> array_alive(const std::string& slurm_job_id);
    void scancel(const std::string& job_id, const std::string& slurm_job_id);

    Store& m_store;
    const ServerConfig& m_config;
    std::thread m_thread;
    std::mutex m_mutex;
    std::condition_variable m_wake;
    bool m_stopping = false;
    bool m_pending = true;  // look for jobs to hand over at once (a restart may have left some)
    std::vector<std::pair<std::string, std::string>> m_cancels;  // (job id, Slurm job id)
    std::map<std::string, std::vector<std::string>> m_arrays;    // ended arrays by job (watch)
};

}  // namespace aga::server
