// `sleep`: a diagnostic job type. It does nothing but wait, which is what the service tests
// need to exercise queueing, progress, cancellation, shutdown and crash recovery without
// depending on the physics: {"seconds": s in [0, 600], "fail": optional bool, "stuck": optional bool (ignores
// cancellation), "fail_with": optional "run_error" | "computation_error" | "runtime_error" |
// "logic_error" | "out_of_range" (throws that type at the end, for the tests of the error policy)}.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "aga/api/errors.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/computation_error.hpp"

namespace aga::api {

namespace {
// The settings are the normalised document itself: four keys, no model behind them.
struct SleepSpec {
    json normalised;
};
}  // namespace

JobType make_sleep_job() {
    JobDef<SleepSpec> t;
    t.passes = [](const SleepSpec&) { return 0.0; };
    t.name = "sleep";
    t.description = "diagnostic: waits `seconds`, reporting progress; fails at the end if `fail`";
    t.read = [](const json& spec, const ValidationContext& vc) {
        // Read with a Reader, so that its JSON Schema is generated like every other type's.
        const Reader r(spec, "spec", vc);
        r.allow_only({"seconds", "fail", "stuck",
                      "fail_with"});  // first: a misspelt "secs" is named, not "missing seconds"
        json out = json::object();
        out["seconds"] = r.number("seconds", Range::closed(0.0, 600.0));
        out["fail"] = r.boolean("fail", false);
        // "stuck": a runner that never looks at its cancellation flag (a computation caught in
        // a loop), for the shutdown tests; not shown in the normalised spec unless set.
        if (r.boolean("stuck", false)) out["stuck"] = true;
        // "fail_with": the exception types of the error policy (aga/api/errors.hpp), thrown where
        // a runner's would be; like "stuck", only in the normalised spec when given.
        if (r.has("fail_with"))
            out["fail_with"] =
                r.choice("fail_with", "run_error",
                         {"run_error", "computation_error", "runtime_error", "logic_error", "out_of_range"});
        return SleepSpec{std::move(out)};
    };
    t.normalised = [](const SleepSpec& s) { return s.normalised; };
    t.run = [](const SleepSpec& s, const JobContext& ctx) -> JobOutput {
        const json& spec = s.normalised;
        using clock = std::chrono::steady_clock;
        const double seconds = spec.at("seconds").get<double>();
        const auto start = clock::now();
        const auto total = std::chrono::duration<double>(seconds);
        // Small slices so that cancellation is seen within ~10 ms.
        const auto slice = std::chrono::milliseconds(10);
        TrajectoryTable table;
        table.columns = {"t_s", "fraction"};
        const bool stuck = spec.value("stuck", false);
        for (;;) {
            if (!stuck) ctx.check_cancel();
            const std::chrono::duration<double> elapsed = clock::now() - start;
            const double fraction = seconds > 0.0 ? std::min(1.0, elapsed / total) : 1.0;
            ctx.report(fraction);
            if (fraction >= 1.0) break;
            std::this_thread::sleep_for(slice);
        }
        if (spec.value("fail", false)) throw RunError("sleep job asked to fail");
        const std::string fail_with = spec.value("fail_with", "");
        if (fail_with == "run_error") throw RunError("sleep job asked to fail with a RunError");
        if (fail_with == "computation_error") throw aga::ComputationError("sleep job asked to fail in core");
        // The text of a bug must never reach a user: the tests look for it in what they are shown.
        if (fail_with == "runtime_error") throw std::runtime_error("secret detail of a runtime_error");
        if (fail_with == "logic_error") throw std::logic_error("secret detail of a logic_error");
        if (fail_with == "out_of_range") throw std::out_of_range("secret detail of an out_of_range");
        // A short, deterministic table so trajectory routes have something to serve.
        const int points = 11;
        for (int i = 0; i < points; ++i) {
            const double f = static_cast<double>(i) / (points - 1);
            table.rows.push_back({f * seconds, f});
        }
        JobOutput out;
        out.result = {{"summary", {{"slept_s", seconds}}}, {"spec", spec}};
        out.trajectory = std::move(table);
        return out;
    };
    return erase_job(std::move(t));
}

}  // namespace aga::api
