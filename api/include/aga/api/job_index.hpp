#pragma once
// What the daemon's store learns from a job's documents, without knowing their shape:
// the indexed columns of a succeeded job's result (GET /v1/results filters and lists them), and
// the references a submitted spec makes to other jobs, resolved before validation. Each JobType
// answers through its hooks (aga/api/job.hpp, JobType::index_result and
// JobType::resolve_references); the functions here find the type and call them.

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace aga::api {

using json = nlohmann::json;

// One indexed column of the results table: its name and whether it holds text (else a number).
struct IndexedColumn {
    std::string name;
    bool text = false;
};

// The indexed columns, in the order the store's schema (version 2) created them. Adding one is a
// new store migration as well as a new entry here.
const std::vector<IndexedColumn>& indexed_result_columns();

// What the results table holds for one succeeded job besides its document.
struct ResultIndex {
    json summary;                        // results.summary (null: none)
    std::optional<std::string> body;     // results.body: the body the spec names
    std::optional<std::string> outcome;  // results.outcome: what became of the (AGA) pass
    // indexed_result_columns() name -> string or number; a column absent here is stored as NULL.
    json columns = json::object();
};

// The index of a result document from the job {"type", "name", "spec"} that produced it: the
// job type's index_result hook, or the shared reading (flight_result_index) for a type without
// one or no longer registered (an old store's rows).
ResultIndex index_result(const json& job, const json& result);

// The shared reading of a result document every job type of this repository writes:
// summary (or compare's {"ga", "aga"}), the flight columns of the AGA pass, the heliocentric
// speeds and deltas of summary.heliocentric, summary.outcome (or an older document's
// exit_reason), and the body of spec.body.
ResultIndex flight_result_index(const json& job, const json& result);

// Another job, as a spec's reference to it sees it: its type and status, and its result document
// when it succeeded.
struct ReferencedJob {
    std::string type;
    std::string status;
    std::optional<json> result;
};
// Fetches a job by id from the store; nullopt when there is none.
using FetchJob = std::function<std::optional<ReferencedJob>(const std::string& id)>;

// Replaces references to other jobs in a posted job {"type", "spec"} (before validation) through
// its type's resolve_references hook; a job of an unknown type, or without a spec object, is left
// alone (validation names the problem). Throws ValidationError naming the reference's field.
void resolve_job_references(json& job, const FetchJob& fetch);

// The hook of the types that fly a control (simulate, compare, montecarlo, optimize, patch,
// corridor): a drag-tracking reference given as {"job": ID} of a succeeded optimize job becomes
// that job's chosen control and initial state, so the stored job is self-contained.
void resolve_control_reference(json& spec, const FetchJob& fetch);

// Conventions of result documents the daemon serves from: result.table ({"columns", "rows"}, a
// job that tabulates), and the frame and epoch of result.trajectory (the AGA-Frame and AGA-Epoch
// headers of the trajectory route). Null / nullopt when the document has none.
const json* result_table(const json& result);
std::optional<std::string> trajectory_frame(const json& result);
std::optional<std::string> trajectory_epoch(const json& result);

}  // namespace aga::api
