#include "aga/api/schema.hpp"
#include "service_impl.hpp"

namespace aga::server {

// --- viewer: the page at / and /jobs/{id}, its assets, the examples list. The page
// and its assets are public (they hold no data; with --token the page asks for the token and
// sends it as a bearer header); /v1/examples is behind the token like the rest of /v1.
bool Service::Impl::is_public_viewer_path(const std::string& path) {
    return path == "/" || path == "/index.html" || path.rfind("/jobs/", 0) == 0 ||
           path.rfind("/assets/", 0) == 0;
}

void Service::Impl::add_viewer_routes() {
    const auto page = [this](auto&, auto& res, auto&) {
        auto f = viewer.page();
        if (!f)
            throw HttpError{404, "not_found", "the viewer's index.html is missing", std::nullopt,
                            std::nullopt};
        res.status = 200;
        res.set_header("Cache-Control", "no-cache");
        res.set_content(std::move(f->body), f->content_type);
    };
    route("GET", "/", "/", page);
    route("GET", "/index\\.html", "/", page);
    route("GET", "/jobs/[^/]+", "/jobs/{id}", page);
    route("GET", "/assets/(.+)", "/assets/{file}", [this](auto&, auto& res, auto& m) {
        auto f = viewer.asset(m[1]);
        if (!f)
            throw HttpError{404, "not_found", "no viewer asset '" + std::string(m[1]) + "'", std::nullopt,
                            std::nullopt};
        res.status = 200;
        res.set_content(std::move(f->body), f->content_type);
    });
    route("GET", "/v1/examples", "/v1/examples", [this](auto&, auto& res, auto&) {
        send_json(res, 200, {{"examples", viewer.examples()}});
    });
    route("GET", "/v1/examples/([A-Za-z0-9_.-]+)", "/v1/examples/{name}", [this](auto&, auto& res, auto& m) {
        auto text = viewer.example(m[1]);
        if (!text)
            throw HttpError{404, "not_found",
                            "no example '" + std::string(m[1]) + "' (GET /v1/examples lists them)",
                            std::nullopt, std::nullopt};
        res.status = 200;
        res.set_content(std::move(*text), "application/json");
    });
    // JSON Schema 2020-12 of each job type, generated from the validating readers
    // (aga/api/schema.hpp); behind the token like the rest of /v1.
    route("GET", "/v1/schemas", "/v1/schemas",
          [](auto&, auto& res, auto&) { send_json(res, 200, aga::api::job_schema_index()); });
    route("GET", "/v1/schemas/([A-Za-z0-9_-]{1,64})", "/v1/schemas/{type}", [](auto&, auto& res, auto& m) {
        const aga::api::json* s = aga::api::job_schema(m[1]);
        if (!s)
            throw HttpError{404, "not_found",
                            "no job type '" + std::string(m[1]) + "' (GET /v1/schemas lists them)",
                            std::nullopt, std::nullopt};
        res.status = 200;
        res.set_content(s->dump(), "application/schema+json");
    });
}

}  // namespace aga::server
