#include "aga/api/job_index.hpp"

#include "aga/api/job.hpp"

namespace aga::api {

const std::vector<IndexedColumn>& indexed_result_columns() {
    static const std::vector<IndexedColumn> columns = {{"exit_reason", true},
                                                       {"velocity_bending_deg", false},
                                                       {"v_inf_out_mps", false},
                                                       {"max_g_load", false},
                                                       {"max_heat_flux_w_cm2", false},
                                                       {"speed_before_mps", false},
                                                       {"speed_after_ga_mps", false},
                                                       {"speed_after_aga_mps", false},
                                                       {"delta_speed_ga_mps", false},
                                                       {"delta_speed_aga_mps", false},
                                                       {"delta_inclination_ga_deg", false},
                                                       {"delta_inclination_aga_deg", false}};
    return columns;
}

namespace {

std::optional<double> number_at(const json& obj, const char* key) {
    if (!obj.is_object()) return std::nullopt;
    const auto it = obj.find(key);
    if (it == obj.end() || !it->is_number()) return std::nullopt;
    return it->get<double>();
}

// The body a job's spec names ("body": "Mars" or {"name": "Mars", ...}).
std::optional<std::string> body_name(const json& job) {
    if (!job.is_object() || !job.contains("spec") || !job["spec"].is_object()) return std::nullopt;
    const json& spec = job["spec"];
    if (!spec.contains("body")) return std::nullopt;
    const json& b = spec["body"];
    if (b.is_string()) return b.get<std::string>();
    if (b.is_object() && b.contains("name") && b["name"].is_string()) return b["name"].get<std::string>();
    return std::nullopt;
}

// The outcome of the AGA pass (or of the only pass), as the job layer wrote it (summary.outcome,
// a string or {"ga", "aga"}); older documents without it are read from their exit_reason.
std::optional<std::string> result_outcome(const json& doc) {
    if (!doc.is_object()) return std::nullopt;
    const json summary =
        doc.contains("summary") && doc["summary"].is_object() ? doc["summary"] : json::object();
    if (summary.contains("outcome")) {
        const json& o = summary["outcome"];
        if (o.is_string()) return o.get<std::string>();
        if (o.is_object() && o.contains("aga") && o["aga"].is_string()) return o["aga"].get<std::string>();
    }
    const json& flight = doc.contains("aga") && doc["aga"].is_object() ? doc["aga"] : summary;
    if (flight.contains("exit_reason") && flight["exit_reason"].is_string()) {
        const std::string e = flight["exit_reason"].get<std::string>();
        if (e != "exited_atmosphere") return e;
        const bool bound = flight.value("trapped_in_atmosphere", false) ||
                           (flight.contains("v_inf_out_mps") && flight["v_inf_out_mps"].is_null());
        return bound ? "captured" : "flyby";
    }
    return std::nullopt;
}

}  // namespace

ResultIndex flight_result_index(const json& job, const json& result) {
    ResultIndex index;
    index.body = body_name(job);
    index.outcome = result_outcome(result);
    if (!result.is_object()) return index;
    json& cols = index.columns;
    json summary;
    if (result.contains("summary") && result["summary"].is_object())
        summary = result["summary"];
    else if (result.contains("aga") || result.contains("ga"))
        summary = {{"ga", result.value("ga", json())}, {"aga", result.value("aga", json())}};
    index.summary = summary;
    // The flight columns describe the AGA pass: compare's "aga" half, or the summary itself.
    const json& flight = result.contains("aga") && result["aga"].is_object() ? result["aga"]
                         : summary.is_object() && summary.contains("aga") && summary["aga"].is_object()
                             ? summary["aga"]
                             : summary;
    if (flight.is_object()) {
        if (flight.contains("exit_reason") && flight["exit_reason"].is_string())
            cols["exit_reason"] = flight["exit_reason"];
        for (const char* k : {"velocity_bending_deg", "v_inf_out_mps", "max_g_load", "max_heat_flux_w_cm2"})
            if (auto v = number_at(flight, k)) cols[k] = *v;
    }
    if (summary.is_object() && summary.contains("heliocentric") && summary["heliocentric"].is_object()) {
        const json& h = summary["heliocentric"];
        const auto speed = [&](const char* state) -> std::optional<double> {
            return h.contains(state) ? number_at(h[state], "speed_mps") : std::nullopt;
        };
        if (auto v = speed("before")) cols["speed_before_mps"] = *v;
        if (auto v = speed("after_ga")) cols["speed_after_ga_mps"] = *v;
        if (auto v = speed("after_aga")) cols["speed_after_aga_mps"] = *v;
        for (const char* k : {"delta_speed_ga_mps", "delta_speed_aga_mps", "delta_inclination_ga_deg",
                              "delta_inclination_aga_deg"})
            if (auto v = number_at(h, k)) cols[k] = *v;
    }
    return index;
}

ResultIndex index_result(const json& job, const json& result) {
    const JobType* type = job.is_object() && job.contains("type") && job["type"].is_string()
                              ? find_job_type(job["type"].get<std::string>())
                              : nullptr;
    if (type && type->index_result) return type->index_result(job, result);
    return flight_result_index(job, result);
}

void resolve_job_references(json& job, const FetchJob& fetch) {
    if (!job.is_object() || !job.contains("spec") || !job["spec"].is_object()) return;
    if (!job.contains("type") || !job["type"].is_string()) return;
    const JobType* type = find_job_type(job["type"].get<std::string>());
    if (type && type->resolve_references) type->resolve_references(job["spec"], fetch);
}

// A drag-tracking reference may name a finished `optimize` job: {"reference": {"job": ID}}. It is
// replaced by that job's chosen control and initial state before validation, so the stored job is
// self-contained and re-runs identically whatever happens to the other job.
void resolve_control_reference(json& spec, const FetchJob& fetch) {
    if (!spec.is_object() || !spec.contains("control") || !spec["control"].is_object()) return;
    json& control = spec["control"];
    if (!control.contains("reference") || !control["reference"].is_object() ||
        !control["reference"].contains("job"))
        return;
    const std::string field = "spec.control.reference.job";
    const json& id = control["reference"]["job"];
    if (!id.is_string() || control["reference"].size() != 1)
        throw ValidationError(
            field,
            "'" + field + "' must be the id (a string) of a finished optimize job, alone in 'reference'");
    const std::string job_id = id.get<std::string>();
    const auto ref = fetch(job_id);
    if (!ref) throw ValidationError(field, "'" + field + "': no job " + job_id);
    if (ref->type != "optimize")
        throw ValidationError(
            field, "'" + field + "': job " + job_id + " is a " + ref->type + " job, not an optimize job");
    if (ref->status != "succeeded" || !ref->result)
        throw ValidationError(
            field, "'" + field + "': optimize job " + job_id + " is " + ref->status + ", not succeeded");
    const json& result = *ref->result;
    if (!result.contains("control") || !result["control"].is_object())
        throw ValidationError(field, "'" + field + "': the optimize result has no control");
    json reference = result["control"];
    if (result.contains("simulate_spec") && result["simulate_spec"].contains("initial_state")) {
        json state = json::object();
        for (const char* k : {"altitude_m", "latitude_deg", "longitude_deg", "velocity_mps",
                              "flight_path_angle_deg", "heading_deg"})
            if (result["simulate_spec"]["initial_state"].contains(k))
                state[k] = result["simulate_spec"]["initial_state"][k];
        if (!state.empty()) reference["initial_state"] = state;
    }
    control["reference"] = reference;
}

const json* result_table(const json& result) {
    if (!result.is_object() || !result.contains("table") || !result["table"].is_object()) return nullptr;
    return &result["table"];
}

namespace {
std::optional<std::string> trajectory_key(const json& result, const char* key) {
    if (!result.is_object() || !result.contains("trajectory") || !result["trajectory"].is_object())
        return std::nullopt;
    const json& t = result["trajectory"];
    if (t.contains(key) && t[key].is_string()) return t[key].get<std::string>();
    return std::nullopt;
}
}  // namespace

std::optional<std::string> trajectory_frame(const json& result) { return trajectory_key(result, "frame"); }
std::optional<std::string> trajectory_epoch(const json& result) { return trajectory_key(result, "epoch"); }

}  // namespace aga::api
