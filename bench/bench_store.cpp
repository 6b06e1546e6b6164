// The job store's own cost per job: one submit, one claim (with its lease), one lease renewal
// and one finish with a small result, on SQLite and on PostgreSQL. The PostgreSQL cases need a
// server: AGA_BENCH_PG_URI=postgresql://... (scripts/pg-local.sh start DIR prints one; note
// its cluster runs with fsync off). Figures: docs/scale.md.
#include <benchmark/benchmark.h>
#include <unistd.h>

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

}  // namespace

BENCHMARK_MAIN();
