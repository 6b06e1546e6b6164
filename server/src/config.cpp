#include "aga/server/config.hpp"

#include <unistd.h>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "aga/server/store.hpp"
#include "aga/version.hpp"

namespace aga::server {

namespace {

long long parse_integer(const std::string& flag, const std::string& text, long long lo, long long hi) {
    long long v = 0;
    const auto* end = text.data() + text.size();
    const auto [p, ec] = std::from_chars(text.data(), end, v);
    if (ec != std::errc() || p != end || v < lo || v > hi)
        throw std::invalid_argument(flag + " expects an integer in [" + std::to_string(lo) + ", " +
                                    std::to_string(hi) + "], got '" + text + "'");
    return v;
}

double parse_real(const std::string& flag, const std::string& text, double lo, double hi) {
    std::size_t used = 0;
    double v = 0;
    try {
        v = std::stod(text, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != text.size() || !(v >= lo && v <= hi))
        throw std::invalid_argument(flag + " expects a number in [" + std::to_string(lo) + ", " +
                                    std::to_string(hi) + "], got '" + text + "'");
    return v;
}

// The token from a file (kept out of the command line, which every local user can read in
// /proc/PID/cmdline): its content without one trailing newline (LF or CRLF), as `echo` writes it.
std::string read_token_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::invalid_argument("--token-file: cannot read '" + path + "'");
    std::string token((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (token.size() > 4096)
        throw std::invalid_argument("--token-file: '" + path + "' is longer than 4096 bytes");
    if (!token.empty() && token.back() == '\n') token.pop_back();
    if (!token.empty() && token.back() == '\r') token.pop_back();
    if (token.find_first_of("\r\n") != std::string::npos)
        throw std::invalid_argument("--token-file: '" + path + "' holds more than one line");
    return token;
}

}  // namespace

std::string usage() {
    return R"(usage: agad [options]
  --listen HOST:PORT            address to serve (default 127.0.0.1:8470; port 0 = ephemeral)
  --db PATH|URI                 SQLite job store file (default ./aga.db), or a PostgreSQL
                                connection URI postgresql://... shared by several hosts
  --workers N                   job worker threads (default: number of cores)
  --kernels PATH                meta-kernel or folder of SPICE kernels (optional)
  --token TOKEN                 require "Authorization: Bearer TOKEN" on every route but /v1/health, /v1/ready
                                (visible to every local user in ps: prefer one of the next two)
  --token-file FILE             the token is FILE's content (one trailing newline dropped)
                                AGAD_TOKEN in the environment: the token, when no flag gives one
  --max-body-bytes N            largest accepted request body (default 1048576) -> 413 beyond
  --max-queue N                 most jobs waiting (default 1000) -> 503 with Retry-After beyond
  --max-trajectory-points N     rows kept per trajectory (default 200000; decimated beyond)
  --max-attempts N              runs a job may start before a crash marks it failed (default 3)
  --progress-interval-ms N      least time between progress writes of a job (default 250)
  --shutdown-grace-s S          SIGTERM waits this long for running jobs to re-queue (default 10)
  --http-threads N              HTTP worker threads (default 8)
  --header-timeout-s S          a request's headers must arrive within S (default 10) -> 408
  --body-timeout-s S            its body within S of the headers (default 60) -> 408
  --idle-timeout-s S            keep-alive connections idle this long are closed (default 5)
  --read-timeout-s S            any single read or write of a request (default 10)
  --web-root DIR                the viewer's built files, served at / (default: the build tree's)
  --examples DIR                example jobs the viewer lists, read-only (default: the source's)
  --max-sweep-cases N           most cases of one sweep job (default 10000) -> 400 beyond
  --host-id ID                  this host's name in leases and runs (default hostname-pid)
  --lease-ms N                  a running job's lease; another host takes it over after this
                                long without renewal (default 15000)
  --heartbeat-ms N              lease renewal and cancellation poll period (default 1000;
                                at most a third of the lease)
  --store-pool N                PostgreSQL connections of this host (default 8)
  --max-samples N               most montecarlo samples per job (default 100000)
  --max-evaluations N           most population x (generations+1) x islands per job (default 2e7)
  --max-grid-points N           most aerodb alpha x (mach + speed_ratio) points (default 1000000)
  --max-job-seconds S           wall time of one run before it is stopped and fails (default 21600)
  --data-dir DIR                specs may name files relative to DIR (default: specs name no files)
  --max-file-bytes N            largest file a spec may name under --data-dir (default 67108864)
  --executor local|slurm        who runs fan-out jobs' tasks (sweep, montecarlo chunks, islands,
                                corridor): this agad's workers (default), or one Slurm job array
                                per job whose elements run `aga task` (needs a PostgreSQL --db)
  --slurm-partition NAME        the arrays' sbatch partition (default: the cluster's)
  --slurm-account NAME          the arrays' sbatch account
  --slurm-time T                sbatch time limit of each element (Slurm's formats, e.g. 30, 1:00:00)
  --slurm-mem M                 sbatch memory of each element (e.g. 2G, 500M)
  --slurm-cpus-per-task N       sbatch CPUs per task
  --slurm-max-parallel K        elements running at once (the array's %K; default: no limit)
  --slurm-extra "FLAGS"         more sbatch options, split at spaces (a QOS, an output file ...)
  --slurm-aga PATH              the aga binary the elements run (default: aga beside agad)
  --help, --version
)";
}

std::optional<ServerConfig> parse_args(const std::vector<std::string>& args) {
    ServerConfig c;
    bool token_flag = false;
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        if (a == "--help" || a == "-h") {
            std::cout << usage();
            return std::nullopt;
        }
        if (a == "--version") {
            std::cout << "agad " << aga::version_string << "\n";
            return std::nullopt;
        }
        // Both "--flag value" and "--flag=value".
        std::string flag = a, value;
        bool has_value = false;
        if (const auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
            flag = a.substr(0, eq);
            value = a.substr(eq + 1);
            has_value = true;
        }
        const auto next = [&]() -> std::string {
            if (has_value) return value;
            if (i + 1 >= args.size()) throw std::invalid_argument(flag + " needs a value");
            return args[++i];
        };
        if (flag == "--listen") {
            const std::string v = next();
            const auto colon = v.rfind(':');
            if (colon == std::string::npos || colon == 0)
                throw std::invalid_argument("--listen expects HOST:PORT, got '" + v + "'");
            c.host = v.substr(0, colon);
            if (c.host.size() > 2 && c.host.front() == '[' && c.host.back() == ']')
                c.host = c.host.substr(1, c.host.size() - 2);
            c.port = static_cast<int>(parse_integer("--listen port", v.substr(colon + 1), 0, 65535));
        } else if (flag == "--db") {
            c.db_path = next();
            if (c.db_path.empty()) throw std::invalid_argument("--db needs a path");
        } else if (flag == "--workers") {
            c.workers = static_cast<unsigned>(parse_integer(flag, next(), 1, 1024));
        } else if (flag == "--kernels") {
            c.kernels_path = next();
        } else if (flag == "--token" || flag == "--token-file") {
            if (token_flag) throw std::invalid_argument("give only one of --token and --token-file");
            token_flag = true;
            c.token = flag == "--token" ? next() : read_token_file(next());
            if (c.token->empty()) throw std::invalid_argument(flag + " must not be empty");
        } else if (flag == "--max-body-bytes") {
            c.max_body_bytes = static_cast<std::size_t>(parse_integer(flag, next(), 64, 1LL << 32));
        } else if (flag == "--max-queue") {
            c.max_queue = static_cast<std::size_t>(parse_integer(flag, next(), 0, 100000000));
        } else if (flag == "--max-trajectory-points") {
            c.max_trajectory_points = static_cast<std::size_t>(parse_integer(flag, next(), 2, 100000000));
        } else if (flag == "--max-attempts") {
            c.max_attempts = static_cast<int>(parse_integer(flag, next(), 1, 1000));
        } else if (flag == "--progress-interval-ms") {
            c.progress_interval_ms = static_cast<int>(parse_integer(flag, next(), 0, 3600000));
        } else if (flag == "--shutdown-grace-s") {
            c.shutdown_grace_s = parse_real(flag, next(), 0.0, 3600.0);
        } else if (flag == "--max-sweep-cases") {
            c.limits.max_sweep_cases = static_cast<std::size_t>(parse_integer(flag, next(), 1, 10000000));
        } else if (flag == "--http-threads") {
            c.http_threads = static_cast<unsigned>(parse_integer(flag, next(), 1, 1024));
        } else if (flag == "--header-timeout-s") {
            c.header_timeout_s = parse_real(flag, next(), 0.01, 3600.0);
        } else if (flag == "--body-timeout-s") {
            c.body_timeout_s = parse_real(flag, next(), 0.01, 86400.0);
        } else if (flag == "--idle-timeout-s") {
            c.idle_timeout_s = parse_real(flag, next(), 0.01, 3600.0);
        } else if (flag == "--read-timeout-s") {
            c.read_timeout_s = parse_real(flag, next(), 0.01, 3600.0);
        } else if (flag == "--web-root") {
            c.web_root = next();
        } else if (flag == "--examples") {
            c.examples_dir = next();
        } else if (flag == "--host-id") {
            c.host_id = next();
            if (c.host_id.empty() || c.host_id.size() > 200)
                throw std::invalid_argument("--host-id expects 1 to 200 characters");
        } else if (flag == "--lease-ms") {
            c.lease_ms = static_cast<int>(parse_integer(flag, next(), 100, 3600000));
        } else if (flag == "--heartbeat-ms") {
            c.heartbeat_ms = static_cast<int>(parse_integer(flag, next(), 10, 600000));
        } else if (flag == "--store-pool") {
            c.store_pool = static_cast<int>(parse_integer(flag, next(), 1, 1000));
        } else if (flag == "--max-samples") {
            c.limits.max_samples = static_cast<std::size_t>(parse_integer(flag, next(), 1, 100000000));
        } else if (flag == "--max-evaluations") {
            c.limits.max_evaluations = parse_real(flag, next(), 1.0, 1e15);
        } else if (flag == "--max-grid-points") {
            c.limits.max_grid_points = static_cast<std::size_t>(parse_integer(flag, next(), 1, 1000000000));
        } else if (flag == "--max-job-seconds") {
            c.max_job_seconds = parse_real(flag, next(), 0.1, 1e7);
        } else if (flag == "--data-dir") {
            c.data_dir = next();
            if (c.data_dir->empty()) throw std::invalid_argument("--data-dir needs a directory");
        } else if (flag == "--max-file-bytes") {
            c.max_file_bytes = static_cast<std::size_t>(parse_integer(flag, next(), 1, 1LL << 40));
        } else if (flag == "--executor") {
            c.executor = next();
            if (c.executor != "local" && c.executor != "slurm")
                throw std::invalid_argument("--executor expects local or slurm, got '" + c.executor + "'");
        } else if (flag == "--slurm-partition" || flag == "--slurm-account") {
            const std::string v = next();
            if (v.empty() || v.size() > 200 || v.find_first_of(" \t\r\n,") != std::string::npos)
                throw std::invalid_argument(flag + " expects one name of 1 to 200 characters, got '" + v +
                                            "'");
            (flag == "--slurm-partition" ? c.slurm.partition : c.slurm.account) = v;
        } else if (flag == "--slurm-time") {
            // sbatch --time: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS (sbatch(1)).
            const std::string v = next();
            static const std::regex time_format(R"(^(\d+-)?\d+(:\d+){0,2}$)");
            if (!std::regex_match(v, time_format))
                throw std::invalid_argument(
                    "--slurm-time expects minutes, HH:MM:SS or D-HH:MM:SS (sbatch --time), got '" + v + "'");
            c.slurm.time = v;
        } else if (flag == "--slurm-mem") {
            const std::string v = next();
            static const std::regex mem_format(R"(^\d+[KMGT]?$)");
            if (!std::regex_match(v, mem_format))
                throw std::invalid_argument(
                    "--slurm-mem expects a size in megabytes or with K, M, G or T (sbatch --mem), got '" + v +
                    "'");
            c.slurm.mem = v;
        } else if (flag == "--slurm-cpus-per-task") {
            c.slurm.cpus_per_task = static_cast<int>(parse_integer(flag, next(), 1, 4096));
        } else if (flag == "--slurm-max-parallel") {
            c.slurm.max_parallel = static_cast<int>(parse_integer(flag, next(), 1, 1000000));
        } else if (flag == "--slurm-extra") {
            std::istringstream words(next());
            for (std::string w; words >> w;) c.slurm.extra.push_back(w);
        } else if (flag == "--slurm-aga") {
            c.slurm.aga = next();
            if (c.slurm.aga.empty()) throw std::invalid_argument("--slurm-aga needs a path");
        } else {
            throw std::invalid_argument("unknown argument '" + a + "' (see agad --help)");
        }
    }
    // Unlike the command line, the environment is readable by the process's user only.
    if (!token_flag)
        if (const char* env = std::getenv("AGAD_TOKEN"); env && *env) c.token = std::string(env);
    // A lease renewed less than about three times per period lapses on one late heartbeat.
    if (c.heartbeat_ms * 3 > c.lease_ms)
        throw std::invalid_argument("--heartbeat-ms must be at most a third of --lease-ms (" +
                                    std::to_string(c.lease_ms) + " ms), got " +
                                    std::to_string(c.heartbeat_ms));
    if (c.host_id.empty()) {
        char name[256] = {};
        if (::gethostname(name, sizeof name - 1) != 0) std::snprintf(name, sizeof name, "agad");
        c.host_id = std::string(name) + "-" + std::to_string(::getpid());
    }
    if (c.data_dir)
        c.files = aga::api::FilePolicy::within(*c.data_dir, c.max_file_bytes);  // throws: not a directory
    if (c.executor == "slurm") {
        // The array's elements are processes on other machines: they need a store every host
        // shares. A SQLite file is one process's (agad holds its lock, DatabaseLock).
        if (!is_postgres_uri(c.db_path))
            throw std::invalid_argument(
                "--executor slurm needs a PostgreSQL --db (postgresql://...): the array's elements "
                "share the store with agad, and a SQLite file belongs to one process");
        if (c.slurm.aga.empty()) {
            std::error_code ec;
            const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
            c.slurm.aga = ec ? std::string("aga") : (self.parent_path() / "aga").string();
        }
        if (c.slurm.aga.find('/') != std::string::npos) {
            if (::access(c.slurm.aga.c_str(), X_OK) != 0)
                throw std::invalid_argument("--slurm-aga: no executable aga at '" + c.slurm.aga +
                                            "' (give the path of the aga binary the array's elements run)");
            // `aga task` execs the program aga-task beside aga (docs/api.md): without it every
            // element would fail at once, and every attempt of every job with it.
            const auto worker = (std::filesystem::path(c.slurm.aga).parent_path() / "aga-task").string();
            if (::access(worker.c_str(), X_OK) != 0)
                throw std::invalid_argument("--slurm-aga: no executable aga-task beside '" + c.slurm.aga +
                                            "' (at '" + worker + "'; `aga task` runs it, install both)");
        }
    }
    return c;
}

}  // namespace aga::server
