#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>

#include "aga/api/job.hpp"
#include "aga/server/log.hpp"
#include "aga/server/trajectory_codec.hpp"
#include "service_impl.hpp"

namespace aga::server {

namespace {

json job_document(const JobRecord& r) {
    json d = {{"id", r.id},
              {"type", r.type},
              {"name", r.name ? json(*r.name) : json(nullptr)},
              {"status", r.status},
              {"progress", r.progress},
              {"created_at", iso8601_ms(r.created_at_ms)},
              {"started_at", optional_time(r.started_at_ms)},
              {"finished_at", optional_time(r.finished_at_ms)},
              {"attempts", r.attempts}};
    d["error"] = r.error_code ? json{{"code", *r.error_code}, {"message", r.error_message.value_or("")}}
                              : json(nullptr);
    // Who runs it (docs/api.md, "Executors"): agad's workers, or a Slurm job array whose id is
    // null until sbatch has answered.
    if (r.executor == "slurm") {
        // A hand-over in progress is marked "submitting:HOST" (slurm_executor.cpp): no id yet.
        const bool submitted = r.executor_ref && r.executor_ref->rfind("submitting:", 0) != 0;
        d["executor"] = {{"kind", "slurm"},
                         {"slurm_job_id", submitted ? json(*r.executor_ref) : json(nullptr)}};
    } else
        d["executor"] = {{"kind", "local"}};
    return d;
}

std::string hex_hash(const std::string& text) {
    // FNV-1a, 64 bit: only tells an idempotent retry from a different request under a reused key.
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : text) {
        h ^= c;
        h *= 1099511628211ull;
    }
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

}  // namespace

JobRecord Service::Impl::require_job(const std::string& id) {
    auto rec = store.get(id);
    if (!rec) throw HttpError{404, "not_found", "no job with id '" + id + "'", std::nullopt, std::nullopt};
    return *rec;
}

// The result and the trajectory exist only for a job that succeeded.
void Service::Impl::require_succeeded(const JobRecord& rec) {
    if (rec.status == Status::succeeded) return;
    if (rec.status == Status::failed)
        throw HttpError{409, "job_failed", "job " + rec.id + " failed: " + rec.error_message.value_or(""),
                        std::nullopt, std::nullopt};
    if (rec.status == Status::cancelled)
        throw HttpError{409, "job_cancelled", "job " + rec.id + " was cancelled", std::nullopt, std::nullopt};
    throw HttpError{409, "not_finished",
                    "job " + rec.id + " is " + to_string(rec.status) + "; poll GET /v1/jobs/" + rec.id,
                    std::nullopt, std::nullopt};
}

// A job's status with `progress_detail` (docs/api.md): what a running job reported on this
// host (generation, evaluations, ...) with elapsed_s and eta_s; for a job of cases (sweep,
// corridor) its cases counted in the store, so any host answers; null otherwise.
json Service::Impl::status_document(const JobRecord& r) {
    json d = job_document(r);
    d["progress_detail"] = nullptr;
    if (r.status != Status::running) return d;
    json detail = workers.progress_detail(r.id);
    const aga::api::JobType* type = aga::api::find_job_type(r.type);
    if (detail.is_null() && type && type->tasks) {
        const auto tasks = store.tasks(r.id, false);
        std::size_t done = 0, failed = 0;
        for (const auto& t : tasks) {
            done += is_finished(t.status);
            failed += t.status == Status::failed;
        }
        detail = {{"cases_done", done}, {"cases_failed", failed}, {"cases", tasks.size()}};
        if (r.started_at_ms) {
            const long long now = std::chrono::duration_cast<std::chrono::milliseconds>(
                                      std::chrono::system_clock::now().time_since_epoch())
                                      .count();
            const double elapsed = std::max(0.0, static_cast<double>(now - *r.started_at_ms) / 1000.0);
            const double f =
                tasks.empty() ? 0.0 : static_cast<double>(done) / static_cast<double>(tasks.size());
            detail["elapsed_s"] = elapsed;
            detail["eta_s"] = f >= 0.01 ? json(elapsed * (1.0 - f) / f) : json(nullptr);
        }
    }
    d["progress_detail"] = std::move(detail);
    return d;
}

void Service::Impl::add_job_routes() {
    const std::string id = "([0-9a-f]{32})";
    route("POST", "/v1/jobs", "/v1/jobs", [this](auto& req, auto& res, auto&) { submit(req, res); });
    route("GET", "/v1/jobs", "/v1/jobs", [this](auto& req, auto& res, auto&) {
        JobFilter f;
        f.status = param(req, "status");
        if (f.status && !parse_status(*f.status))
            throw HttpError{400, "invalid_parameter",
                            "'status' must be one of queued, running, succeeded, failed, cancelled", "status",
                            std::nullopt};
        f.type = param(req, "type");
        f.limit = limit_param(req, 1000);
        json jobs = json::array();
        for (const auto& r : store.list(f)) jobs.push_back(status_document(r));
        send_json(res, 200, {{"jobs", jobs}});
    });
    route("GET", "/v1/jobs/" + id, "/v1/jobs/{id}",
          [this](auto&, auto& res, auto& m) { send_json(res, 200, status_document(require_job(m[1]))); });
    route("DELETE", "/v1/jobs/" + id, "/v1/jobs/{id}",
          [this](auto& req, auto& res, auto& m) { remove(req, res, m[1]); });
    route("GET", "/v1/jobs/" + id + "/result", "/v1/jobs/{id}/result", [this](auto&, auto& res, auto& m) {
        const JobRecord rec = require_job(m[1]);
        require_succeeded(rec);
        auto doc = store.result_document(rec.id);
        if (!doc)
            throw HttpError{404, "not_found", "job " + rec.id + " has no result", std::nullopt, std::nullopt};
        res.status = 200;
        // The stored text is served as it is: no parse and re-dump of large documents.
        res.set_content(std::move(*doc), "application/json");
    });
    route("GET", "/v1/jobs/" + id + "/trajectory", "/v1/jobs/{id}/trajectory",
          [this](auto& req, auto& res, auto& m) { trajectory(req, res, m[1]); });
    route("GET", "/v1/jobs/" + id + "/runs", "/v1/jobs/{id}/runs", [this](auto&, auto& res, auto& m) {
        const JobRecord rec = require_job(m[1]);
        send_json(res, 200, {{"id", rec.id}, {"runs", store.runs(rec.id)}});
    });
    // An id of the wrong shape is an unknown id, not an unknown route.
    for (const char* suffix : {"", "/result", "/trajectory", "/runs"}) {
        const std::string p = std::string("/v1/jobs/[^/]+") + suffix;
        for (const char* method : {"GET", "DELETE"}) {
            if (std::string(method) == "DELETE" && *suffix) continue;
            route(method, p, std::string("/v1/jobs/{id}") + suffix, [](auto&, auto&, auto&) {
                throw HttpError{404, "not_found", "no job with that id (ids are 32 hex digits)", std::nullopt,
                                std::nullopt};
            });
        }
    }
}

// References to other jobs in a posted job (a drag-tracking reference by optimize job id)
// are resolved by its job type (aga/api/job_index.hpp) from the jobs in this store.
void Service::Impl::resolve_references(json& body) {
    aga::api::resolve_job_references(body,
                                     [this](const std::string& id) -> std::optional<aga::api::ReferencedJob> {
                                         const auto rec = store.get(id);
                                         if (!rec) return std::nullopt;
                                         aga::api::ReferencedJob ref{rec->type, to_string(rec->status), {}};
                                         if (rec->status == Status::succeeded)
                                             if (const auto doc = store.result_document(id))
                                                 ref.result = json::parse(*doc);
                                         return ref;
                                     });
}

// What a POST stores. A spec reader builds no model (aga/models.hpp: the settings describe the
// atmosphere and the aerodynamics, the run builds them), so nothing heavy runs in the HTTP thread
// (a large waverider mesh takes tens of seconds to build; docs/reliability.md). What only a built
// model gives (a waverider's maximum-L/D angle, a predictor-corrector target's reach) is left out
// of the normalised spec and found when the job runs (a problem found only then fails the job as
// invalid_spec). A type that fans out gets its tasks from the same reading
// (tests/api/test_model_builds.cpp).
SubmitRequest Service::Impl::submit_request(const json& body, const std::optional<std::string>& key) {
    SubmitRequest r;
    r.idempotency_key = key;
    aga::api::ValidationContext ctx;
    ctx.files = config.files;
    ctx.limits = config.limits;
    ctx.ephemeris = config.ephemeris.get();
    aga::api::ParsedJob parsed = aga::api::parse_job(body, ctx);
    r.job = std::move(parsed.job);
    // Compared after validation (key order and defaults do not matter); the deferred validation
    // gives the same document whatever this host has cached, so a retry is recognised.
    r.request_hash = hex_hash(r.job.dump());
    if (parsed.type->tasks) r.tasks = parsed.type->tasks(parsed.spec, ctx);
    // --executor slurm: a job that fans out is run by a Slurm job array, plain jobs here.
    if (!r.tasks.empty() && slurm) r.executor = "slurm";
    r.warnings = aga::api::warnings_json(parsed.spec.warnings());
    return r;
}

void Service::Impl::submit(const httplib::Request& req, httplib::Response& res) {
    json body;
    if (json_nesting_depth(req.body, config.max_json_depth) > config.max_json_depth)
        throw HttpError{400, "malformed_json",
                        "the body nests arrays and objects deeper than " +
                            std::to_string(config.max_json_depth) + " levels",
                        std::nullopt, std::nullopt};
    try {
        body = json::parse(req.body);
    } catch (const json::exception& e) {
        // parse_error for bad syntax, out_of_range for a number like 1e999 that overflows.
        throw HttpError{400, "malformed_json", std::string("the body is not valid JSON: ") + e.what(),
                        std::nullopt, std::nullopt};
    }
    if (auto p = find_non_finite(body))
        throw HttpError{400, "invalid_job", "numbers must be finite", *p, std::nullopt};
    resolve_references(body);

    std::optional<std::string> key;
    if (req.has_header("Idempotency-Key")) {
        key = req.get_header_value("Idempotency-Key");
        if (key->empty() || key->size() > 200)
            throw HttpError{400, "invalid_header", "Idempotency-Key must have 1 to 200 characters",
                            "Idempotency-Key", std::nullopt};
    }
    const SubmitRequest request = submit_request(body, key);  // ValidationError -> 400 with field
    const json& job = request.job;
    const SubmitOutcome out = store.submit_many({request}, config.max_queue).front();
    switch (out.kind) {
        case SubmitOutcome::Kind::queue_full:
            throw HttpError{503, "queue_full",
                            "the queue holds " + std::to_string(config.max_queue) + " jobs; retry later",
                            std::nullopt, config.retry_after_s};
        case SubmitOutcome::Kind::key_conflict:
            throw HttpError{409, "idempotency_key_reused",
                            "this Idempotency-Key was used for a different job (" + out.id + ")",
                            "Idempotency-Key", std::nullopt};
        case SubmitOutcome::Kind::existing: {
            const JobRecord rec = require_job(out.id);
            res.set_header("Idempotent-Replayed", "true");
            res.set_header("Location", "/v1/jobs/" + out.id);
            send_json(res, 202, {{"id", out.id}, {"status", rec.status}, {"warnings", request.warnings}});
            return;
        }
        case SubmitOutcome::Kind::created:
            break;
    }
    log_event("job.queued", {{"id", out.id}, {"type", job["type"]}});
    if (request.executor) {
        slurm->notify();
        res.set_header("Location", "/v1/jobs/" + out.id);
        send_json(res, 202, {{"id", out.id}, {"status", Status::queued}, {"warnings", request.warnings}});
        return;
    }
    workers.notify();
    // A job with tasks (a sweep) has work for every worker at once.
    for (std::size_t i = 1; i < std::min<std::size_t>(request.tasks.size(), workers.size()); ++i)
        workers.notify();
    res.set_header("Location", "/v1/jobs/" + out.id);
    send_json(res, 202, {{"id", out.id}, {"status", Status::queued}, {"warnings", request.warnings}});
}

// POST /v1/jobs:batch: [{"job": {...}, "idempotency_key": "..."}, ...], all accepted or none.
void Service::Impl::submit_batch(const httplib::Request& req, httplib::Response& res) {
    json body;
    try {
        body = json::parse(req.body);
    } catch (const json::exception& e) {
        throw HttpError{400, "malformed_json", std::string("the body is not valid JSON: ") + e.what(),
                        std::nullopt, std::nullopt};
    }
    if (!body.is_array() || body.empty())
        throw HttpError{
            400, "invalid_batch",
            "the body must be a non-empty array of {\"job\": {...}, \"idempotency_key\": \"...\"}",
            std::nullopt, std::nullopt};
    if (body.size() > std::max<std::size_t>(1, config.max_queue))
        throw HttpError{400, "invalid_batch",
                        "a batch holds at most " + std::to_string(config.max_queue) + " jobs (--max-queue)",
                        std::nullopt, std::nullopt};
    if (auto p = find_non_finite(body))
        throw HttpError{400, "invalid_job", "numbers must be finite", *p, std::nullopt};
    std::vector<SubmitRequest> requests;
    std::set<std::string> keys;
    for (std::size_t i = 0; i < body.size(); ++i) {
        const std::string at = "[" + std::to_string(i) + "]";
        json& item = body[i];
        if (!item.is_object() || !item.contains("job"))
            throw HttpError{400, "invalid_batch",
                            at + " must be an object with 'job' (and 'idempotency_key')", at, std::nullopt};
        for (auto it = item.begin(); it != item.end(); ++it)
            if (it.key() != "job" && it.key() != "idempotency_key")
                throw HttpError{400, "invalid_batch", "unknown key '" + it.key() + "' in " + at,
                                at + "." + it.key(), std::nullopt};
        std::optional<std::string> key;
        if (item.contains("idempotency_key")) {
            const json& k = item["idempotency_key"];
            if (!k.is_string() || k.get<std::string>().empty() || k.get<std::string>().size() > 200)
                throw HttpError{400, "invalid_batch", "an idempotency_key has 1 to 200 characters",
                                at + ".idempotency_key", std::nullopt};
            key = k.get<std::string>();
            if (!keys.insert(*key).second)
                throw HttpError{400, "invalid_batch",
                                "idempotency_key '" + *key + "' is used twice in the batch",
                                at + ".idempotency_key", std::nullopt};
        }
        try {
            resolve_references(item["job"]);
            requests.push_back(submit_request(item["job"], key));
        } catch (const HttpError& e) {
            HttpError named = e;
            named.field = at + ".job" + (e.field ? "." + *e.field : "");
            named.message = at + ": " + e.message;
            throw named;
        } catch (const aga::api::ValidationError& e) {
            throw HttpError{400, "invalid_job", at + ": " + e.what(),
                            at + ".job" + (e.field().empty() ? "" : "." + e.field()), std::nullopt};
        }
    }
    const auto outcomes = store.submit_many(requests, config.max_queue);
    json jobs = json::array();
    for (std::size_t i = 0; i < outcomes.size(); ++i) {
        const auto& out = outcomes[i];
        const std::string at = "[" + std::to_string(i) + "]";
        switch (out.kind) {
            case SubmitOutcome::Kind::queue_full:
                throw HttpError{503, "queue_full",
                                "the batch does not fit in the queue (" + std::to_string(config.max_queue) +
                                    " jobs); nothing was accepted",
                                std::nullopt, config.retry_after_s};
            case SubmitOutcome::Kind::key_conflict:
                throw HttpError{409, "idempotency_key_reused",
                                at + ": this idempotency_key was used for a different job (" + out.id +
                                    "); nothing was accepted",
                                at + ".idempotency_key", std::nullopt};
            case SubmitOutcome::Kind::existing:
                jobs.push_back({{"id", out.id},
                                {"status", require_job(out.id).status},
                                {"replayed", true},
                                {"warnings", requests[i].warnings}});
                break;
            case SubmitOutcome::Kind::created:
                log_event("job.queued", {{"id", out.id}, {"type", requests[i].job["type"]}, {"batch", true}});
                jobs.push_back({{"id", out.id},
                                {"status", Status::queued},
                                {"replayed", false},
                                {"warnings", requests[i].warnings}});
                break;
        }
    }
    for (unsigned i = 0; i < workers.size(); ++i) workers.notify();
    if (slurm) slurm->notify();
    send_json(res, 202, {{"jobs", jobs}});
}

void Service::Impl::add_study_routes() {
    const std::string id = "([0-9a-f]{32})";
    route("POST", "/v1/jobs:batch", "/v1/jobs:batch",
          [this](auto& req, auto& res, auto&) { submit_batch(req, res); });
    // The job's result.table, which a job type that tabulates puts there ({"columns", "rows"}).
    route("GET", "/v1/jobs/" + id + "/table", "/v1/jobs/{id}/table", [this](auto& req, auto& res, auto& m) {
        const std::string format = param(req, "format").value_or("json");
        if (format != "json" && format != "csv")
            throw HttpError{400, "invalid_parameter", "'format' must be csv or json", "format", std::nullopt};
        const JobRecord rec = require_job(m[1]);
        require_succeeded(rec);
        const auto doc = store.result_document(rec.id);
        const json result = doc ? json::parse(*doc, nullptr, false) : json();
        const json* table = aga::api::result_table(result);
        if (!table)
            throw HttpError{404, "no_table", "job " + rec.id + " (" + rec.type + ") has no result table",
                            std::nullopt, std::nullopt};
        if (format == "csv") {
            res.status = 200;
            res.set_content(aga::api::table_to_csv(*table), "text/csv");
        } else {
            send_json(res, 200, *table);
        }
    });
    route("GET", "/v1/jobs/" + id + "/cases", "/v1/jobs/{id}/cases", [this](auto&, auto& res, auto& m) {
        const JobRecord rec = require_job(m[1]);
        json cases = json::array();
        for (const auto& t : store.tasks(rec.id, false))
            cases.push_back({{"index", t.index},
                             {"status", t.status},
                             {"attempt", t.attempt},
                             {"started_at", optional_time(t.started_at_ms)},
                             {"finished_at", optional_time(t.finished_at_ms)},
                             {"error", t.error ? json(*t.error) : json(nullptr)}});
        send_json(res, 200, {{"id", rec.id}, {"cases", cases}});
    });
    route("GET", "/v1/jobs/" + id + "/cases/([0-9]{1,9})/result", "/v1/jobs/{id}/cases/{k}/result",
          [this](auto&, auto& res, auto& m) {
              const JobRecord rec = require_job(m[1]);
              const int k = std::stoi(m[2]);
              const auto t = store.task(rec.id, k);
              if (!t)
                  throw HttpError{404, "not_found", "job " + rec.id + " has no case " + std::to_string(k),
                                  std::nullopt, std::nullopt};
              if (t->status == Status::failed)
                  throw HttpError{409, "case_failed",
                                  "case " + std::to_string(k) + " failed: " + t->error.value_or(""),
                                  std::nullopt, std::nullopt};
              if (t->status != Status::succeeded || !t->result)
                  throw HttpError{409, "not_finished",
                                  "case " + std::to_string(k) + " is " + to_string(t->status), std::nullopt,
                                  std::nullopt};
              res.status = 200;
              res.set_content(*t->result, "application/json");
          });
    for (const char* suffix : {"/table", "/cases", "/cases/[^/]+/result"})
        route("GET", std::string("/v1/jobs/[^/]+") + suffix, std::string("/v1/jobs/{id}") + suffix,
              [](auto&, auto&, auto&) {
                  throw HttpError{404, "not_found",
                                  "no job or case with that id (ids are 32 hex digits, cases numbers)",
                                  std::nullopt, std::nullopt};
              });
}

void Service::Impl::remove(const httplib::Request& req, httplib::Response& res, const std::string& id) {
    const auto purge = param(req, "purge");
    if (purge && *purge != "0" && *purge != "false") {
        const JobRecord rec = require_job(id);
        workers.cancel(id);
        if (slurm) slurm->cancel(rec);
        if (!store.purge(id))
            throw HttpError{404, "not_found", "no job with id '" + id + "'", std::nullopt, std::nullopt};
        log_event("job.purged", {{"id", id}});
        send_json(res, 200, {{"id", id}, {"deleted", true}});
        return;
    }
    switch (store.cancel(id)) {
        case CancelOutcome::not_found:
            throw HttpError{404, "not_found", "no job with id '" + id + "'", std::nullopt, std::nullopt};
        case CancelOutcome::finished:
            throw HttpError{
                409, "job_finished",
                "job " + id + " has already finished; DELETE /v1/jobs/" + id + "?purge=1 deletes it",
                std::nullopt, std::nullopt};
        case CancelOutcome::cancelled:
            workers.cancel(id);
            if (slurm)
                if (const auto rec = store.get(id)) slurm->cancel(*rec);
            log_event("job.cancel_requested", {{"id", id}});
            [[fallthrough]];
        case CancelOutcome::already_cancelled:
            send_json(res, 200, {{"id", id}, {"status", Status::cancelled}});
    }
}

void Service::Impl::trajectory(const httplib::Request& req, httplib::Response& res, const std::string& id) {
    // format: csv; json (a list of {column: value}, the original form); table
    // ({"columns": [...], "rows": [[...]]}, column order kept). pass: aga (default) or ga.
    const std::string format = param(req, "format").value_or("json");
    if (format != "json" && format != "csv" && format != "table")
        throw HttpError{400, "invalid_parameter", "'format' must be csv, json or table", "format",
                        std::nullopt};
    const std::string pass = param(req, "pass").value_or("aga");
    if (pass != "aga" && pass != "ga")
        throw HttpError{400, "invalid_parameter", "'pass' must be aga or ga", "pass", std::nullopt};
    const JobRecord rec = require_job(id);
    require_succeeded(rec);
    auto blob = store.trajectory_blob(id, pass);
    if (!blob)
        throw HttpError{404, "no_trajectory",
                        "job " + id + " produced no " + (pass == "ga" ? "GA " : "") + "trajectory",
                        std::nullopt, std::nullopt};
    // What the numbers mean, from the result document (absent on older results).
    if (auto doc = store.result_document(id)) {
        const json r = json::parse(*doc, nullptr, false);
        if (const auto frame = aga::api::trajectory_frame(r)) res.set_header("AGA-Frame", *frame);
        if (const auto epoch = aga::api::trajectory_epoch(r)) res.set_header("AGA-Epoch", *epoch);
    }
    auto table = std::make_shared<const aga::api::TrajectoryTable>(decode_trajectory(*blob));
    blob.reset();
    res.status = 200;
    // Streamed in slices of rows, each rendered by the job layer's own to_csv/to_json (so
    // the text is the one `aga run` writes), instead of one string of the whole series:
    // a long trajectory costs its decoded table, not also its several-times-larger text.
    const bool csv = format == "csv";
    const bool columns = format == "table";
    res.set_chunked_content_provider(
        csv ? "text/csv" : "application/json",
        [table, csv, columns, next = std::size_t{0}](std::size_t, httplib::DataSink& sink) mutable {
            constexpr std::size_t slice = 2000;
            const std::size_t n = table->rows.size();
            aga::api::TrajectoryTable part;
            part.columns = table->columns;
            const std::size_t end = std::min(n, next + slice);
            part.rows.assign(table->rows.begin() + static_cast<std::ptrdiff_t>(next),
                             table->rows.begin() + static_cast<std::ptrdiff_t>(end));
            std::string text;
            if (csv) {
                text = part.to_csv();
                if (next > 0) text.erase(0, text.find('\n') + 1);  // header once
            } else if (columns) {
                const json t = part.to_table_json();
                text = t["rows"].dump();
                text = text.substr(1, text.size() - 2);
                if (next == 0)
                    text = "{\"columns\":" + t["columns"].dump() + ",\"rows\":[" + text;
                else if (!text.empty())
                    text = "," + text;
                if (end == n) text += "]}";
            } else {
                text = part.to_json().dump();  // "[...]": keep the inside
                text = (next == 0 ? "[" : (part.rows.empty() ? "" : ",")) + text.substr(1, text.size() - 2);
                if (end == n) text += "]";
            }
            next = end;
            if (!text.empty() && !sink.write(text.data(), text.size())) return false;
            if (next >= n) sink.done();
            return true;
        });
}

}  // namespace aga::server
