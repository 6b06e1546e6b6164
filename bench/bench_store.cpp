// The job store's own cost per job: one submit, one claim (with its lease), one lease renewal
// and one finish with a small result, on SQLite and on PostgreSQL. The PostgreSQL cases need a
// server: AGA_BENCH_PG_URI=postgresql://... (scripts/pg-local.sh start DIR prints one; note
// its cluster runs with fsync off). Figures: docs/scale.md.
//
// The cost per task of a fanned-out job (a sweep's case, a Monte Carlo chunk; docs/scale.md,
// "Fan-out"): the worker's claim_work (which older: a job or a task; then the claim with its
// lease), one task lease renewal and finish_task with a small result; the submission of the job
// with its tasks is shared by 200 tasks and counted in. Counters claim_ms, renew_ms, finish_ms,
// submit_ms split the wall time per task by call.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "aga/server/pg_store.hpp"
#include "aga/server/sqlite_store.hpp"

using namespace aga::server;

namespace {

void cycle(benchmark::State& state, Store& s) {
    const json job = {{"type", "sleep"}, {"spec", {{"seconds", 0}}}};
    const json result = {{"summary", {{"exit_reason", "exited_atmosphere"}, {"velocity_bending_deg", 12.5}}}};
    for (auto _ : state) {
        const auto out = s.submit(job, std::nullopt, "h", 1u << 30);
        const auto rec = s.claim_next();
        s.renew({{rec->id, rec->attempts}});
        if (!s.finish_succeeded(rec->id, rec->attempts, result, std::nullopt)) state.SkipWithError("fenced");
        benchmark::DoNotOptimize(out);
    }
    state.SetItemsProcessed(state.iterations());
}

void BM_StoreJobCycle_Sqlite(benchmark::State& state) {
    const auto dir =
        std::filesystem::temp_directory_path() / ("aga_bench_store_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    {
        SqliteStore s((dir / "a.db").string());
        cycle(state, s);
    }
    std::filesystem::remove_all(dir);
}
BENCHMARK(BM_StoreJobCycle_Sqlite)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreJobCycle_Postgresql(benchmark::State& state) {
    const char* uri = std::getenv("AGA_BENCH_PG_URI");
    if (!uri) {
        state.SkipWithError("set AGA_BENCH_PG_URI to a PostgreSQL URI");
        return;
    }
    PgStore s(uri, {.host_id = "bench"});
    cycle(state, s);
}
BENCHMARK(BM_StoreJobCycle_Postgresql)->Unit(benchmark::kMillisecond)->UseRealTime();

using clock_type = std::chrono::steady_clock;
double ms_since(clock_type::time_point t0) {
    return std::chrono::duration<double, std::milli>(clock_type::now() - t0).count();
}

void task_cycle(benchmark::State& state, Store& s) {
    constexpr std::size_t per_job = 200;
    const json result = {{"summary", {{"exit_reason", "exited_atmosphere"}, {"velocity_bending_deg", 12.5}}}};
    const std::string result_text = result.dump();
    double submit = 0, claim = 0, renew = 0, finish = 0;
    std::size_t left = 0;
    for (auto _ : state) {
        if (left == 0) {  // a new job of 200 tasks (its cost shared by them)
            SubmitRequest r;
            r.job = {{"type", "sweep"}, {"spec", json::object()}};
            r.request_hash = "h";
            for (std::size_t k = 0; k < per_job; ++k)
                r.tasks.push_back({{"type", "sleep"}, {"spec", {{"seconds", 0}}}});
            const auto t0 = clock_type::now();
            s.submit_many({r}, 1u << 30);
            submit += ms_since(t0);
            left = per_job;
        }
        auto t0 = clock_type::now();
        const auto work = s.claim_work();
        claim += ms_since(t0);
        if (!work || !std::holds_alternative<TaskRecord>(*work)) {
            state.SkipWithError("no task to claim");
            return;
        }
        const TaskRecord& t = std::get<TaskRecord>(*work);
        t0 = clock_type::now();
        s.renew_tasks({{t.job_id, t.index, t.attempt}});
        renew += ms_since(t0);
        t0 = clock_type::now();
        if (s.finish_task(t.job_id, t.index, t.attempt, true, result_text) == TaskFinish::stale)
            state.SkipWithError("fenced");
        finish += ms_since(t0);
        --left;
    }
    const double n = static_cast<double>(state.iterations());
    state.counters["submit_ms"] = submit / n;
    state.counters["claim_ms"] = claim / n;
    state.counters["renew_ms"] = renew / n;
    state.counters["finish_ms"] = finish / n;
    state.SetItemsProcessed(state.iterations());
}

void BM_StoreTaskCycle_Sqlite(benchmark::State& state) {
    const auto dir =
        std::filesystem::temp_directory_path() / ("aga_bench_tasks_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    {
        SqliteStore s((dir / "a.db").string());
        task_cycle(state, s);
    }
    std::filesystem::remove_all(dir);
}
BENCHMARK(BM_StoreTaskCycle_Sqlite)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StoreTaskCycle_Postgresql(benchmark::State& state) {
    const char* uri = std::getenv("AGA_BENCH_PG_URI");
    if (!uri) {
        state.SkipWithError("set AGA_BENCH_PG_URI to a PostgreSQL URI");
        return;
    }
    PgStore s(uri, {.host_id = "bench"});
    task_cycle(state, s);
}
BENCHMARK(BM_StoreTaskCycle_Postgresql)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
