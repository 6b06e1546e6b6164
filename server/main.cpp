// agad: the AGA job daemon (see docs/service.md).
#include <pthread.h>
#include <signal.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <thread>

#include "aga/ephemeris/ephemeris.hpp"
#include "aga/server/config.hpp"
#include "aga/server/log.hpp"
#include "aga/server/service.hpp"
#include "aga/version.hpp"

int main(int argc, char** argv) {
    using namespace aga::server;
    std::optional<ServerConfig> config;
    try {
        config = parse_args(std::vector<std::string>(argv + 1, argv + argc));
    } catch (const std::exception& e) {
        std::cerr << "agad: " << e.what() << "\n";
        return 2;
    }
    if (!config) return 0;

    // --kernels: loaded once, before serving; every job's context and validation get it, and a
    // bad kernel stops the start-up with its reason rather than a silent
    // fallback to the built-in ephemeris.
    if (config->kernels_path) {
        try {
            auto eph = std::make_shared<aga::ephemeris::Ephemeris>();
            eph->load(*config->kernels_path);
            config->ephemeris = std::move(eph);
        } catch (const std::exception& e) {
            std::cerr << "agad: --kernels " << *config->kernels_path << ": " << e.what() << "\n";
            return 2;
        }
    }

    // Block the shutdown signals in every thread (they inherit the mask) and take them
    // synchronously on one thread, so no handler runs in an async-signal context.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    // SIGHUP (a closed terminal, or a log rotator's "reopen") would kill the daemon and charge the
    // running job an attempt. agad logs to stdout and has nothing to reopen, so it is
    // taken by the waiter and ignored.
    sigaddset(&signals, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    // Writes to a closed socket or pipe report EPIPE instead of killing the process.
    std::signal(SIGPIPE, SIG_IGN);

    try {
        Service service(*config);
        const int port = service.bind();
        log_event("listening", {{"address", config->host + ":" + std::to_string(port)},
                                {"host", config->host},
                                {"port", port},
                                {"version", aga::version_string},
                                {"db", aga::server::redacted_db(config->db_path)},
                                {"host_id", config->host_id},
                                {"kernels", config->kernels_path ? nlohmann::json(*config->kernels_path)
                                                                 : nlohmann::json()},
                                {"auth", config->token.has_value()}});
        std::thread waiter([&] {
            int sig = 0;
            for (;;) {
                sigwait(&signals, &sig);
                if (sig != SIGHUP) break;
                log_event("signal.ignored", {{"signal", "SIGHUP"}});
            }
            log_event("shutdown.signal", {{"signal", sig == SIGTERM  ? "SIGTERM"
                                                     : sig == SIGINT ? "SIGINT"
                                                                     : "other"}});
            service.stop();
        });
        const bool clean = service.run();
        if (!clean) {
            // A runner ignored cancellation; its job is back in the queue, its thread is
            // detached, and destructors must not wait for it.
            log_event("stopped", {{"clean", false}});
            std::fflush(nullptr);
            std::_Exit(0);
        }
        // run() can also return without a signal (listen failure): wake the waiter then.
        pthread_kill(waiter.native_handle(), SIGTERM);
        waiter.join();
        log_event("stopped", {{"clean", true}});
        return 0;
    } catch (const std::exception& e) {
        log_event("fatal", {{"message", e.what()}});
        return 1;
    }
}
