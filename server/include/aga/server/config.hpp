#pragma once
// Settings of the daemon, filled from the command line (docs/api.md, "Programs").
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aga/api/file_policy.hpp"
#include "aga/api/limits.hpp"

namespace aga::ephemeris {
class Ephemeris;
}
#ifndef AGA_DEFAULT_WEB_ROOT
#define AGA_DEFAULT_WEB_ROOT ""
#endif
#ifndef AGA_DEFAULT_EXAMPLES_DIR
#define AGA_DEFAULT_EXAMPLES_DIR ""
#endif

namespace aga::server {

// agad --executor slurm: how a fan-out job's tasks become one Slurm job array (docs/scale.md,
// "Slurm"). Unset strings leave sbatch's (and the cluster's) defaults.
struct SlurmSettings {
    std::optional<std::string> partition;  // sbatch --partition
    std::optional<std::string> account;    // sbatch --account
    std::optional<std::string> time;       // sbatch --time, each array element's limit
    std::optional<std::string> mem;        // sbatch --mem, per element
    int cpus_per_task = 0;                 // sbatch --cpus-per-task (0: Slurm's default)
    int max_parallel = 0;                  // the %K of --array=0-N%K (0: no limit)
    std::vector<std::string> extra;        // more sbatch flags, as given
    std::string aga;                       // the aga binary the elements run (default: beside agad)
};

struct ServerConfig {
    std::string host = "127.0.0.1";
    int port = 8470;  // 0 asks the kernel for an ephemeral port
    std::string db_path = "./aga.db";
    unsigned workers = 0;  // 0 -> std::thread::hardware_concurrency()
    // --kernels: the path, and the kernels main() loaded from it before serving (null: none),
    // which every job's JobContext::ephemeris and every validation get.
    std::optional<std::string> kernels_path;
    std::shared_ptr<const aga::ephemeris::Ephemeris> ephemeris;
    std::optional<std::string> token;

    std::size_t max_body_bytes = 1 << 20;
    std::size_t max_queue = 1000;  // queued jobs; beyond it POST answers 503
    std::size_t max_trajectory_points = 200000;
    int max_attempts = 3;            // runs interrupted by a crash before a job fails
    int progress_interval_ms = 250;  // throttle of progress writes to the store
    int retry_after_s = 5;           // advertised when the queue is full
    double shutdown_grace_s = 10.0;  // how long SIGTERM waits for running jobs to stop
    unsigned http_threads = 8;
    // Slow clients: connections wait for their headers in one poller thread, not in
    // an HTTP thread; these bound each phase of a request (guarded_http.hpp).
    double header_timeout_s = 10.0;  // first byte to the end of the headers -> 408 beyond
    double body_timeout_s = 60.0;    // end of the headers to the end of the body
    double idle_timeout_s = 5.0;     // keep-alive wait for the next request
    double read_timeout_s = 10.0;    // any single read or write
    // The viewer's files and the examples it lists; CMake compiles in the build
    // tree's folders as defaults, `--web-root` / `--examples` point at an install.
    std::string web_root = AGA_DEFAULT_WEB_ROOT;
    std::string examples_dir = AGA_DEFAULT_EXAMPLES_DIR;
    // Several hosts on one PostgreSQL store (docs/scale.md). The host id names this agad's
    // leases and runs; empty means hostname-pid, filled in by parse_args.
    std::string host_id;
    int lease_ms = 15000;              // a claim lapses after this long without renewal
    int heartbeat_ms = 1000;           // lease renewal, cancellation poll and expiry sweep period
    int store_pool = 8;                // PostgreSQL connections per host
    double max_job_seconds = 21600.0;  // wall time of one run; beyond it the job fails (time_limit)
    std::size_t max_json_depth = 64;   // nesting of a POSTed body; deeper -> 400 before parsing
    // Files a spec may name: none by default; --data-dir DIR allows names relative to DIR.
    std::optional<std::string> data_dir;
    std::size_t max_file_bytes = std::size_t{64} << 20;
    aga::api::FilePolicy files = aga::api::FilePolicy::refuse();
    aga::api::JobLimits limits;  // work per job (--max-samples, --max-evaluations, --max-grid-points)
    // Who runs fan-out jobs' tasks: "local" (this agad's workers) or "slurm" (a job array whose
    // elements run `aga task`; plain jobs stay on the workers).
    std::string executor = "local";
    SlurmSettings slurm;
};

// Parses argv; throws std::invalid_argument with a message naming the bad flag.
// Returns std::nullopt when --help or --version was handled (text written to stdout).
std::optional<ServerConfig> parse_args(const std::vector<std::string>& args);

std::string usage();

}  // namespace aga::server
