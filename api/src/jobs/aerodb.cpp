// The `aerodb` job (docs/api.md): from a geometry and grids, the continuum and free-molecular
// databases of Section 4.3 with S_ref, volume, maximum L/D and its angle of attack. The model goes
// into the process-wide cache, so a later simulate naming the same waverider reuses it.
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "aga/aero/mesh_io.hpp"
#include "aga/api/aero_json.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/spec_reader.hpp"

namespace aga::api {

namespace {

constexpr double deg = std::numbers::pi / 180.0;

const std::vector<std::string> k_outputs = {"csv", "stl", "sparta_surface", "svg"};

std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2f", v);
    return b;
}

// L/D against alpha: the continuum table at its highest Mach (top) and the free-molecular one at
// its highest flow value (bottom), each on its own scale (they differ by orders of magnitude).
std::string lift_to_drag_svg(const aero::AeroDatabase& cont, const aero::AeroDatabase& free) {
    const double w = 640, h = 520, left = 70, right = 20, top = 30, gap = 60;
    const double ph = (h - top - gap - 40) / 2;
    std::ostringstream os;
    os << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h
       << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
          "fill=\"white\"/>\n";
    auto panel = [&](const aero::AeroDatabase& db, double y0, const std::string& title) {
        const double xv = db.x.back();
        std::vector<double> a, ld;
        for (double al : db.alpha_rad) {
            const auto c = db.lookup(al, xv).coefficients;
            a.push_back(al / deg);
            ld.push_back(c.cd != 0.0 ? c.cl / c.cd : 0.0);
        }
        double lo = *std::min_element(ld.begin(), ld.end()), hi = *std::max_element(ld.begin(), ld.end());
        if (hi - lo < 1e-12) hi = lo + 1.0;
        const double pw = w - left - right;
        auto X = [&](double v) { return left + (v - a.front()) / (a.back() - a.front()) * pw; };
        auto Y = [&](double v) { return y0 + ph - (v - lo) / (hi - lo) * ph; };
        os << "<text x=\"" << left << "\" y=\"" << y0 - 8 << "\">" << title << " ("
           << aero::axis_column_name(db.axis) << " = " << fmt(xv) << ")</text>\n";
        os << "<rect x=\"" << left << "\" y=\"" << y0 << "\" width=\"" << pw << "\" height=\"" << ph
           << "\" fill=\"none\" stroke=\"black\"/>\n";
        if (lo < 0 && hi > 0)
            os << "<line x1=\"" << left << "\" x2=\"" << left + pw << "\" y1=\"" << Y(0) << "\" y2=\"" << Y(0)
               << "\" stroke=\"#999\" stroke-dasharray=\"4 3\"/>\n";
        os << "<polyline fill=\"none\" stroke=\"#1f5fbf\" stroke-width=\"2\" points=\"";
        for (std::size_t i = 0; i < a.size(); ++i) os << X(a[i]) << ',' << Y(ld[i]) << ' ';
        os << "\"/>\n";
        for (double v : {lo, hi})
            os << "<text x=\"" << left - 6 << "\" y=\"" << Y(v) + 4 << "\" text-anchor=\"end\">" << fmt(v)
               << "</text>\n";
        for (double v : {a.front(), 0.0, a.back()})
            if (v >= a.front() && v <= a.back())
                os << "<text x=\"" << X(v) << "\" y=\"" << y0 + ph + 16 << "\" text-anchor=\"middle\">"
                   << fmt(v) << "</text>\n";
        os << "<text x=\"16\" y=\"" << y0 + ph / 2 << "\" transform=\"rotate(-90 16 " << y0 + ph / 2
           << ")\" text-anchor=\"middle\">L/D</text>\n";
    };
    panel(cont, top, "continuum, modified Newtonian");
    panel(free, top + ph + gap, "free molecular, Schaaf-Chambre");
    os << "<text x=\"" << left + (w - left - right) / 2 << "\" y=\"" << h - 6
       << "\" text-anchor=\"middle\">angle of attack (deg)</text>\n</svg>\n";
    return os.str();
}

// Three orthographic views of the mesh: planform (looking down -Z_B), base (looking forward
// along X_B) and side (looking along Y_B), triangle edges drawn.
std::string mesh_svg(const aero::TriangleMesh& mesh) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const auto& v : mesh.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    }
    const Eigen::Vector3d size = (hi - lo).cwiseMax(Eigen::Vector3d::Constant(1e-9));
    const double scale = 560.0 / std::max({size.x(), size.y(), size.z()});
    const double pad = 30;
    struct View {
        int u, v;
        double ox, oy;
        const char* title;
    };
    const double wx = size.x() * scale, wy = size.y() * scale, wz = size.z() * scale;
    const View views[3] = {{1, 0, pad, pad + 20, "planform (x up, y right)"},
                           {1, 2, pad + wy + 3 * pad, pad + 20, "base (z down, y right)"},
                           {0, 2, pad, pad + 20 + wx + 3 * pad, "side (z down, x right)"}};
    const double width = std::max(pad + wy + 3 * pad + wy + pad, pad + wx + pad);
    const double height = pad + 20 + wx + 3 * pad + wz + 2 * pad;
    std::ostringstream os;
    os << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
       << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
          "fill=\"white\"/>\n";
    for (const View& view : views) {
        os << "<text x=\"" << view.ox << "\" y=\"" << view.oy - 8 << "\">" << view.title
           << "</text>\n<g fill=\"none\" "
           << "stroke=\"#1f5fbf\" stroke-width=\"0.3\">\n";
        for (const auto& t : mesh.triangles) {
            os << "<polygon points=\"";
            for (int k = 0; k < 3; ++k) {
                const Eigen::Vector3d& p =
                    mesh.vertices[static_cast<std::size_t>(t[static_cast<std::size_t>(k)])];
                // Planform: forward (X_B) up the page; base and side: Z_B (down) down the page.
                const double px = view.ox + (p[view.u] - lo[view.u]) * scale;
                const double py = view.v == 0 ? view.oy + (hi.x() - p.x()) * scale
                                              : view.oy + (p[view.v] - lo[view.v]) * scale;
                os << fmt(px) << ',' << fmt(py) << ' ';
            }
            os << "\"/>\n";
        }
        os << "</g>\n";
    }
    os << "</svg>\n";
    return os.str();
}

json database_json(const aero::AeroDatabase& db) {
    json alpha = json::array();
    for (double a : db.alpha_rad) alpha.push_back(a / deg);
    auto grid = [&](const std::vector<double>& v) {
        json rows = json::array();
        for (std::size_t i = 0; i < db.alpha_rad.size(); ++i) {
            json row = json::array();
            for (std::size_t j = 0; j < db.x.size(); ++j) row.push_back(v.empty() ? 0.0 : v[db.index(i, j)]);
            rows.push_back(std::move(row));
        }
        return rows;
    };
    return {{"regime", db.regime},
            {"axis", aero::axis_column_name(db.axis)},
            {"alpha_deg", alpha},
            {aero::axis_column_name(db.axis), db.x},
            {"reference_area_m2", db.reference_area_m2},
            {"layout", "cl[i_alpha][i_axis]"},
            {"cl", grid(db.cl)},
            {"cd", grid(db.cd)},
            {"cs", grid(db.cs)}};
}

std::vector<std::string> read_outputs(const json& spec) {
    std::vector<std::string> out;
    if (!spec.contains("outputs") || spec["outputs"].is_null()) return out;
    const json& o = spec["outputs"];
    if (!o.is_array())
        throw ValidationError(
            "spec.outputs", "'spec.outputs' must be a list of \"csv\", \"stl\", \"sparta_surface\", \"svg\"");
    for (std::size_t i = 0; i < o.size(); ++i) {
        const std::string f = "spec.outputs[" + std::to_string(i) + "]";
        if (!o[i].is_string()) throw ValidationError(f, "'" + f + "' must be a string");
        const std::string v = o[i].get<std::string>();
        if (std::find(k_outputs.begin(), k_outputs.end(), v) == k_outputs.end())
            throw ValidationError(f, "'" + f + "' = \"" + v + "\"; allowed: csv, stl, sparta_surface, svg");
        if (std::find(out.begin(), out.end(), v) == out.end()) out.push_back(v);
    }
    return out;
}

struct AerodbSpec {
    detail::ParsedAero aero;
    std::vector<std::string> outputs;
};

AerodbSpec read(const json& spec, const ValidationContext& vc) {
    AerodbSpec s{detail::read_aero(spec, "spec", false, vc), read_outputs(spec)};
    s.aero.normalized["outputs"] = s.outputs;
    return s;
}

JobOutput run(const AerodbSpec& s, const JobContext& ctx) {
    const auto t0 = std::chrono::steady_clock::now();
    const detail::ParsedAero& p = s.aero;
    const std::vector<std::string>& outputs = s.outputs;
    const json& spec = p.normalized;
    const bool cached = waverider_cache().contains(p.cache_key());
    ctx.check_cancel();
    aero::WaveriderAerodynamicsPtr model;
    try {
        model = build_waverider_model(p, {&waverider_cache(), [&](double f) {
                                              ctx.report(0.05 * f);
                                              ctx.check_cancel();
                                          }});
        // The tables are filled on demand (aga/aero/lazy_database.hpp); this job returns them whole.
        model->complete_tables([&](double f) {
            ctx.report(0.05 + 0.9 * f);
            ctx.check_cancel();
        });
    } catch (const std::invalid_argument& e) {
        throw ValidationError("spec", e.what());
    }
    const auto& props = model->properties();
    const aero::TriangleMesh mesh =
        p.geometry_type == "mesh" ? *p.mesh : aero::make_waverider_mesh(p.settings.geometry, p.settings.mesh);
    const aero::WatertightReport topo = aero::check_watertight(mesh);

    json summary = {{"reference_area_m2", props.reference_area_m2},
                    {"volume_m3", props.volume_m3},
                    {"length_m", props.length_m},
                    {"max_lift_to_drag", props.max_lift_to_drag},
                    {"angle_of_attack_at_max_ld_deg", props.alpha_at_max_lift_to_drag_rad / deg},
                    {"cl_at_max_ld", props.cl_at_max_lift_to_drag},
                    {"cd_at_max_ld", props.cd_at_max_lift_to_drag},
                    {"mach_at_max_ld", model->continuum().x.back()},
                    {"panels", props.panels},
                    {"watertight", topo.ok()},
                    {"planform_area_mesh_m2", aero::planform_area(mesh)},
                    {"surface_area_m2", aero::surface_area(mesh)},
                    {"cached", cached}};
    if (p.geometry_type == "waverider") {
        summary["volume_analytic_m3"] = aero::waverider_volume(p.settings.geometry);
        summary["base_area_m2"] = aero::waverider_base_area(p.settings.geometry);
    }
    // Free-molecular optimum at the highest speed ratio of the grid, for comparison with Table 4.1.
    const aero::MaxLiftToDrag fm =
        aero::max_lift_to_drag(model->free_molecular(), model->free_molecular().x.back());
    summary["free_molecular"] = {{"speed_ratio", model->free_molecular().x.back()},
                                 {"max_lift_to_drag", fm.lift_to_drag},
                                 {"angle_of_attack_at_max_ld_deg", fm.alpha_rad / deg},
                                 {"cl_at_max_ld", fm.cl},
                                 {"cd_at_max_ld", fm.cd}};

    const json headline =
        json::array({headline_item("max_lift_to_drag", "maximum L/D (continuum)", props.max_lift_to_drag),
                     headline_item("angle_of_attack_at_max_ld_deg", "angle of attack at maximum L/D",
                                   props.alpha_at_max_lift_to_drag_rad / deg, "deg"),
                     headline_item("reference_area_m2", "reference area", props.reference_area_m2, "m^2"),
                     headline_item("volume_m3", "volume", props.volume_m3, "m^3")});
    json result = {{"summary", summary},
                   {"headline", headline},
                   {"spec", spec},
                   {"databases",
                    {{"continuum", database_json(model->continuum())},
                     {"free_molecular", database_json(model->free_molecular())}}}};
    if (!outputs.empty()) {
        json files = json::object();
        for (const auto& o : outputs) {
            std::ostringstream os;
            if (o == "csv") {
                aero::write_database_csv(os, model->continuum());
                files["continuum_csv"] = os.str();
                std::ostringstream fs;
                aero::write_database_csv(fs, model->free_molecular());
                files["free_molecular_csv"] = fs.str();
            } else if (o == "svg") {
                files["lift_to_drag_svg"] = lift_to_drag_svg(model->continuum(), model->free_molecular());
                files["mesh_svg"] = mesh_svg(mesh);
            } else if (o == "stl") {
                aero::write_stl(os, mesh);
                files["stl"] = os.str();
            } else {
                aero::write_sparta_surface(os, mesh);
                files["sparta_surface"] = os.str();
            }
        }
        result["files"] = files;
    }
    result["summary"]["wall_s"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ctx.report(1.0);
    return JobOutput{result, std::nullopt, std::nullopt};
}

}  // namespace

JobType make_aerodb_job() {
    JobDef<AerodbSpec> t;
    t.passes = [](const AerodbSpec&) { return 0.0; };  // a table, no pass
    t.name = "aerodb";
    t.description =
        "waverider (or mesh) aerodynamic databases: modified Newtonian over (alpha, Mach), "
        "Schaaf-Chambre over (alpha, speed ratio), S_ref, volume, max L/D";
    t.read = read;
    t.normalised = [](const AerodbSpec& s) { return s.aero.normalized; };
    t.run = run;
    return erase_job(std::move(t));
}

}  // namespace aga::api
