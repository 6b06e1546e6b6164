#include "aga/server/slurm_executor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "aga/server/log.hpp"

extern char** environ;

namespace aga::server {

namespace {

// How often the arrays of unfinished jobs are looked at (one squeue a job).
constexpr auto k_watch_period = std::chrono::seconds(5);

// One word for sh -c (sbatch --wrap runs its text with /bin/sh): single-quoted, a quote inside
// written '\'' (POSIX sh, "Quoting").
std::string sh_quote(const std::string& word) {
    std::string out = "'";
    for (char c : word) {
        if (c == '\'')
            out += "'\\''";
        else
            out += c;
    }
    return out + "'";
}

std::string number(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// What Slurm said, for a job's error message: its lines trimmed and joined, at most 1000 bytes.
std::string slurm_answer(const std::string& output) {
    std::string out;
    std::size_t start = 0;
    while (start < output.size()) {
        auto end = output.find('\n', start);
        if (end == std::string::npos) end = output.size();
        std::string line = output.substr(start, end - start);
        while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
        if (!line.empty()) out += (out.empty() ? "" : "; ") + line;
        start = end + 1;
    }
    if (out.size() > 1000) out = out.substr(0, 1000) + "...";
    return out.empty() ? "(no output)" : out;
}

std::string submitting_mark(const std::string& host_id) { return "submitting:" + host_id; }

}  // namespace

CommandResult run_command(const std::vector<std::string>& argv, double timeout_s) {
    CommandResult r;
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) {
        r.error = std::strerror(errno);
        return r;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
    // agad blocks SIGTERM, SIGINT and SIGHUP in every thread (main.cpp); the command must not
    // inherit that mask, or scancel and sbatch could not be interrupted.
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t none;
    sigemptyset(&none);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = 0;
    const int rc = ::posix_spawnp(&pid, args[0], &actions, &attr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    ::close(fds[1]);
    if (rc != 0) {
        ::close(fds[0]);
        r.error = std::strerror(rc);
        return r;
    }
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(timeout_s));
    bool timed_out = false;
    char buf[4096];
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) {
            timed_out = true;
            break;
        }
        pollfd p{fds[0], POLLIN, 0};
        const int n = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) continue;
        const ssize_t got = ::read(fds[0], buf, sizeof buf);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;  // end of output: the command closed it (exited)
        if (r.output.size() < (1u << 20)) r.output.append(buf, static_cast<std::size_t>(got));
    }
    ::close(fds[0]);
    if (timed_out) ::kill(pid, SIGKILL);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (timed_out) {
        r.error = "no answer within " + number(timeout_s) + " s";
        return r;
    }
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (!WIFEXITED(status)) r.error = "ended by signal " + std::to_string(WTERMSIG(status));
    return r;
}

std::size_t slurm_array_size(std::size_t tasks, int max_parallel) {
    const std::size_t cap = max_parallel > 0 ? 2 * static_cast<std::size_t>(max_parallel) : tasks;
    return std::max<std::size_t>(1, std::min({tasks, cap, std::size_t{1000}}));
}

std::vector<std::string> sbatch_command(const ServerConfig& c, const std::string& job_id, std::size_t tasks) {
    const std::size_t n = slurm_array_size(tasks, c.slurm.max_parallel);
    std::string array = "--array=0-" + std::to_string(n - 1);
    if (c.slurm.max_parallel > 0) array += "%" + std::to_string(c.slurm.max_parallel);
    std::vector<std::string> argv{"sbatch", "--parsable", array, "--job-name=aga-" + job_id.substr(0, 12)};
    if (c.slurm.partition) argv.push_back("--partition=" + *c.slurm.partition);
    if (c.slurm.account) argv.push_back("--account=" + *c.slurm.account);
    if (c.slurm.time) argv.push_back("--time=" + *c.slurm.time);
    if (c.slurm.mem) argv.push_back("--mem=" + *c.slurm.mem);
    if (c.slurm.cpus_per_task > 0) argv.push_back("--cpus-per-task=" + std::to_string(c.slurm.cpus_per_task));
    argv.insert(argv.end(), c.slurm.extra.begin(), c.slurm.extra.end());
    // The element: `aga task` with the settings of agad's workers that a task's run reads
    // (leases, attempts, limits, files, kernels). exec: Slurm's signals (scancel, the time
    // limit, pre-emption) reach aga itself, which puts its running task back in the queue.
    std::vector<std::string> element{c.slurm.aga,
                                     "task",
                                     "--db",
                                     c.db_path,
                                     "--job",
                                     job_id,
                                     "--until-empty",
                                     "--lease-ms",
                                     std::to_string(c.lease_ms),
                                     "--heartbeat-ms",
                                     std::to_string(c.heartbeat_ms),
                                     "--max-attempts",
                                     std::to_string(c.max_attempts),
                                     "--max-trajectory-points",
                                     std::to_string(c.max_trajectory_points),
                                     "--max-job-seconds",
                                     number(c.max_job_seconds),
                                     "--max-sweep-cases",
                                     std::to_string(c.limits.max_sweep_cases),
                                     "--max-samples",
                                     std::to_string(c.limits.max_samples),
                                     "--max-evaluations",
                                     number(c.limits.max_evaluations),
                                     "--max-grid-points",
                                     std::to_string(c.limits.max_grid_points),
                                     "--store-pool",
                                     "2"};
    if (c.kernels_path) element.insert(element.end(), {"--kernels", *c.kernels_path});
    if (c.data_dir)
        element.insert(element.end(),
                       {"--data-dir", *c.data_dir, "--max-file-bytes", std::to_string(c.max_file_bytes)});
    std::string wrap = "exec";
    for (const auto& w : element) wrap += " " + sh_quote(w);
    argv.push_back("--wrap=" + wrap);
    return argv;
}

SlurmExecutor::SlurmExecutor(Store& store, const ServerConfig& config) : m_store(store), m_config(config) {}

SlurmExecutor::~SlurmExecutor() { stop(); }

void SlurmExecutor::start() {
    m_thread = std::thread([this] { loop(); });
}

void SlurmExecutor::stop() {
    {
        std::lock_guard lock(m_mutex);
        m_stopping = true;
    }
    m_wake.notify_all();
    if (m_thread.joinable()) m_thread.join();
}

void SlurmExecutor::notify() {
    {
        std::lock_guard lock(m_mutex);
        m_pending = true;
    }
    m_wake.notify_all();
}

void SlurmExecutor::cancel(const JobRecord& rec) {
    // Not handed over yet, or being handed over: hand_over checks once sbatch has answered.
    if (rec.executor != "slurm" || !rec.executor_ref || rec.executor_ref->rfind("submitting:", 0) == 0)
        return;
    {
        std::lock_guard lock(m_mutex);
        m_cancels.emplace_back(rec.id, *rec.executor_ref);
    }
    m_wake.notify_all();
}

void SlurmExecutor::loop() {
    auto last_watch = std::chrono::steady_clock::now();
    for (;;) {
        std::vector<std::pair<std::string, std::string>> cancels;
        {
            std::unique_lock lock(m_mutex);
            // The timeout is a safety net: a job stored by another agad on the same store (or
            // before a restart) is handed over within a second.
            m_wake.wait_for(lock, std::chrono::seconds(1),
                            [&] { return m_stopping || m_pending || !m_cancels.empty(); });
            if (m_stopping) return;
            m_pending = false;
            cancels.swap(m_cancels);
        }
        for (const auto& [id, slurm_id] : cancels) scancel(id, slurm_id);
        std::vector<JobRecord> jobs;
        try {
            jobs = m_store.jobs_to_hand_over("slurm", submitting_mark(m_config.host_id));
        } catch (const std::exception& e) {
            log_event("slurm.store_error", {{"message", e.what()}});
        }
        for (const auto& rec : jobs) {
            {
                std::lock_guard lock(m_mutex);
                if (m_stopping) return;
            }
            hand_over(rec, std::nullopt);
        }
        if (std::chrono::steady_clock::now() - last_watch > k_watch_period) {
            last_watch = std::chrono::steady_clock::now();
            watch();
        }
    }
}

// Slurm's view of an array: alive while any element is pending or running. squeue lists them
// (-r: one line an element); once the array is done it lists none, or, after slurmctld forgot it
// (MinJobAge), refuses the id. Anything else (slurmctld unreachable) is no answer.
std::optional<bool> SlurmExecutor::array_alive(const std::string& slurm_job_id) {
    const CommandResult r = run_command({"squeue", "-h", "-r", "-j", slurm_job_id, "-o", "%i"}, 30.0);
    if (r.status == 0) return r.output.find_first_not_of(" \n") != std::string::npos;
    if (r.output.find("Invalid job id") != std::string::npos) return false;
    return std::nullopt;
}

// An array whose elements are all gone while its job still has tasks to run (every element
// killed, or failing at once: an aga binary the nodes cannot run) gets a new array for the
// unfinished tasks, up to --max-attempts arrays in all; then the job fails, naming the arrays.
void SlurmExecutor::watch() {
    std::vector<JobRecord> jobs;
    try {
        jobs = m_store.unfinished_jobs_of("slurm");
    } catch (const std::exception& e) {
        log_event("slurm.store_error", {{"message", e.what()}});
        return;
    }
    for (const auto& rec : jobs) {
        if (!rec.executor_ref || rec.executor_ref->rfind("submitting:", 0) == 0) continue;
        const std::string& slurm_id = *rec.executor_ref;
        const auto alive = array_alive(slurm_id);
        if (!alive || *alive) continue;
        try {
            std::size_t unfinished = 0, total = 0;
            for (const auto& t : m_store.tasks(rec.id, false)) {
                unfinished += !is_finished(t.status);
                ++total;
            }
            // All stored: the element that stored the last one died before the job's result;
            // agad's heartbeat aggregates it (WorkerPool).
            if (unfinished == 0) continue;
            auto& arrays = m_arrays[rec.id];
            if (arrays.empty() || arrays.back() != slurm_id) arrays.push_back(slurm_id);
            if (static_cast<int>(arrays.size()) >= m_config.max_attempts) {
                std::string ids;
                for (const auto& a : arrays) ids += (ids.empty() ? "" : ", ") + a;
                const std::string message =
                    "the job's Slurm job arrays (" + ids + ") ended with " + std::to_string(unfinished) +
                    " of its " + std::to_string(total) +
                    " tasks unfinished; the elements' output (sbatch --output) says why";
                log_event("slurm.arrays_ended", {{"id", rec.id}, {"message", message}});
                if (m_store.fail_unfinished(rec.id, "executor_failed", message))
                    log_event("job.failed",
                              {{"id", rec.id}, {"type", rec.type}, {"reason", "executor_failed"}});
                m_arrays.erase(rec.id);
                continue;
            }
            log_event("slurm.array_ended",
                      {{"id", rec.id}, {"slurm_job_id", slurm_id}, {"unfinished", unfinished}});
        } catch (const std::exception& e) {
            log_event("slurm.store_error", {{"id", rec.id}, {"message", e.what()}});
            continue;
        }
        hand_over(rec, slurm_id);
    }
}

void SlurmExecutor::hand_over(const JobRecord& rec, const std::optional<std::string>& ended_array) {
    try {
        // Claimed first: of the agad hosts sharing the store, the one that marks the job submits
        // its array. (A host that dies between the mark and sbatch's answer leaves the job
        // queued under its mark; the same --host-id started again hands it over.) A new array
        // for a job whose array ended is claimed from that array's id the same way.
        const std::string mark = submitting_mark(m_config.host_id);
        if (rec.executor_ref != mark && !m_store.set_executor_ref(rec.id, mark, ended_array)) return;
        std::size_t tasks = 0;
        for (const auto& t : m_store.tasks(rec.id, false)) tasks += !ended_array || !is_finished(t.status);
        const auto argv = sbatch_command(m_config, rec.id, tasks);
        const CommandResult r = run_command(argv, 60.0);
        std::string failure;
        std::string slurm_id;
        if (r.status < 0 && r.output.empty()) {
            failure = "agad could not run sbatch (" + r.error +
                      "); --executor slurm needs Slurm's sbatch on agad's PATH";
        } else if (r.status != 0) {
            failure = "Slurm refused the job's array: " + slurm_answer(r.output) +
                      (r.error.empty() ? "" : " (" + r.error + ")");
        } else {
            // --parsable: "JOBID" or "JOBID;CLUSTER" on the last line (warnings may come first).
            std::string last = slurm_answer(r.output);
            if (const auto sep = last.rfind("; "); sep != std::string::npos) last = last.substr(sep + 2);
            slurm_id = last.substr(0, last.find(';'));
            if (slurm_id.empty() || !std::all_of(slurm_id.begin(), slurm_id.end(),
                                                 [](unsigned char ch) { return std::isdigit(ch); })) {
                failure = "sbatch answered '" + slurm_answer(r.output) + "', not a Slurm job id";
                slurm_id.clear();
            }
        }
        if (!failure.empty()) {
            log_event("slurm.submit_failed", {{"id", rec.id}, {"message", failure}});
            if (m_store.fail_unfinished(rec.id, "executor_failed", failure))
                log_event("job.failed", {{"id", rec.id}, {"type", rec.type}, {"reason", "executor_failed"}});
            return;
        }
        m_store.set_executor_ref(rec.id, slurm_id, mark);
        log_event("slurm.submitted", {{"id", rec.id},
                                      {"slurm_job_id", slurm_id},
                                      {"replaces", ended_array ? json(*ended_array) : json(nullptr)},
                                      {"elements", slurm_array_size(tasks, m_config.slurm.max_parallel)},
                                      {"tasks", tasks}});
        // A DELETE while sbatch ran found no Slurm job id to cancel: cancel it here.
        const auto now = m_store.get(rec.id);
        if (!now || now->status == Status::cancelled) scancel(rec.id, slurm_id);
    } catch (const std::exception& e) {
        // The store failed: the job stays queued without a Slurm job id and is handed over on
        // the next pass.
        log_event("slurm.store_error", {{"id", rec.id}, {"message", e.what()}});
    }
}

void SlurmExecutor::scancel(const std::string& job_id, const std::string& slurm_job_id) {
    const CommandResult r = run_command({"scancel", slurm_job_id}, 30.0);
    if (r.status == 0)
        log_event("slurm.cancelled", {{"id", job_id}, {"slurm_job_id", slurm_job_id}});
    else
        log_event("slurm.cancel_failed", {{"id", job_id},
                                          {"slurm_job_id", slurm_job_id},
                                          {"message", r.error.empty() ? slurm_answer(r.output) : r.error}});
}

}  // namespace aga::server
