// The `aerodb` job (CONTRACT.md): from a geometry and grids, the continuum and free-molecular
// databases of Section 4.3 with S_ref, volume, maximum L/D and its angle of attack. The model goes
// into the process-wide cache, so a later simulate naming the same waverider reuses it.
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>

#include "aga/aero/mesh_io.hpp"
#include "aga/api/aero_json.hpp"
#include "aga/api/jobs.hpp"
#include "aga/api/spec_reader.hpp"

namespace aga::api {

namespace {

constexpr double deg = std::numbers::pi / 180.0;

const std::vector<std::string> k_outputs = {"csv", "stl", "sparta_surface"};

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
    if (!o.is_array()) throw ValidationError("spec.outputs", "'spec.outputs' must be a list of \"csv\", \"stl\", \"sparta_surface\"");
    for (std::size_t i = 0; i < o.size(); ++i) {
        const std::string f = "spec.outputs[" + std::to_string(i) + "]";
        if (!o[i].is_string()) throw ValidationError(f, "'" + f + "' must be a string");
        const std::string v = o[i].get<std::string>();
        if (std::find(k_outputs.begin(), k_outputs.end(), v) == k_outputs.end())
            throw ValidationError(f, "'" + f + "' = \"" + v + "\"; allowed: csv, stl, sparta_surface");
        if (std::find(out.begin(), out.end(), v) == out.end()) out.push_back(v);
    }
    return out;
}

json validate(const json& spec) {
    detail::ParsedAero p = detail::read_aero(spec, "spec", false);
    p.normalized["outputs"] = read_outputs(spec);
    return p.normalized;
}

JobOutput run(const json& spec, const JobContext& ctx) {
    const auto t0 = std::chrono::steady_clock::now();
    const detail::ParsedAero p = detail::read_aero(spec, "spec", false);
    const std::vector<std::string> outputs = read_outputs(spec);
    const bool cached = waverider_cache().contains(detail::cache_key(p));
    ctx.check_cancel();
    aero::WaveriderAerodynamicsPtr model;
    try {
        model = detail::build(p, [&](double f) {
            ctx.report(0.95 * f);
            ctx.check_cancel();
        });
    } catch (const std::invalid_argument& e) {
        throw ValidationError("spec", e.what());
    }
    const auto& props = model->properties();
    const aero::TriangleMesh mesh =
        p.geometry_type == "mesh" ? p.mesh : aero::make_waverider_mesh(p.settings.geometry, p.settings.mesh);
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
    const aero::MaxLiftToDrag fm = aero::max_lift_to_drag(model->free_molecular(), model->free_molecular().x.back());
    summary["free_molecular"] = {{"speed_ratio", model->free_molecular().x.back()},
                                 {"max_lift_to_drag", fm.lift_to_drag},
                                 {"angle_of_attack_at_max_ld_deg", fm.alpha_rad / deg},
                                 {"cl_at_max_ld", fm.cl},
                                 {"cd_at_max_ld", fm.cd}};

    json result = {{"summary", summary},
                   {"spec", spec},
                   {"databases", {{"continuum", database_json(model->continuum())},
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
    result["summary"]["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ctx.report(1.0);
    return JobOutput{result, std::nullopt};
}

}  // namespace

JobType make_aerodb_job() {
    JobType t;
    t.name = "aerodb";
    t.description = "waverider (or mesh) aerodynamic databases: modified Newtonian over (alpha, Mach), "
                    "Schaaf-Chambre over (alpha, speed ratio), S_ref, volume, max L/D";
    t.validate = validate;
    t.run = run;
    return t;
}

}  // namespace aga::api
