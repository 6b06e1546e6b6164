// `aga`: the command line (docs/api.md, "`aga` — the command line"). `aga run JOB.json` runs one
// job in-process and prints the result document; exit 0 on success, 2 on an invalid job, 1 on a
// failed run (a RunError, with its message, or a cancellation), 3 on an internal error (a bug: a
// generic message; its text only with AGA_DEBUG=1), the policy of agad's run_failed and
// internal_error (aga/api/failure.hpp).
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aga/api/failure.hpp"
#include "aga/api/job.hpp"
#include "aga/api/schema.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/version.hpp"
#include "ephemeris_commands.hpp"

namespace {

using aga::api::json;

void usage(std::ostream& os) {
    os << "usage:\n"
          "  aga [--kernels PATH]... run JOB.json [--trajectory FILE.csv] [--oem FILE.oem] "
          "[--progress|--quiet]\n"
          "                                                 run a job in-process, print the result; a "
          "progress bar\n"
          "                                                 on stderr when it is a terminal (--progress: "
          "always)\n"
          "  aga validate JOB.json                          check a job, print it with defaults filled in\n"
          "  aga types                                      list the job types with their descriptions\n"
          "  aga schema [TYPE]                              JSON Schema of a job type (no TYPE: the index)\n"
          "  aga [--kernels PATH]... state --target NAME|ID --observer NAME|ID --epoch EPOCH --frame "
          "J2000|ECLIPJ2000\n"
          "  aga kernels FILE...                            list an SPK's segments and coverage\n"
          "  aga task --db PATH|URI [--job ID] [--until-empty] [agad's worker flags]\n"
          "                                                 run stored tasks of fan-out jobs (a Slurm array "
          "element)\n"
          "--kernels loads an SPK, text kernel, meta-kernel or folder of kernels (as agad --kernels).\n"
          "  aga --help | --version\n"
          "JOB.json is {\"type\": T, \"name\": optional, \"spec\": {...}} as POSTed to agad; '-' reads "
          "stdin.\n"
          "Exit status: 0 success, 2 invalid job (message on stderr), 1 failed run, 3 internal error\n"
          "(a bug in aga; AGA_DEBUG=1 prints its detail).\n";
}

bool read_job(const std::string& path, json& job) {
    std::stringstream buf;
    if (path == "-") {
        buf << std::cin.rdbuf();
    } else {
        std::ifstream in(path);
        if (!in) {
            std::cerr << "aga: cannot open '" << path << "'\n";
            return false;
        }
        buf << in.rdbuf();
    }
    try {
        job = json::parse(buf.str());
    } catch (const json::parse_error& e) {
        std::cerr << "aga: invalid job: '" << path << "' is not valid JSON: " << e.what() << "\n";
        return false;
    }
    return true;
}

void print_validation_error(const std::string& message, const std::string& field) {
    std::cerr << "aga: invalid job: " << message;
    if (!field.empty()) std::cerr << " (field: " << field << ")";
    std::cerr << "\n";
}

// A job's progress_detail in a few words: "gen 12/300 best 3.21 evals 3600", "samples 40/100",
// "evals 1200/5000", "cases 3/10" (JobContext::progress_detail lists the keys).
std::string describe_detail(const json& d) {
    if (!d.is_object()) return "";
    std::ostringstream os;
    auto count = [&](const char* label, const char* done, const char* total) {
        if (!d.contains(done) || !d[done].is_number()) return;
        os << (os.tellp() > 0 ? "  " : "") << label << " " << d[done].dump();
        if (d.contains(total) && d[total].is_number()) os << "/" << d[total].dump();
    };
    count("gen", "generation", "generations");
    if (d.contains("best") && d["best"].is_number())
        os << (os.tellp() > 0 ? "  " : "") << "best " << std::setprecision(4) << d["best"].get<double>();
    count("evals", "evaluations", "evaluations_total");
    count("samples", "samples_done", "samples");
    count("cases", "cases_done", "cases");
    return os.str();
}

// A progress bar on stderr: redrawn when the fraction moves by a percent or every half second,
// from whichever thread reports (the job's own callbacks may come from worker threads), with the
// job's progress detail and the time left at the pace so far.
class ProgressBar {
public:
    void detail(const json& d) {
        std::lock_guard<std::mutex> lk(m_mutex);
        m_detail = describe_detail(d);
    }
    void operator()(double f) {
        std::lock_guard<std::mutex> lk(m_mutex);
        const auto now = std::chrono::steady_clock::now();
        const int pct = static_cast<int>(f * 100.0 + 1e-9);
        if (pct == m_last_pct && now - m_last_draw < std::chrono::milliseconds(500)) return;
        m_last_pct = pct;
        m_last_draw = now;
        const int width = 30, filled = std::clamp(pct, 0, 100) * width / 100;
        const double t = std::chrono::duration<double>(now - m_start).count();
        std::string eta;
        if (f >= 0.01 && f < 1.0)
            eta = "  ETA " + std::to_string(static_cast<long>(t * (1.0 - f) / f + 0.5)) + " s";
        // \033[K clears what a longer line drew before.
        std::fprintf(stderr, "\r[%s%s] %3d%%  %.1f s%s%s%s\033[K", std::string(filled, '#').c_str(),
                     std::string(width - filled, '.').c_str(), pct, t, eta.c_str(),
                     m_detail.empty() ? "" : "  ", m_detail.c_str());
        std::fflush(stderr);
        m_drawn = true;
    }
    void finish() {
        std::lock_guard<std::mutex> lk(m_mutex);
        if (m_drawn) std::fputc('\n', stderr);
    }

private:
    std::mutex m_mutex;
    std::string m_detail;
    int m_last_pct = -1;
    bool m_drawn = false;
    std::chrono::steady_clock::time_point m_start = std::chrono::steady_clock::now(), m_last_draw{};
};

// A failed command's message and exit status (docs/api.md, "aga"), from the failure as agad
// would record it: 2 an invalid job, 1 a failed or cancelled run, 3 a bug. As agad's
// internal_error, a bug gets a generic message, not the exception's text, which only AGA_DEBUG=1
// shows (aga has no log).
int report_failure(const aga::api::Failure& f) {
    using Kind = aga::api::Failure::Kind;
    switch (f.kind) {
        case Kind::validation:
            print_validation_error(f.message, f.field);
            return 2;
        case Kind::cancelled:
            std::cerr << "aga: run cancelled\n";
            return 1;
        case Kind::run_failed:
            std::cerr << "aga: run failed: " << f.message << "\n";
            return 1;
        case Kind::internal:
            break;
    }
    std::cerr << "aga: internal error: the run failed because of a bug in aga, not in the job; please report "
                 "it with the job file (AGA_DEBUG=1 shows the detail)\n";
    if (const char* debug = std::getenv("AGA_DEBUG"); debug && *debug && std::string(debug) != "0")
        std::cerr << "aga: detail: " << f.detail << "\n";
    return 3;
}

// A result's warnings (docs/api.md, "Warnings") on stderr, one line each, so that they are seen
// while the document on stdout stays machine-readable.
void print_warnings(const json& warnings) {
    if (!warnings.is_array()) return;
    for (const auto& w : warnings)
        std::cerr << "aga: warning: " << w.value("message", std::string()) << " ["
                  << w.value("code", std::string())
                  << (w.value("field", std::string()).empty() ? "" : ", " + w.value("field", std::string()))
                  << "]\n";
}

int cmd_run(const std::vector<std::string>& args, const aga::ephemeris::Ephemeris* eph) {
    std::string job_path, traj_path, oem_path;
    bool progress = isatty(STDERR_FILENO) != 0;
    for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "--trajectory" && i + 1 < args.size())
            traj_path = args[++i];
        else if (args[i] == "--oem" && i + 1 < args.size())
            oem_path = args[++i];
        else if (args[i] == "--progress")
            progress = true;
        else if (args[i] == "--quiet")
            progress = false;
        else if (args[i].rfind("--", 0) == 0) {
            std::cerr << "aga run: unknown option '" << args[i] << "'\n";
            return 2;
        } else if (job_path.empty())
            job_path = args[i];
        else {
            std::cerr << "aga run: more than one job file\n";
            return 2;
        }
    }
    if (job_path.empty()) {
        usage(std::cerr);
        return 2;
    }
    json job;
    if (!read_job(job_path, job)) return 2;
    // --oem: a patch job's passes or a tour's legs in J2000 axes as a CCSDS OEM (spec.outputs.oem
    // turned on for this run; result.outputs.oem as written there). Other types have no such states.
    bool oem_in_result = false;
    if (!oem_path.empty()) {
        const std::string type = job.is_object() ? job.value("type", "") : "";
        if ((type != "patch" && type != "tour") || !job.contains("spec") || !job["spec"].is_object()) {
            std::cerr << "aga run: --oem: only 'patch' and 'tour' jobs have the J2000 states an OEM holds\n";
            return 2;
        }
        json& outputs = job["spec"]["outputs"];
        if (outputs.is_null()) outputs = json::object();
        if (outputs.is_object()) {
            oem_in_result = outputs.value("oem", false) == true;
            outputs["oem"] = true;
        }
    }
    ProgressBar bar;
    try {
        aga::api::JobContext ctx;
        ctx.ephemeris = eph;
        ctx.files = aga::api::FilePolicy::local();  // the user's own machine: local paths
        if (progress) {
            ctx.progress = [&bar](double f) { bar(f); };
            ctx.progress_detail = [&bar](const json& d) { bar.detail(d); };
        }
        aga::api::JobOutput out = aga::api::run_job(job, ctx);
        bar.finish();
        if (!oem_path.empty()) {
            const json* text = out.result.contains("outputs") ? &out.result["outputs"] : nullptr;
            if (!text || !text->contains("oem")) {
                std::cerr << "aga: --oem: the run produced no OEM"
                          << (text && text->contains("error") ? ": " + (*text)["error"].get<std::string>()
                                                              : "")
                          << "\n";
                return 1;
            }
            std::ofstream f(oem_path);
            f << (*text)["oem"].get<std::string>();
            if (!f) {
                std::cerr << "aga: cannot write '" << oem_path << "'\n";
                return 1;
            }
            if (!oem_in_result) {
                out.result["outputs"].erase("oem");
                out.result["outputs"].erase("oem_states");
                if (out.result["outputs"].empty()) out.result.erase("outputs");
                out.result["spec"]["outputs"]["oem"] = false;
            }
        }
        std::cout << out.result.dump(2) << "\n";
        print_warnings(out.result.value("warnings", json::array()));
        if (!traj_path.empty()) {
            if (!out.trajectory) {
                std::cerr << "aga: this job type has no trajectory\n";
            } else {
                std::ofstream f(traj_path);
                f << out.trajectory->to_csv();
                if (!f) {
                    std::cerr << "aga: cannot write '" << traj_path << "'\n";
                    return 1;
                }
            }
        }
        return 0;
    } catch (...) {
        bar.finish();
        return report_failure(aga::api::classify_failure(std::current_exception()));
    }
}

int cmd_validate(const std::vector<std::string>& args, const aga::ephemeris::Ephemeris* eph) {
    if (args.size() != 1) {
        usage(std::cerr);
        return 2;
    }
    json job;
    if (!read_job(args[0], job)) return 2;
    try {
        aga::api::ValidationContext ctx;
        ctx.files = aga::api::FilePolicy::local();
        ctx.ephemeris = eph;
        const aga::api::ParsedJob parsed = aga::api::parse_job(job, ctx);
        std::cout << parsed.job.dump(2) << "\n";
        print_warnings(aga::api::warnings_json(parsed.spec.warnings()));
        return 0;
    } catch (...) {
        // Validation runs nothing: any failure but an invalid job is a bug, as in `aga run`.
        aga::api::Failure f = aga::api::classify_failure(std::current_exception());
        if (f.kind != aga::api::Failure::Kind::validation) f.kind = aga::api::Failure::Kind::internal;
        return report_failure(f);
    }
}

// `aga task` is the program aga-task beside this one: the store's code (SQLite, libpq, the HTTP
// library that the worker pool shares with agad) is linked into that program only, so that every
// other `aga` command starts without loading some thirty shared libraries (half the CPU of an
// `aga run` of a patch job went to the dynamic loader). exec keeps the process, so Slurm's
// signals reach the worker as they reached `aga task`.
int exec_task_worker(const char* argv0, const std::vector<std::string>& args) {
    std::string self;
    {
        std::vector<char> buf(4096);
        const ssize_t n = readlink("/proc/self/exe", buf.data(), buf.size() - 1);
        self = n > 0 ? std::string(buf.data(), static_cast<std::size_t>(n)) : std::string(argv0);
    }
    const std::size_t slash = self.rfind('/');
    const std::string worker =
        (slash == std::string::npos ? std::string() : self.substr(0, slash + 1)) + "aga-task";
    std::vector<std::string> owned{worker};
    owned.insert(owned.end(), args.begin(), args.end());
    std::vector<char*> av;
    for (auto& a : owned) av.push_back(a.data());
    av.push_back(nullptr);
    // Without /proc (self then is argv[0]) an aga found on PATH has no folder: aga-task is looked
    // up on PATH too.
    if (slash == std::string::npos)
        execvp(worker.c_str(), av.data());
    else
        execv(worker.c_str(), av.data());
    std::cerr << "aga task: cannot run " << worker << ": " << std::strerror(errno)
              << " (aga-task is built and installed beside aga)\n";
    return 1;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> all(argv + 1, argv + argc), args, kernels;
    for (std::size_t i = 0; i < all.size(); ++i) {
        if (all[i] == "--kernels" && args.empty()) {
            if (i + 1 >= all.size()) {
                std::cerr << "aga: --kernels needs a path\n";
                return 2;
            }
            kernels.push_back(all[++i]);
        } else {
            args.push_back(all[i]);
        }
    }
    if (args.empty()) {
        usage(std::cerr);
        return 2;
    }
    const std::string cmd = args.front();
    std::vector<std::string> rest(args.begin() + 1, args.end());
    if (cmd == "--help" || cmd == "-h" || cmd == "help") {
        usage(std::cout);
        return 0;
    }
    if (cmd == "--version") {
        std::cout << "aga " << aga::version_string << "\n";
        return 0;
    }
    if (cmd == "state") {
        std::vector<std::string> a = rest;
        for (const auto& k : kernels) {
            a.push_back("--kernels");
            a.push_back(k);
        }
        return aga_state_command(a, std::cout, std::cerr);
    }
    if (cmd == "kernels") return aga_kernels_command(rest, std::cout, std::cerr);
    if (cmd == "task") {
        if (!kernels.empty()) {
            std::cerr << "aga task: give --kernels after 'task' (as agad --kernels)\n";
            return 2;
        }
        return exec_task_worker(argv[0], rest);
    }
    std::shared_ptr<aga::ephemeris::Ephemeris> eph;
    if (!kernels.empty()) {
        eph = std::make_shared<aga::ephemeris::Ephemeris>();
        try {
            for (const auto& k : kernels) eph->load(k);
        } catch (const std::exception& e) {
            std::cerr << "aga: --kernels: " << e.what() << "\n";
            return 2;
        }
    }
    if (cmd == "run") return cmd_run(rest, eph.get());
    if (cmd == "validate") return cmd_validate(rest, eph.get());
    if (cmd == "schema") {
        if (rest.size() > 1) {
            usage(std::cerr);
            return 2;
        }
        if (rest.empty()) {
            std::cout << aga::api::job_schema_index().dump(2) << "\n";
            return 0;
        }
        const aga::api::json* s = aga::api::job_schema(rest[0]);
        if (!s) {
            std::cerr << "aga: schema: unknown job type '" << rest[0] << "' (aga types lists them)\n";
            return 2;
        }
        std::cout << s->dump(2) << "\n";
        return 0;
    }
    if (cmd == "types") {
        // One line a type, "name  description", the names padded to one column; the task types of
        // a fan-out are the daemon's, not a user's (docs/api.md).
        std::vector<const aga::api::JobType*> shown;
        std::size_t width = 0;
        for (const auto& n : aga::api::job_type_names()) {
            const aga::api::JobType* type = aga::api::find_job_type(n);
            if (type == nullptr || type->internal) continue;
            shown.push_back(type);
            width = std::max(width, type->name.size());
        }
        for (const auto* type : shown)
            std::cout << type->name << std::string(width - type->name.size() + 2, ' ') << type->description
                      << "\n";
        return 0;
    }
    std::cerr << "aga: unknown command '" << cmd << "'\n";
    usage(std::cerr);
    return 2;
}
