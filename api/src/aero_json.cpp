#include "aga/api/aero_json.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>

#include "aga/aero/mesh_io.hpp"
#include "aga/api/file_policy.hpp"
#include "aga/api/job.hpp"
#include "aga/api/spec_reader.hpp"

namespace aga::api {

namespace {

constexpr double deg = std::numbers::pi / 180.0;

// The content of a file-taking key: `text_key` inline (what the normalised spec keeps), or the
// file `file_key` names, read under the caller's file policy (aga/api/file_policy.hpp).
// `label` is what the error messages call it (never the file's name nor its text).
struct Content {
    std::string text;
    std::string key;  // the key it came from, for the error messages
};
Content content_of(const Reader& r, const std::string& file_key, const std::string& text_key) {
    const bool has_file = r.has(file_key), has_text = r.has(text_key);
    if (has_file && has_text)
        r.fail(text_key, "give either '" + file_key + "' or '" + text_key + "', not both");
    if (has_text) return {r.string(text_key), text_key};
    if (!has_file)
        r.fail(text_key,
               "missing '" + r.field(text_key) + "' (the content inline) or '" + r.field(file_key) + "'");
    return {read_spec_file(r.context().files, r.string(file_key), r.field(file_key),
                           "the content inline as '" + r.field(text_key) + "'"),
            file_key};
}

std::vector<double> ascending(const Reader& r, const std::string& key, std::size_t min_size, Range range,
                              const std::vector<double>& fallback) {
    if (!r.has(key)) return fallback;
    std::vector<double> v = r.numbers(key, min_size, range);
    for (std::size_t i = 1; i < v.size(); ++i)
        if (!(v[i] > v[i - 1])) r.fail(key, "'" + r.field(key) + "' must be strictly ascending");
    if (v.size() > 1000) r.fail(key, "'" + r.field(key) + "' has more than 1000 values");
    return v;
}

int integer(const Reader& r, const std::string& key, int fallback, int lo, int hi) {
    if (!r.has(key)) return fallback;
    const double v = r.number(key, Range::closed(lo, hi));
    if (v != std::floor(v)) r.fail(key, "'" + r.field(key) + "' must be an integer");
    return static_cast<int>(v);
}

// DSMC results (Appendix A): the SPARTA surface file the runs used and one `dump surf` file per
// (alpha, flow value), integrated into a free-molecular database.
aero::AeroDatabase read_dsmc(const Reader& r, double s_ref, json& norm, std::string& content_key) {
    r.allow_only({"surface_file", "surface_text", "axis", "cases"});
    const Content surface = content_of(r, "surface_file", "surface_text");
    const std::string& text = surface.text;
    aero::TriangleMesh mesh;
    {
        std::istringstream is(text);
        try {
            mesh = aero::read_sparta_surface(is);
        } catch (const aero::MeshFormatError& e) {
            r.fail(surface.key, "'" + r.field(surface.key) + "': " + e.what());
        }
    }
    const auto topo = aero::check_watertight(mesh);
    if (!topo.ok())
        r.fail(surface.key, "the mesh '" + r.field(surface.key) + "' is not watertight: " + topo.message);
    const std::string axis = r.choice("axis", "velocity_mps", {"velocity_mps", "speed_ratio"});
    const aero::DatabaseAxis ax =
        axis == "velocity_mps" ? aero::DatabaseAxis::velocity_mps : aero::DatabaseAxis::speed_ratio;
    const json& cases = r.raw("cases");
    if (!cases.is_array() || cases.empty())
        r.fail("cases", "'" + r.field("cases") + "' must be a non-empty list");
    std::vector<aero::SurfaceLoadCase> loaded;
    json cn = json::array();
    content_key += "|dsmc:" + std::to_string(std::hash<std::string>{}(text));
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const Reader c = r.reader(cases[i], r.field("cases") + "[" + std::to_string(i) + "]");
        c.allow_only({"alpha_deg", axis.c_str(), "dynamic_pressure_pa", "dump_file", "dump_text"});
        aero::SurfaceLoadCase lc;
        lc.alpha_rad = c.number("alpha_deg", Range::closed(-90.0, 90.0)) * deg;
        lc.x = c.number(axis, Range::positive());
        lc.dynamic_pressure_pa = c.number("dynamic_pressure_pa", Range::positive());
        const Content dump = content_of(c, "dump_file", "dump_text");
        std::istringstream is(dump.text);
        try {
            lc.loads = aero::read_sparta_surface_dump(is);
        } catch (const aero::MeshFormatError& e) {
            c.fail(dump.key, "'" + c.field(dump.key) + "': " + e.what());
        }
        for (int id : lc.loads.ids)
            if (id < 1 || static_cast<std::size_t>(id) > mesh.size())
                c.fail(dump.key, "'" + c.field(dump.key) + "': surface id " + std::to_string(id) +
                                     " is not a triangle of the surface");
        content_key += ":" + std::to_string(std::hash<std::string>{}(dump.text));
        cn.push_back({{"alpha_deg", lc.alpha_rad / deg},
                      {axis, lc.x},
                      {"dynamic_pressure_pa", lc.dynamic_pressure_pa},
                      {"dump_text", dump.text}});
        loaded.push_back(std::move(lc));
    }
    try {
        aero::AeroDatabase db = aero::database_from_surface_loads(mesh, loaded, ax, s_ref);
        norm = {{"surface_text", text}, {"axis", axis}, {"cases", cn}};
        return db;
    } catch (const aero::DatabaseFormatError& e) {
        r.fail("cases", e.what());
    }
}

}  // namespace

namespace detail {

aero::WaveriderParameters read_geometry_parameters(const Reader& g) {
    g.allow_only({"type", "width_m", "length_m", "n", "wedge_angle_deg", "shock_angle_deg"});
    aero::WaveriderParameters p;
    p.width_m = g.number("width_m");
    p.length_m = g.number("length_m");
    p.n = g.number("n");
    p.wedge_angle_rad = g.number("wedge_angle_deg") * deg;
    p.shock_angle_rad = g.number("shock_angle_deg") * deg;
    if (const auto problem = aero::check_parameters(p)) g.fail(problem->parameter, problem->message);
    return p;
}

namespace {

// A mesh geometry: the surface read, checked watertight, oriented and its base found.
void read_mesh_geometry(const Reader& g, ParsedAero& out, json& norm) {
    g.allow_only({"type", "format", "path", "text", "base64", "reference_area_m2", "length_m"});
    // The mesh: inline as "text" (ASCII STL or SPARTA) or "base64", or a file "path" read under
    // the caller's file policy; the normalised spec keeps it inline.
    if (g.has("base64") && (g.has("text") || g.has("path")))
        g.fail("base64", "give one of 'path', 'text' and 'base64'");
    std::string text, source_key;
    if (g.has("base64")) {
        try {
            text = decode_base64(g.string("base64"));
        } catch (const std::invalid_argument& e) {
            g.fail("base64", "'" + g.field("base64") + "': " + e.what());
        }
        source_key = "base64";
    } else {
        Content c = content_of(g, "path", "text");
        text = std::move(c.text);
        source_key = c.key;
    }
    out.mesh_path = g.has("path") ? g.string("path") : std::string();
    const bool stl_ext =
        (out.mesh_path.size() > 4 && (out.mesh_path.substr(out.mesh_path.size() - 4) == ".stl" ||
                                      out.mesh_path.substr(out.mesh_path.size() - 4) == ".STL")) ||
        (out.mesh_path.empty() && text.compare(0, 5, "solid") == 0);
    out.mesh_format = g.choice("format", stl_ext ? "stl" : "sparta", {"stl", "sparta"});
    out.mesh_reference_area_m2 = g.number("reference_area_m2", Range::positive());
    out.mesh_length_m = g.number("length_m", Range::positive());
    std::istringstream is(text);
    aero::TriangleMesh mesh;
    try {
        mesh = out.mesh_format == "stl" ? aero::read_stl(is) : aero::read_sparta_surface(is);
    } catch (const aero::MeshFormatError& e) {
        g.fail(source_key, "'" + g.field(source_key) + "': " + e.what());
    }
    const aero::WatertightReport report = aero::check_watertight(mesh);
    if (!report.ok())
        g.fail(source_key, "the mesh '" + g.field(source_key) +
                               "' is not watertight (every edge must be shared by exactly two "
                               "consistently oriented triangles): " +
                               report.message);
    aero::orient_outward(mesh);
    // Imported files carry no part names: flat aft-facing triangles (outward normal within
    // 1.2 deg of -X_B) are taken as the base, which receives Eq. (4.16).
    mesh.parts.assign(mesh.size(), aero::SurfacePart::other);
    for (std::size_t i = 0; i < mesh.size(); ++i) {
        const auto& t = mesh.triangles[i];
        const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3d nrm = (mesh.vertices[static_cast<std::size_t>(t[1])] - a)
                                        .cross(mesh.vertices[static_cast<std::size_t>(t[2])] - a);
        if (nrm.norm() > 0.0 && nrm.x() / nrm.norm() < -0.99978) mesh.parts[i] = aero::SurfacePart::base;
    }
    out.mesh = std::make_shared<const aero::TriangleMesh>(std::move(mesh));
    out.content_key = std::to_string(std::hash<std::string>{}(text)) + ":" + std::to_string(text.size());
    norm["geometry"] = {{"type", "mesh"},
                        {"format", out.mesh_format},
                        {"text", text},
                        {"reference_area_m2", out.mesh_reference_area_m2},
                        {"length_m", out.mesh_length_m}};
}

// The databases' grids and the waverider's panels, with the bound on their product.
void read_grids(const Reader& r, ParsedAero& out) {
    aero::WaveriderSettings& s = out.settings;
    json& norm = out.normalized;
    const aero::DatabaseGrids dg = aero::default_grids();
    if (const auto gr = r.optional_object("grids")) {
        gr->allow_only({"alpha_deg", "mach", "speed_ratio"});
        s.grids.alpha_deg = ascending(*gr, "alpha_deg", 2, Range::closed(-90.0, 90.0), dg.alpha_deg);
        s.grids.mach = ascending(*gr, "mach", 1, Range::closed(1.0, 1000.0), dg.mach);
        s.grids.speed_ratio = ascending(*gr, "speed_ratio", 1, {0.0, 1000.0, false, true}, dg.speed_ratio);
    } else {
        s.grids = dg;
    }
    norm["grids"] = {
        {"alpha_deg", s.grids.alpha_deg}, {"mach", s.grids.mach}, {"speed_ratio", s.grids.speed_ratio}};

    if (const auto m = r.optional_object("mesh")) {
        m->allow_only({"streamwise_stations", "spanwise_intervals"});
        s.mesh.streamwise_stations = integer(*m, "streamwise_stations", s.mesh.streamwise_stations, 2, 1000);
        s.mesh.spanwise_intervals = integer(*m, "spanwise_intervals", s.mesh.spanwise_intervals, 2, 1000);
    }
    if (s.mesh.spanwise_intervals % 2) ++s.mesh.spanwise_intervals;
    norm["mesh"] = {{"streamwise_stations", s.mesh.streamwise_stations},
                    {"spanwise_intervals", s.mesh.spanwise_intervals}};
    // A bound on the work (panels x grid points) keeps one request from holding a worker for minutes.
    const double panels = out.geometry_type == "waverider"
                              ? 4.0 * s.mesh.streamwise_stations * s.mesh.spanwise_intervals
                              : static_cast<double>(out.mesh->size());
    const double points = static_cast<double>(s.grids.alpha_deg.size()) *
                          static_cast<double>(s.grids.mach.size() + s.grids.speed_ratio.size());
    check_limit(r, r.has("grids") ? "grids" : "mesh", points,
                static_cast<double>(r.context().limits.max_grid_points),
                "alpha x (mach + speed_ratio); agad --max-grid-points");
    if (panels * points > 2e9)
        r.fail(r.has("grids") ? "grids" : "mesh", "the databases would need " +
                                                      std::to_string(panels * points) +
                                                      " panel evaluations; at most 2e9 are allowed");
}

// The continuum (Eq. 4.9 on) and free-molecular (Eq. 4.17 on) settings and the bridging offset.
void read_regimes(const Reader& r, ParsedAero& out) {
    aero::WaveriderSettings& s = out.settings;
    json& norm = out.normalized;
    if (const auto c = r.optional_object("continuum")) {
        c->allow_only({"gamma", "base_pressure", "skin_friction_coefficient"});
        s.continuum.gamma = c->number("gamma", 1.4, {1.0, 3.0, false, true});
        s.continuum.base_pressure = c->boolean("base_pressure", true);
        s.continuum.skin_friction_coefficient =
            c->number("skin_friction_coefficient", 0.0, Range::closed(0.0, 0.1));
    }
    norm["continuum"] = {{"gamma", s.continuum.gamma},
                         {"base_pressure", s.continuum.base_pressure},
                         {"skin_friction_coefficient", s.continuum.skin_friction_coefficient}};
    if (const auto f = r.optional_object("free_molecular")) {
        f->allow_only({"sigma_n", "sigma_t", "wall_temperature_ratio", "shadow_lee_panels"});
        s.free_molecular.sigma_n = f->number("sigma_n", 1.0, Range::closed(0.0, 1.0));
        s.free_molecular.sigma_t = f->number("sigma_t", 1.0, Range::closed(0.0, 1.0));
        s.free_molecular.wall_to_freestream_temperature =
            f->number("wall_temperature_ratio", 1.0, Range::positive());
        s.free_molecular.shadow_lee_panels = f->boolean("shadow_lee_panels", false);
    }
    norm["free_molecular"] = {{"sigma_n", s.free_molecular.sigma_n},
                              {"sigma_t", s.free_molecular.sigma_t},
                              {"wall_temperature_ratio", s.free_molecular.wall_to_freestream_temperature},
                              {"shadow_lee_panels", s.free_molecular.shadow_lee_panels}};
    s.bridging_log10_offset = r.number("bridging_log10_offset", 2.0, Range::closed(0.0, 4.0));
    norm["bridging_log10_offset"] = s.bridging_log10_offset;
}

// Databases given in place of the computed ones (CSV, or DSMC points for the free-molecular one).
void read_databases(const Reader& r, ParsedAero& out) {
    aero::WaveriderSettings& s = out.settings;
    json& norm = out.normalized;
    if (const auto d = r.optional_object("databases")) {
        d->allow_only({"continuum_file", "free_molecular_file", "continuum_csv", "free_molecular_csv",
                       "free_molecular_dsmc"});
        json dn = json::object();
        for (const std::string prefix : {"continuum", "free_molecular"}) {
            if (!d->has(prefix + "_file") && !d->has(prefix + "_csv")) continue;
            const Content content = content_of(*d, prefix + "_file", prefix + "_csv");
            const std::string& key = content.key;
            const std::string where = "'" + d->field(key) + "': ";
            std::istringstream is(content.text);
            aero::AeroDatabase db;
            try {
                db = aero::read_database_csv(is);
                db.check();
            } catch (const aero::DatabaseFormatError& e) {
                d->fail(key, where + e.what() + " (columns: alpha_deg, mach|speed_ratio, cl, cd[, cs])");
            } catch (const std::invalid_argument& e) {
                d->fail(key, where + e.what());
            }
            const bool is_continuum = prefix == "continuum";
            if (is_continuum && db.axis != aero::DatabaseAxis::mach)
                d->fail(key, where + "a continuum database needs a 'mach' column");
            if (!is_continuum && db.axis == aero::DatabaseAxis::mach)
                d->fail(key,
                        where + "a free-molecular database needs a 'speed_ratio' or 'velocity_mps' column");
            (is_continuum ? out.continuum_file : out.free_molecular_file) =
                std::make_shared<const aero::AeroDatabase>(std::move(db));
            out.content_key += "|" + prefix + ":" + std::to_string(std::hash<std::string>{}(content.text));
            dn[prefix + "_csv"] = content.text;
        }
        if (d->has("free_molecular_dsmc")) {
            if (d->has("free_molecular_file") || d->has("free_molecular_csv"))
                d->fail("free_molecular_dsmc",
                        "give either 'free_molecular_file' (or '_csv') or 'free_molecular_dsmc', not both");
            const double s_ref = out.geometry_type == "mesh" ? out.mesh_reference_area_m2
                                                             : aero::waverider_planform_area(s.geometry);
            json dsmc_norm;
            out.free_molecular_file = std::make_shared<const aero::AeroDatabase>(
                read_dsmc(d->object("free_molecular_dsmc"), s_ref, dsmc_norm, out.content_key));
            dn["free_molecular_dsmc"] = dsmc_norm;
        }
        norm["databases"] = dn;
    }
}

// The vehicle form's angle of attack: "max_ld" (default) or degrees inside the alpha grid.
void read_angle_of_attack(const Reader& r, ParsedAero& out) {
    const aero::WaveriderSettings& s = out.settings;
    json& norm = out.normalized;
    // Angle of attack: "max_ld" (default) or degrees inside the alpha grid.
    const double lo =
        out.continuum_file ? out.continuum_file->alpha_rad.front() / deg : s.grids.alpha_deg.front();
    const double hi =
        out.continuum_file ? out.continuum_file->alpha_rad.back() / deg : s.grids.alpha_deg.back();
    if (!r.has("angle_of_attack") ||
        (r.raw("angle_of_attack").is_string() && r.string("angle_of_attack") == "max_ld")) {
        out.alpha_is_max_ld = true;
        norm["angle_of_attack"] = "max_ld";
    } else if (r.raw("angle_of_attack").is_number()) {
        out.alpha_is_max_ld = false;
        out.alpha_deg = r.number("angle_of_attack", Range::closed(lo, hi));
        norm["angle_of_attack"] = out.alpha_deg;
    } else {
        r.fail("angle_of_attack", "'" + r.field("angle_of_attack") +
                                      "' must be \"max_ld\" or a number of degrees in [" +
                                      std::to_string(lo) + ", " + std::to_string(hi) + "] (the alpha grid)");
    }
}

}  // namespace

ParsedAero read_aero(const json& obj, const std::string& path, bool vehicle_form,
                     const ValidationContext& ctx) {
    const Reader r(obj, path, ctx);
    ParsedAero out;
    json& norm = out.normalized;
    if (vehicle_form) {
        r.allow_only({"model", "geometry", "angle_of_attack", "grids", "mesh", "continuum", "free_molecular",
                      "bridging_log10_offset", "databases"});
        r.choice("model", "waverider", {"waverider"});
        norm["model"] = "waverider";
    } else {
        r.allow_only({"geometry", "grids", "mesh", "continuum", "free_molecular", "bridging_log10_offset",
                      "databases", "outputs"});
    }
    aero::WaveriderSettings& s = out.settings;

    // Geometry.
    const Reader g = r.object("geometry");
    out.geometry_type = g.choice("type", "waverider", {"waverider", "mesh"});
    if (out.geometry_type == "waverider") {
        s.geometry = read_geometry_parameters(g);
        norm["geometry"] = {{"type", "waverider"},
                            {"width_m", s.geometry.width_m},
                            {"length_m", s.geometry.length_m},
                            {"n", s.geometry.n},
                            {"wedge_angle_deg", s.geometry.wedge_angle_rad / deg},
                            {"shock_angle_deg", s.geometry.shock_angle_rad / deg}};
    } else {
        read_mesh_geometry(g, out, norm);
    }

    read_grids(r, out);
    read_regimes(r, out);
    read_databases(r, out);
    if (vehicle_form) read_angle_of_attack(r, out);
    return out;
}

}  // namespace detail

aero::WaveriderCache& waverider_cache() {
    // Process-wide so that an aerodb job and later simulate jobs share models.
    static aero::WaveriderCache cache(32);
    return cache;
}

aero::WaveriderParameters parse_waverider_geometry(const json& geometry, const std::string& field_path,
                                                   const ValidationContext& ctx) {
    const Reader g(geometry, field_path, ctx);
    g.choice("type", "waverider", {"waverider"});
    return detail::read_geometry_parameters(g);
}

json validate_waverider_aerodynamics(const json& obj, const std::string& field_path,
                                     const ValidationContext& ctx) {
    return detail::read_aero(obj, field_path, true, ctx).normalized;
}

WaveriderAerodynamicsRead read_waverider_aerodynamics(const json& obj, const std::string& field_path,
                                                      const ValidationContext& ctx) {
    detail::ParsedAero p = detail::read_aero(obj, field_path, true, ctx);
    WaveriderAerodynamicsRead out;
    out.alpha_is_max_ld = p.alpha_is_max_ld;
    out.alpha_deg = p.alpha_deg;
    out.reference_area_m2 = p.reference_area_m2();
    out.normalized = std::move(p.normalized);
    out.model = std::move(static_cast<aero::WaveriderModelSettings&>(p));
    return out;
}

aero::WaveriderAerodynamicsPtr build_waverider(const aero::WaveriderModelSettings& settings,
                                               const std::string& field_path,
                                               const std::function<void(double)>& progress) {
    try {
        return build_waverider_model(settings, {&waverider_cache(), progress});
    } catch (const std::invalid_argument& e) {
        throw ValidationError(field_path, e.what());
    }
}

WaveriderAerodynamicsSpec parse_waverider_aerodynamics(const json& obj, const std::string& field_path,
                                                       const ValidationContext& ctx,
                                                       const std::function<void(double)>& progress) {
    const WaveriderAerodynamicsRead r = read_waverider_aerodynamics(obj, field_path, ctx);
    WaveriderAerodynamicsSpec out;
    out.waverider = build_waverider(r.model, field_path, progress);
    out.model = out.waverider;
    out.alpha_is_max_ld = r.alpha_is_max_ld;
    out.alpha_rad =
        r.alpha_is_max_ld ? out.waverider->properties().alpha_at_max_lift_to_drag_rad : r.alpha_deg * deg;
    out.reference_area_m2 = out.waverider->properties().reference_area_m2;
    out.normalized = r.normalized;
    out.normalized["angle_of_attack_resolved_deg"] = out.alpha_rad / deg;
    out.normalized["reference_area_m2"] = out.reference_area_m2;
    return out;
}

}  // namespace aga::api
