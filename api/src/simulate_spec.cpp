#include "aga/api/simulate_spec.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <mutex>
#include <regex>
#include <sstream>

#include "aga/api/aero_json.hpp"
#include "aga/api/file_policy.hpp"
#include "aga/api/spec_reader.hpp"
#include "aga/constants.hpp"
#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/heating.hpp"

namespace aga::api {

namespace {

constexpr double deg = constants::deg;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t max_trajectory_points = 200000;
constexpr double k_min_speed_mps = 1.0, k_max_speed_mps = 1e6;

std::string known_bodies() {
    std::string s;
    for (const auto& n : builtin_body_names()) s += (s.empty() ? "" : ", ") + n;
    return s;
}

BodyConstants read_body(const Reader& spec, json& norm) {
    const json& b = spec.raw("body");
    if (b.is_string()) {
        auto body = builtin_body(b.get<std::string>());
        if (!body)
            spec.fail("body",
                      "unknown body '" + b.get<std::string>() + "'; built-in bodies: " + known_bodies());
        norm["body"] = body->name;
        return *body;
    }
    const Reader r = spec.reader(b, spec.field("body"));
    r.allow_only({"name", "mu_m3_s2", "radius_m", "equatorial_radius_m", "polar_radius_m", "j2",
                  "rotation_rate_rad_s", "altitude_reference"});
    const std::string name = r.string("name");
    auto base = builtin_body(name);
    if (!base) r.fail("name", "unknown body '" + name + "'; built-in bodies: " + known_bodies());
    BodyConstants body = *base;
    // Ranges that hold every body from a 1 km asteroid to the Sun (values at denormal or overflow
    // scale would give runs that never end).
    body.mu_m3_s2 = r.number("mu_m3_s2", body.mu_m3_s2, Range::closed(1.0, 1e21));
    body.radius_m = r.number("radius_m", body.radius_m, Range::closed(1e3, 1e10));
    body.equatorial_radius_m =
        r.number("equatorial_radius_m", body.equatorial_radius_m, Range::closed(1e3, 1e10));
    body.j2 = r.number("j2", body.j2, Range::closed(-1.0, 1.0));
    body.rotation_rate_rad_s =
        r.number("rotation_rate_rad_s", body.rotation_rate_rad_s, Range::closed(-1e-2, 1e-2));
    // What altitude is measured from (docs/models.md, "Altitude reference"): "sphere" (radius_m,
    // the default and the seed's), "equatorial" or "mean" (a sphere of the equatorial or the
    // volumetric mean radius), "ellipsoid" (geodetic altitude above equatorial/polar radii).
    const std::string ref =
        r.choice("altitude_reference", "sphere", {"sphere", "equatorial", "mean", "ellipsoid"});
    body.polar_radius_m = r.number("polar_radius_m", body.polar_radius_m, Range::positive());
    if (body.polar_radius_m > body.equatorial_radius_m)
        r.fail("polar_radius_m", "'" + r.field("polar_radius_m") + "' must not exceed equatorial_radius_m (" +
                                     std::to_string(body.equatorial_radius_m) + " m)");
    if (ref == "equatorial" || ref == "mean") {
        const double implied = ref == "mean" ? volumetric_mean_radius_m(body) : body.equatorial_radius_m;
        // A normalised spec carries the implied radius back: accept it, refuse any other.
        if (r.has("radius_m") && std::abs(body.radius_m - implied) > 1e-9 * implied)
            r.fail("radius_m", "'" + r.field("radius_m") + "' is set by altitude_reference '" + ref + "' (" +
                                   std::to_string(implied) + " m); give one or the other");
        body.radius_m = implied;
    }
    body.geodetic_altitude = ref == "ellipsoid";
    norm["body"] = {{"name", body.name},
                    {"altitude_reference", ref},
                    {"polar_radius_m", body.polar_radius_m},
                    {"mu_m3_s2", body.mu_m3_s2},
                    {"radius_m", body.radius_m},
                    {"equatorial_radius_m", body.equatorial_radius_m},
                    {"j2", body.j2},
                    {"rotation_rate_rad_s", body.rotation_rate_rad_s}};
    return body;
}

// Epoch strings (docs/api.md): ISO 8601 with an explicit scale, or a bare number of TDB seconds
// past J2000; resolved with the loaded LSK, or ERFA's leap-second table.
double read_epoch(const Reader& spec, std::string& text, const aga::ephemeris::Ephemeris& eph) {
    if (!spec.has("epoch")) {
        text = "2000-01-01T12:00:00 TDB";
        return 0.0;
    }
    const json& e = spec.raw("epoch");
    if (e.is_number()) {
        const double v = e.get<double>();
        if (!std::isfinite(v)) spec.fail("epoch", "'" + spec.field("epoch") + "' must be finite");
        text = std::to_string(v);
        return v;
    }
    if (!e.is_string())
        spec.fail("epoch",
                  "'" + spec.field("epoch") + "' must be an ISO 8601 string with a scale or TDB seconds");
    text = e.get<std::string>();
    static const std::regex scale(R"(.*\s(TDB|UTC|TT|TAI)\s*$)");
    if (!std::regex_match(text, scale))
        spec.fail("epoch",
                  "'" + spec.field("epoch") + "' = '" + text +
                      "' needs an explicit time scale, e.g. \"2007-02-25T01:54:00 UTC\" or \"... TDB\"");
    try {
        return eph.parse_epoch(text);
    } catch (const std::exception& ex) {
        spec.fail("epoch", "'" + spec.field("epoch") + "' = '" + text + "': " + ex.what());
    }
}

State read_initial_state(const Reader& spec, const BodyConstants& body, json& norm) {
    const Reader r = spec.object("initial_state");
    if (r.has("position_m")) {
        r.allow_only({"position_m", "velocity_mps"});
        const auto p = r.numbers("position_m", 3);
        const auto v = r.numbers("velocity_mps", 3);
        if (p.size() != 3) r.fail("position_m", "'" + r.field("position_m") + "' must have 3 components (m)");
        if (v.size() != 3)
            r.fail("velocity_mps", "'" + r.field("velocity_mps") + "' must have 3 components (m/s)");
        State s;
        s << p[0], p[1], p[2], v[0], v[1], v[2];
        if (s.tail<3>().norm() < k_min_speed_mps || s.tail<3>().norm() > k_max_speed_mps)
            r.fail("velocity_mps", "'" + r.field("velocity_mps") + "' must have a magnitude in [1, 1e6] m/s");
        if (s.head<3>().norm() > 1e13)
            r.fail("position_m", "'" + r.field("position_m") + "' is farther than 1e13 m");
        if (s.head<3>().norm() <= body.radius_m)
            r.fail("position_m", "'" + r.field("position_m") + "' is below the surface of " + body.name +
                                     " (radius " + std::to_string(body.radius_m) + " m)");
        norm["initial_state"] = {{"position_m", p}, {"velocity_mps", v}};
        return s;
    }
    r.allow_only({"altitude_m", "latitude_deg", "longitude_deg", "velocity_mps", "flight_path_angle_deg",
                  "heading_deg", "velocity_frame"});
    FlightParameters fp;
    // At least 1 m up (a denormal altitude reached the simulator as "below the surface"), at
    // most 1e12 m; speeds of 1 m/s to 1000 km/s (a speed of 1e-300 m/s never ended).
    fp.altitude_m = r.number("altitude_m", Range::closed(1.0, 1e12));
    const double lat = r.number("latitude_deg", 0.0, Range::closed(-90.0, 90.0));
    const double lon = r.number("longitude_deg", 0.0, Range::closed(-360.0, 360.0));
    fp.speed_mps = r.number("velocity_mps", Range::closed(k_min_speed_mps, k_max_speed_mps));
    const double fpa = r.number("flight_path_angle_deg", Range::closed(-90.0, 90.0));
    const double heading = r.number("heading_deg", Range::closed(-360.0, 360.0));
    fp.latitude_rad = lat * deg;
    fp.longitude_rad = lon * deg;
    fp.flight_path_angle_rad = fpa * deg;
    fp.heading_rad = heading * deg;
    const std::string frame = r.choice("velocity_frame", "rotating", {"rotating", "inertial"});
    norm["initial_state"] = {{"altitude_m", fp.altitude_m},  {"latitude_deg", lat},
                             {"longitude_deg", lon},         {"velocity_mps", fp.speed_mps},
                             {"flight_path_angle_deg", fpa}, {"heading_deg", heading},
                             {"velocity_frame", frame}};
    // On the ellipsoid the given altitude is geodetic at the given (geocentric) latitude.
    const double reference_radius =
        body.geodetic_altitude ? radius_at_altitude_m(body, fp.latitude_rad, fp.altitude_m) - fp.altitude_m
                               : body.radius_m;
    return inertial_state(fp, 0.0, body.rotation_rate_rad_s, reference_radius,
                          frame == "inertial" ? VelocityFrame::inertial : VelocityFrame::rotating);
}

AeroTable read_aero_table(const Reader& r, json& norm);

// {"file": "path.csv"} with columns alpha_deg, [mach,] cl, cd[, cs], read under the caller's file
// policy into the inline form (which is what the normalised spec keeps). Messages give the line
// and the column, never a cell's text: the file may not be the user's to read.
json aero_table_from_file(const Reader& r) {
    const std::string path = r.string("file");
    const auto fail = [&](const std::string& m) { r.fail("file", "'" + r.field("file") + "': " + m); };
    const std::string text = read_spec_file(r.context().files, path, r.field("file"),
                                            "the table inline (alpha_deg, mach, cl, cd, cs)");
    std::istringstream in(text);
    std::string line;
    std::vector<std::string> header;
    std::vector<std::vector<double>> rows;
    std::size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") == std::string::npos ||
            line[line.find_first_not_of(" \t")] == '#')
            continue;
        std::vector<std::string> cells;
        std::string cell;
        std::istringstream ls(line);
        while (std::getline(ls, cell, ',')) {
            const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
            cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
        }
        if (header.empty()) {
            header = cells;
            continue;
        }
        std::vector<double> row;
        for (std::size_t k = 0; k < cells.size(); ++k) {
            std::size_t used = 0;
            double v = nan;
            try {
                v = std::stod(cells[k], &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (used == 0 || used != cells[k].size() || !std::isfinite(v))
                fail("line " + std::to_string(line_no) + ", column " + std::to_string(k + 1) +
                     ": not a finite number");
            row.push_back(v);
        }
        if (row.size() != header.size())
            fail("line " + std::to_string(line_no) + ": " + std::to_string(row.size()) +
                 " values, the header has " + std::to_string(header.size()));
        rows.push_back(row);
    }
    auto col = [&](const std::string& name) -> int {
        for (std::size_t i = 0; i < header.size(); ++i)
            if (header[i] == name) return static_cast<int>(i);
        return -1;
    };
    const int ca = col("alpha_deg"), cm = col("mach"), ccl = col("cl"), ccd = col("cd"), ccs = col("cs");
    for (const auto& [c, n] : {std::pair{ca, "alpha_deg"}, std::pair{ccl, "cl"}, std::pair{ccd, "cd"}})
        if (c < 0) fail(std::string("missing column ") + n + " (columns: alpha_deg, [mach,] cl, cd[, cs])");
    std::vector<double> alphas, machs;
    for (const auto& row : rows) {
        const double a = row[static_cast<std::size_t>(ca)];
        if (std::find(alphas.begin(), alphas.end(), a) == alphas.end()) alphas.push_back(a);
        if (cm >= 0) {
            const double m = row[static_cast<std::size_t>(cm)];
            if (std::find(machs.begin(), machs.end(), m) == machs.end()) machs.push_back(m);
        }
    }
    if (alphas.empty()) fail("the table has no rows");
    std::sort(alphas.begin(), alphas.end());
    std::sort(machs.begin(), machs.end());
    const std::size_t nm = std::max<std::size_t>(1, machs.size());
    // Each row fills one cell: fewer rows than cells is an incomplete grid (checked before allocating it).
    if (static_cast<double>(alphas.size()) * static_cast<double>(nm) > static_cast<double>(rows.size()))
        fail("the alpha x Mach grid is incomplete");
    std::vector<double> cl(alphas.size() * nm, nan), cd(alphas.size() * nm, nan), cs;
    if (ccs >= 0) cs.assign(alphas.size() * nm, nan);
    for (const auto& row : rows) {
        const std::size_t i = static_cast<std::size_t>(
            std::find(alphas.begin(), alphas.end(), row[static_cast<std::size_t>(ca)]) - alphas.begin());
        const std::size_t j = cm >= 0
                                  ? static_cast<std::size_t>(std::find(machs.begin(), machs.end(),
                                                                       row[static_cast<std::size_t>(cm)]) -
                                                             machs.begin())
                                  : 0;
        cl[i * nm + j] = row[static_cast<std::size_t>(ccl)];
        cd[i * nm + j] = row[static_cast<std::size_t>(ccd)];
        if (ccs >= 0) cs[i * nm + j] = row[static_cast<std::size_t>(ccs)];
    }
    for (double v : cl)
        if (std::isnan(v)) fail("the alpha x Mach grid is incomplete");
    auto grid = [&](const std::vector<double>& g) {
        json out = json::array();
        for (std::size_t i = 0; i < alphas.size(); ++i) {
            if (cm < 0) {
                out.push_back(g[i]);
                continue;
            }
            json row = json::array();
            for (std::size_t j = 0; j < nm; ++j) row.push_back(g[i * nm + j]);
            out.push_back(row);
        }
        return out;
    };
    json t = {{"model", "table"}, {"alpha_deg", alphas}, {"cl", grid(cl)}, {"cd", grid(cd)}};
    if (cm >= 0) t["mach"] = machs;
    if (ccs >= 0) t["cs"] = grid(cs);
    if (r.has("angle_of_attack_deg")) t["angle_of_attack_deg"] = r.raw("angle_of_attack_deg");
    return t;
}

AeroTable read_aero_table(const Reader& r, json& norm) {
    // Inline: {"alpha_deg": [...], "mach": [...] (optional), "cl": [[...]] or [...], "cd": ..., "cs": ...}
    // or {"file": "path.csv"}, read into the inline form.
    if (r.has("file")) {
        r.allow_only({"model", "file", "angle_of_attack_deg"});
        const json inline_table = aero_table_from_file(r);
        norm["source_file"] = r.string("file");
        return read_aero_table(r.reader(inline_table, r.path()), norm);
    }
    AeroTable t;
    r.allow_only({"model", "alpha_deg", "mach", "cl", "cd", "cs", "angle_of_attack_deg", "source_file"});
    if (r.has("source_file") && !norm.contains("source_file")) norm["source_file"] = r.string("source_file");
    for (double a : r.numbers("alpha_deg", 1, Range::closed(-180.0, 180.0))) t.alpha_rad.push_back(a * deg);
    if (r.has("mach")) t.mach = r.numbers("mach", 1, Range::non_negative());
    const std::size_t na = t.alpha_rad.size(), nm = std::max<std::size_t>(1, t.mach.size());
    auto grid = [&](const std::string& key, bool required) {
        std::vector<double> g;
        if (!r.has(key)) {
            if (required) r.fail(key, "missing required key '" + r.field(key) + "'");
            return g;
        }
        const json& v = r.raw(key);
        if (!v.is_array() || v.size() != na)
            r.fail(key, "'" + r.field(key) + "' must have one entry per angle of attack (" +
                            std::to_string(na) + ")");
        for (std::size_t i = 0; i < na; ++i) {
            if (nm == 1 && v[i].is_number()) {
                g.push_back(v[i].get<double>());
                continue;
            }
            if (!v[i].is_array() || v[i].size() != nm)
                r.fail(key, "'" + r.field(key) + "[" + std::to_string(i) +
                                "]' must have one value per Mach number (" + std::to_string(nm) + ")");
            for (const auto& x : v[i]) {
                if (!x.is_number() || !std::isfinite(x.get<double>()))
                    r.fail(key, "'" + r.field(key) + "' must hold finite numbers");
                g.push_back(x.get<double>());
            }
        }
        return g;
    };
    t.cl = grid("cl", true);
    t.cd = grid("cd", true);
    t.cs = grid("cs", false);
    norm["alpha_deg"] = r.raw("alpha_deg");
    if (!t.mach.empty()) norm["mach"] = t.mach;
    norm["cl"] = r.raw("cl");
    norm["cd"] = r.raw("cd");
    if (!t.cs.empty()) norm["cs"] = r.raw("cs");
    return t;
}

VehicleSettings read_vehicle(const Reader& spec, json& norm, std::optional<double>& alpha_from_model) {
    const Reader r = spec.object("vehicle");
    r.allow_only({"mass_kg", "reference_area_m2", "reference_area_scale", "nose_radius_m", "aerodynamics",
                  "cl_scale", "cd_scale"});
    VehicleSettings v;
    // Physical ranges, wide enough for any probe (a mass of 5e-324 kg or an area of 1e308 m^2
    // would spin for ever).
    v.mass_kg = r.number("mass_kg", Range::closed(1e-3, 1e9));
    const double scale = r.number("reference_area_scale", 1.0, Range::closed(1e-3, 1e3));
    v.nose_radius_m = r.number("nose_radius_m", 1.0, Range::closed(1e-4, 1e3));
    v.cl_scale = r.number("cl_scale", 1.0, {0.0, 100.0, false, true});
    v.cd_scale = r.number("cd_scale", 1.0, {0.0, 100.0, false, true});
    const Reader a = r.object("aerodynamics");
    const std::string model = a.choice("model", "constant", {"constant", "table", "waverider"});
    json an = {{"model", model}};
    std::optional<double> default_area;
    if (model == "constant") {
        a.allow_only({"model", "cl", "cd", "cs"});
        const double cl = a.number("cl", Range::closed(-10.0, 10.0));
        const double cd = a.number("cd", Range::closed(0.0, 10.0));
        const double cs = a.number("cs", 0.0, Range::closed(-10.0, 10.0));
        v.aerodynamics = ConstantAerodynamicsSettings{cl, cd, cs};
        an["cl"] = cl;
        an["cd"] = cd;
        an["cs"] = cs;
    } else if (model == "table") {
        TableAerodynamicsSettings t{read_aero_table(a, an)};
        try {
            alpha_from_model = table_alpha_at_max_lift_to_drag_rad(t.table);
        } catch (const std::invalid_argument& e) {
            throw ValidationError(a.path(), e.what());
        }
        v.aerodynamics = std::move(t);
    } else {
        // The panel-method waverider of chapter 4 (built when the pass runs, once per geometry,
        // and cached); its "angle_of_attack" (max L/D by default) is the default of
        // control.angle_of_attack_deg and its planform area (Eq. 4.5) the default reference area.
        // The maximum-L/D angle is refined on the panel method, so it is known only once the
        // model is built: read here as NaN, "the model's angle, not yet known" (control_spec.hpp).
        WaveriderAerodynamicsRead w =
            read_waverider_aerodynamics(r.raw("aerodynamics"), a.path(), r.context());
        alpha_from_model = w.alpha_is_max_ld ? nan : w.alpha_deg * deg;
        default_area = w.reference_area_m2;
        v.aerodynamics = std::move(w.model);
        // Keep the inputs of the normalised object (it also reports outputs such as the area), so
        // that the normalised spec validates again as it is.
        an = json::object();
        for (const char* k : {"model", "geometry", "angle_of_attack", "grids", "mesh", "continuum",
                              "free_molecular", "bridging_log10_offset", "databases"})
            if (w.normalized.contains(k)) an[k] = std::move(w.normalized[k]);
    }
    const double area = default_area ? r.number("reference_area_m2", *default_area, Range::closed(1e-6, 1e6))
                                     : r.number("reference_area_m2", Range::closed(1e-6, 1e6));
    v.reference_area_m2 = area * scale;
    json& vn = norm["vehicle"];
    vn = {{"mass_kg", v.mass_kg},          {"reference_area_m2", area},
          {"reference_area_scale", scale}, {"nose_radius_m", v.nose_radius_m},
          {"cl_scale", v.cl_scale},        {"cd_scale", v.cd_scale}};
    // Moved in, not listed above: a brace list copies its elements, and the waverider's grids are
    // most of a normalised spec.
    vn["aerodynamics"] = std::move(an);
    return v;
}

AtmosphereSettings read_atmosphere(const Reader& spec, const BodyConstants& body, json& norm) {
    AtmosphereSettings as;
    as.gas = gas_properties(body.composition, body.ratio_of_specific_heats);
    as.exponential = body.atmosphere;
    const std::string default_model = body.has_atmosphere ? "exponential" : "none";
    json an;
    static const json empty = json::object();
    {
        const Reader r =
            spec.reader(spec.has("atmosphere") ? spec.raw("atmosphere") : empty, spec.field("atmosphere"));
        const std::string model = r.choice("model", default_model, {"none", "exponential", "tabulated"});
        an["model"] = model;
        as.density_scale = r.number("density_scale", 1.0, Range::positive());
        if (model == "none") {
            r.allow_only({"model", "density_scale"});
            as.model = AtmosphereSettings::Model::none;
        } else if (model == "exponential") {
            r.allow_only({"model", "rho0_kg_m3", "h0_m", "scale_height_m", "temperature_k", "density_scale"});
            as.model = AtmosphereSettings::Model::exponential;
            if (!body.has_atmosphere && !(r.has("rho0_kg_m3") && r.has("scale_height_m")))
                r.fail("model",
                       body.name +
                           " has no built-in atmosphere; give rho0_kg_m3, scale_height_m and temperature_k");
            as.exponential.rho0_kg_m3 =
                r.number("rho0_kg_m3", as.exponential.rho0_kg_m3, Range::non_negative());
            as.exponential.h0_m = r.number("h0_m", as.exponential.h0_m, Range::closed(-1e8, 1e8));
            as.exponential.scale_height_m =
                r.number("scale_height_m", as.exponential.scale_height_m, Range::positive());
            as.exponential.temperature_k = r.number(
                "temperature_k", as.exponential.temperature_k > 0 ? as.exponential.temperature_k : 200.0,
                Range::positive());
            an["rho0_kg_m3"] = as.exponential.rho0_kg_m3;
            an["h0_m"] = as.exponential.h0_m;
            an["scale_height_m"] = as.exponential.scale_height_m;
            an["temperature_k"] = as.exponential.temperature_k;
        } else {
            // {"model": "tabulated", "file": "x.csv"} or inline "altitude_m", "density_kg_m3",
            // "temperature_k", optional "pressure_pa" arrays.
            r.allow_only({"model", "file", "source_file", "altitude_m", "density_kg_m3", "temperature_k",
                          "pressure_pa", "density_scale"});
            as.model = AtmosphereSettings::Model::tabulated;
            if (r.has("file")) {
                // Read under the caller's file policy; the normalised spec keeps the table inline.
                const std::string path = r.string("file");
                try {
                    as.table = parse_tabulated_atmosphere_csv(read_spec_file(
                        r.context().files, path, r.field("file"),
                        "the table inline (altitude_m, density_kg_m3, temperature_k, pressure_pa)"));
                } catch (const std::invalid_argument& e) {
                    r.fail("file", "'" + r.field("file") + "': " + e.what());
                }
                an["source_file"] = path;
                an["altitude_m"] = as.table.altitude_m;
                an["density_kg_m3"] = as.table.density_kg_m3;
                an["temperature_k"] = as.table.temperature_k;
                if (!as.table.pressure_pa.empty()) an["pressure_pa"] = as.table.pressure_pa;
            } else {
                if (r.has("source_file")) an["source_file"] = r.string("source_file");
                as.table.altitude_m = r.numbers("altitude_m", 2);
                as.table.density_kg_m3 = r.numbers("density_kg_m3", 2, Range::positive());
                as.table.temperature_k = r.numbers("temperature_k", 2, Range::positive());
                if (r.has("pressure_pa"))
                    as.table.pressure_pa = r.numbers("pressure_pa", 2, Range::positive());
                an["altitude_m"] = as.table.altitude_m;
                an["density_kg_m3"] = as.table.density_kg_m3;
                an["temperature_k"] = as.table.temperature_k;
                if (!as.table.pressure_pa.empty()) an["pressure_pa"] = as.table.pressure_pa;
            }
        }
        an["density_scale"] = as.density_scale;
    }
    norm["atmosphere"] = an;
    try {
        check_atmosphere_settings(as);
        return as;
    } catch (const std::invalid_argument& e) {
        throw ValidationError(spec.field("atmosphere"), e.what());
    }
}

}  // namespace

const aga::ephemeris::Ephemeris& builtin_ephemeris() {
    static const aga::ephemeris::Ephemeris eph = aga::ephemeris::Ephemeris::builtin();
    return eph;
}

namespace {

// The Sun relative to the body from the ephemeris at the epoch, rotated into the planetocentric
// inertial frame (Z spin axis, X prime meridian at the epoch); core expands it over the pass
// (taylor_third_body). Throws what the ephemeris throws.
ThirdBody sun_from_ephemeris(const aga::ephemeris::Ephemeris& eph, aga::ephemeris::EphemerisMode mode,
                             const BodyConstants& body, double epoch_tdb_s, std::string& source) {
    const aga::ephemeris::SourcedState st = eph.state(10, body.naif_id, epoch_tdb_s, 1, mode);
    const Mat3 c_pi = eph.body_equator_inertial(body.naif_id, epoch_tdb_s);
    TaylorThirdBodySettings sun_settings;
    sun_settings.name = "Sun";
    sun_settings.mu_m3_s2 = builtin_body("Sun")->mu_m3_s2;
    sun_settings.central_mu_m3_s2 = body.mu_m3_s2;
    sun_settings.position_m = c_pi * st.position_m();
    sun_settings.velocity_mps = c_pi * st.velocity_mps();
    source = st.source;
    return taylor_third_body(sun_settings);
}

const aga::ephemeris::Ephemeris& ephemeris_of(const std::string& choice, const ValidationContext& ctx) {
    return (choice != "builtin" && ctx.ephemeris) ? *ctx.ephemeris : builtin_ephemeris();
}

aga::ephemeris::EphemerisMode ephemeris_mode_of(const std::string& choice) {
    return choice == "builtin" ? aga::ephemeris::EphemerisMode::builtin
                               : aga::ephemeris::EphemerisMode::automatic;
}

// spec.perturbations into out.settings.perturbations (J2; the Sun fixed or from the ephemeris at
// the epoch, expanded by core over the pass), its normalised form into norm["perturbations"].
void read_perturbations(const Reader& r, const aga::ephemeris::Ephemeris& eph,
                        aga::ephemeris::EphemerisMode eph_mode, SimulateSpec& out, json& norm) {
    bool j2 = true, sun = false;
    json pn = json::object();
    if (auto p = r.optional_object("perturbations")) {
        p->allow_only({"j2", "sun", "sun_position_m"});
        j2 = p->boolean("j2", true);
        sun = p->boolean("sun", false);
        if (sun) {
            const double mu_sun = builtin_body("Sun")->mu_m3_s2;
            if (p->has("sun_position_m")) {
                const auto pos = p->numbers("sun_position_m", 3);
                if (pos.size() != 3)
                    p->fail("sun_position_m", "'" + p->field("sun_position_m") + "' must have 3 components");
                const Vec3 sun_pos(pos[0], pos[1], pos[2]);
                if (sun_pos.norm() < 1e9)
                    p->fail("sun_position_m", "'" + p->field("sun_position_m") + "' is closer than 1e9 m");
                out.settings.perturbations.third_bodies.push_back(fixed_third_body("Sun", mu_sun, sun_pos));
                pn["sun_position_m"] = pos;
            } else {
                if (out.settings.body.name == "Sun")
                    p->fail("sun", "the Sun cannot perturb a pass around itself");
                try {
                    out.settings.perturbations.third_bodies.push_back(sun_from_ephemeris(
                        eph, eph_mode, out.settings.body, out.epoch_tdb_s, out.ephemeris_source));
                } catch (const std::exception& ex) {
                    p->fail("sun", std::string("the Sun's position is not available: ") + ex.what());
                }
                out.sun_from_ephemeris = out.settings.perturbations.third_bodies.size() - 1;
            }
        }
    }
    out.settings.perturbations.j2 = j2;
    pn["j2"] = j2;
    pn["sun"] = sun;
    norm["perturbations"] = pn;
}

}  // namespace

State read_initial_state_at(const json& parent, const std::string& path, const BodyConstants& body,
                            const ValidationContext& ctx) {
    const Reader r(parent, path, ctx);
    json norm = json::object();
    return read_initial_state(r, body, norm);
}

SpecReads& spec_reads() {
    static SpecReads reads;
    return reads;
}

SimulateSpec read_simulate_spec(const json& spec, const ValidationContext& ctx, const std::string& path,
                                bool require_control) {
    spec_reads().simulate.fetch_add(1, std::memory_order_relaxed);
    const aga::ephemeris::Ephemeris* loaded = ctx.ephemeris;
    const Reader r(spec, path, ctx);
    r.allow_only({"body", "epoch", "ephemeris", "initial_state", "vehicle", "atmosphere", "perturbations",
                  "heating", "control", "integrator"});
    const std::string eph_choice = r.choice("ephemeris", "auto", {"auto", "builtin", "kernels"});
    if (eph_choice == "kernels" && !(loaded && loaded->has_spk()))
        r.fail("ephemeris",
               "'" + r.field("ephemeris") +
                   "' = 'kernels' but no SPK kernels are loaded (start agad or aga with --kernels PATH)");
    const aga::ephemeris::Ephemeris& eph = ephemeris_of(eph_choice, ctx);
    const auto eph_mode = ephemeris_mode_of(eph_choice);
    SimulateSpec out;
    json& norm = out.normalized;
    norm = json::object();
    SimulationSettings& s = out.settings;
    s.body = read_body(r, norm);
    out.body_name = s.body.name;
    out.epoch_tdb_s = read_epoch(r, out.epoch, eph);
    norm["epoch"] = spec.contains("epoch") ? spec["epoch"] : json("2000-01-01T12:00:00 TDB");
    norm["ephemeris"] = eph_choice;
    s.initial_state = read_initial_state(r, s.body, norm);
    std::optional<double> alpha_from_model;
    s.vehicle = read_vehicle(r, norm, alpha_from_model);
    s.atmosphere = read_atmosphere(r, s.body, norm);

    read_perturbations(r, eph, eph_mode, out, norm);

    // Heating: k_c from the composition unless given, radiative correlation from the body.
    {
        s.heating.convective_coefficient = convective_coefficient_from_k(sutton_graves_k(s.body.composition));
        s.heating.radiative = s.body.radiative;
        // convention: "seed" (Eq. 4.20, stagnation pressure rho V^2 / 2) or "standard" (Sutton and
        // Graves 1971, p_s = rho V^2, sqrt(2) higher); radiative_table: "hold" (the seed's) or
        // "extrapolate" above Table 4.3; leading_edge_radius_m: a second stagnation radius.
        std::string convention = "seed", table = "hold";
        if (auto h = r.optional_object("heating")) {
            h->allow_only({"convective_coefficient", "radiative", "convention", "radiative_table",
                           "leading_edge_radius_m"});
            convention = h->choice("convention", "seed", {"seed", "standard"});
            if (convention == "standard") {
                s.heating.convective_coefficient =
                    standard_convective_coefficient_from_k(sutton_graves_k(s.body.composition));
                // A normalised spec carries the implied coefficient back: accept it, refuse any other.
                if (h->has("convective_coefficient") &&
                    std::abs(h->number("convective_coefficient") - s.heating.convective_coefficient) >
                        1e-12 * s.heating.convective_coefficient)
                    h->fail("convention", "'" + h->field("convention") +
                                              "' = \"standard\" sets the convective coefficient; do not give "
                                              "convective_coefficient too");
            }
            table = h->choice("radiative_table", "hold", {"hold", "extrapolate"});
            s.heating.extrapolate_radiative_table = table == "extrapolate";
            s.heating.leading_edge_radius_m = h->number("leading_edge_radius_m", 0.0, Range::non_negative());
            s.heating.convective_coefficient =
                h->number("convective_coefficient", s.heating.convective_coefficient, Range::non_negative());
            const std::string rad =
                h->choice("radiative", "auto", {"auto", "none", "earth", "mars", "venus", "jupiter"});
            if (rad == "none")
                s.heating.radiative = RadiativeModel::none;
            else if (rad == "earth")
                s.heating.radiative = RadiativeModel::earth;
            else if (rad == "mars")
                s.heating.radiative = RadiativeModel::mars;
            else if (rad == "venus")
                s.heating.radiative = RadiativeModel::venus;
            else if (rad == "jupiter")
                s.heating.radiative = RadiativeModel::jupiter;
        }
        static const char* names[] = {"none", "earth", "mars", "venus", "jupiter"};
        norm["heating"] = {{"convective_coefficient", s.heating.convective_coefficient},
                           {"radiative", names[static_cast<int>(s.heating.radiative)]},
                           {"convention", convention},
                           {"radiative_table", table},
                           {"leading_edge_radius_m", s.heating.leading_edge_radius_m}};
    }

    // Control (api/src/control_spec.cpp).
    read_control(r, s, alpha_from_model, out.control, norm, require_control);
    out.alpha_from_model = alpha_from_model;
    if (spec.contains("control")) out.control_source = spec["control"];

    // Integrator.
    {
        IntegratorSettings& is = s.integrator;
        // The defaults are core's (simulator.hpp, IntegratorSettings), written there only.
        const IntegratorSettings defaults;
        json in = json::object();
        if (auto ir = r.optional_object("integrator")) {
            ir->allow_only({"method", "tolerance", "guidance_interval_s", "output_interval_s", "max_time_s",
                            "initial_step_s", "steps"});
            // The default by evidence (docs/performance.md): RKF4(5); "rkf78" is the seed's.
            const std::string m = ir->choice("method", integrator_method_name(defaults.method),
                                             {"rkf45", "rkf56", "rkf78", "rk87dp"});
            is.method = *integrator_method_from_name(m);
            // Free steps where the command cannot change the motion (simulator.hpp,
            // StepMode); "guidance_instants" is the seed's scheme, every step ending on each instant.
            const std::string steps = defaults.steps == StepMode::free ? "free" : "guidance_instants";
            is.steps = ir->choice("steps", steps, {"free", "guidance_instants"}) == "free"
                           ? StepMode::free
                           : StepMode::guidance_instants;
            const double tol =
                ir->number("tolerance", defaults.tolerance.relative, Range::closed(1e-15, 1e-3));
            is.tolerance = {tol, tol};
            // A guidance interval of 1e-9 s made a pass of billions of steps: 1 ms is the least.
            is.guidance_interval_s =
                ir->number("guidance_interval_s", defaults.guidance_interval_s, Range::closed(1e-3, 1e6));
            is.output_interval_s =
                ir->number("output_interval_s", defaults.output_interval_s, Range::closed(1e-3, 1e6));
            is.max_time_s = ir->number("max_time_s", defaults.max_time_s, Range{0.0, 1e8, false, true});
            is.initial_step_s =
                ir->number("initial_step_s", std::min(defaults.initial_step_s, is.guidance_interval_s),
                           Range::closed(1e-6, 1e6));
            const double points = is.max_time_s / is.output_interval_s + 2.0;
            check_limit(*ir, "output_interval_s", points,
                        static_cast<double>(r.context().limits.max_trajectory_points),
                        "trajectory points max_time_s / output_interval_s; agad --max-trajectory-points");
            if (points > static_cast<double>(max_trajectory_points))
                ir->fail("output_interval_s",
                         "max_time_s / output_interval_s gives " + std::to_string(static_cast<long>(points)) +
                             " trajectory points, more than the limit of " +
                             std::to_string(max_trajectory_points) + "; raise output_interval_s");
        }
        in = {{"method", integrator_method_name(is.method)},
              {"tolerance", is.tolerance.relative},
              {"guidance_interval_s", is.guidance_interval_s},
              {"output_interval_s", is.output_interval_s},
              {"max_time_s", is.max_time_s},
              {"initial_step_s", is.initial_step_s},
              {"steps", is.steps == StepMode::free ? "free" : "guidance_instants"}};
        norm["integrator"] = in;
    }
    return out;
}

PassModels build_pass_models(const SimulateSpec& spec, const std::function<void(double)>& progress) {
    PassModels m;
    try {
        m.atmosphere = build_atmosphere(spec.settings.atmosphere);
    } catch (const std::invalid_argument& e) {
        throw ValidationError("spec.atmosphere", e.what());
    }
    const AerodynamicsSettings& a = spec.settings.vehicle.aerodynamics;
    if (const auto* w = std::get_if<aero::WaveriderModelSettings>(&a)) {
        m.aerodynamics = build_waverider(*w, "spec.vehicle.aerodynamics", progress);
        return m;
    }
    try {
        m.aerodynamics = build_aerodynamics(a);
    } catch (const std::invalid_argument& e) {
        throw ValidationError("spec.vehicle.aerodynamics", e.what());
    }
    return m;
}

PreparedPass prepare_pass(const SimulateSpec& spec, const ValidationContext& ctx,
                          const std::function<void(double)>& progress) {
    PreparedPass p;
    p.models = build_pass_models(spec, progress);
    p.spec = complete_control(spec, p.models, ctx);
    return p;
}

SimulateSpec simulate_spec_at(const SimulateSpec& base, double epoch_tdb_s, const State& state,
                              const std::string& ephemeris_choice, const ValidationContext& ctx) {
    SimulateSpec s = base;
    s.epoch_tdb_s = epoch_tdb_s;
    s.epoch = std::to_string(epoch_tdb_s);  // as read_epoch writes a number
    s.settings.initial_state = state;
    s.normalized["epoch"] = epoch_tdb_s;
    s.normalized["ephemeris"] = ephemeris_choice;
    s.normalized["initial_state"] = {{"position_m", {state[0], state[1], state[2]}},
                                     {"velocity_mps", {state[3], state[4], state[5]}}};
    s.ephemeris_source.clear();
    if (s.sun_from_ephemeris) {
        auto& bodies = s.settings.perturbations.third_bodies;
        if (*s.sun_from_ephemeris >= bodies.size())
            throw std::logic_error("simulate_spec_at: the Sun's place among the third bodies is lost");
        try {
            bodies[*s.sun_from_ephemeris] =
                sun_from_ephemeris(ephemeris_of(ephemeris_choice, ctx), ephemeris_mode_of(ephemeris_choice),
                                   s.settings.body, epoch_tdb_s, s.ephemeris_source);
        } catch (const std::exception& ex) {
            throw ValidationError("spec.perturbations.sun",
                                  std::string("the Sun's position is not available: ") + ex.what());
        }
    }
    return s;
}

namespace {

std::string with_digits(double v, int digits) {
    std::ostringstream os;
    os.precision(digits);
    os << v;
    return os.str();
}

}  // namespace

std::vector<Warning> entry_warnings(const SimulateSpec& spec, bool flyby) {
    std::vector<Warning> out;
    const SimulationSettings& s = spec.settings;
    const json& st = spec.normalized.contains("initial_state") ? spec.normalized["initial_state"] : json();
    const bool flight = st.is_object() && st.contains("altitude_m");
    const auto field = [&](const char* flight_key, const char* state_key) {
        return std::string("spec.initial_state.") + (flight ? flight_key : state_key);
    };
    const FlightParameters fp =
        flight_parameters(s.initial_state, 0.0, s.body.rotation_rate_rad_s, s.body.radius_m);
    const double r = s.initial_state.head<3>().norm(), v = s.initial_state.tail<3>().norm();
    const double mu = s.body.mu_m3_s2;
    // Where an entry starts the air barely acts: the dynamic pressure at an entry interface is a
    // few pascals (Mars at 162.6 km and 10.3 km/s: 0.4 Pa; Earth at 120 km and 11 km/s: ~1 Pa).
    // 100 Pa is 0.1 g of drag already for a ballistic coefficient of 100 kg/m^2.
    {
        // The density from the atmosphere's settings (a closed form or a table look-up).
        const double q = 0.5 * make_atmosphere(s.atmosphere)->density(std::max(0.0, fp.altitude_m)) *
                         fp.speed_mps * fp.speed_mps;
        if (fp.altitude_m >= 0.0 && q > 100.0)
            out.push_back({"entry_in_lower_atmosphere", field("altitude_m", "position_m"),
                           "the pass starts at " + with_digits(fp.altitude_m / 1e3, 4) +
                               " km altitude, where the " + "dynamic pressure is already " +
                               with_digits(q, 3) +
                               " Pa (an entry interface is where it is a few Pa); altitude_m is in metres"});
    }
    const double v_circular = std::sqrt(mu / r), v_escape = std::sqrt(2.0 * mu / r);
    if (v < v_circular)
        out.push_back({"speed_below_circular", field("velocity_mps", "velocity_mps"),
                       "the speed (" + with_digits(fp.speed_mps, 4) + " m/s relative to the atmosphere, " +
                           with_digits(v, 4) + " m/s inertial) is below the circular speed there (" +
                           with_digits(v_circular, 4) +
                           " m/s): the vehicle falls; velocity_mps is in metres " + "per second"});
    else if (flyby && v < v_escape)
        out.push_back({"speed_below_escape", field("velocity_mps", "velocity_mps"),
                       "the speed, " + with_digits(v, 4) +
                           " m/s inertial, is below the escape speed there (" + with_digits(v_escape, 4) +
                           " m/s): there is no incoming hyperbola to assist"});
    if (fp.flight_path_angle_rad > 0.0)
        out.push_back({"flight_path_angle_positive", field("flight_path_angle_deg", "velocity_mps"),
                       "the pass starts climbing (flight-path angle " +
                           with_digits(fp.flight_path_angle_rad / deg, 4) +
                           " deg relative to the atmosphere): an entry's angle is negative"});
    return out;
}

std::vector<Warning> outcome_warnings(const PassSummary& s, const SimulateSpec& spec,
                                      const std::string& pass) {
    std::vector<Warning> out;
    const std::string of = pass.empty() ? "the pass" : "the " + pass + " pass";
    if (s.exit_reason == ExitReason::time_limit)
        out.push_back({"time_limit", "spec.integrator.max_time_s",
                       of + " ran to integrator.max_time_s (" +
                           with_digits(spec.settings.integrator.max_time_s, 6) +
                           " s) without leaving the atmosphere, landing or being captured: its end values " +
                           "describe the state at that time"});
    if (s.max_radiative_above_table_w_m2 > 0.01 * s.max_heat_flux_w_m2)
        out.push_back({"radiative_table_exceeded", "spec.heating.radiative_table",
                       of +
                           " met airspeeds beyond the radiative correlation's table (the seed's Table 4.3) " +
                           "with up to " + with_digits(s.max_radiative_above_table_w_m2 * 1e-4, 3) +
                           " W/cm^2 " + "of radiative heat flux there, " +
                           (spec.settings.heating.extrapolate_radiative_table ? "extrapolated"
                                                                              : "held at the table's end") +
                           " (heating.radiative_table)"});
    return out;
}

std::string pass_outcome(const PassSummary& s) {
    switch (s.exit_reason) {
        case ExitReason::impact:
            return "impact";
        case ExitReason::captured:
            return "captured";
        case ExitReason::time_limit:
            return "time_limit";
        case ExitReason::cancelled:
            return "cancelled";
        case ExitReason::step_size_collapsed:
            return "step_size_collapsed";
        case ExitReason::exited_atmosphere:
        case ExitReason::step_limit:
            break;
    }
    // Out of the atmosphere but bound to the body (no V-infinity): an aerocapture, not a flyby.
    return s.trapped_in_atmosphere || !std::isfinite(s.conic_out.v_inf_mps) ? "captured" : "flyby";
}

json summary_json(const PassSummary& s, const std::string& body_name) {
    // After an impact or a capture there is no outgoing asymptote: V-infinity out and the bending
    // between the asymptotes are null (docs/api.md), not the values of the last state's
    // osculating conic (which are kept, as the conic's elements, in eccentricity_out,
    // inclination_out_deg and raan_out_deg). A pass stopped by the time limit keeps them: its last
    // state may well be on its way out on a hyperbola (its warning says where it stopped).
    const std::string outcome = pass_outcome(s);
    const bool left = outcome != "impact" && outcome != "captured";
    const auto out = [left](double v) { return left ? finite_or_null(v) : json(nullptr); };
    return {
        {"outcome", pass_outcome(s)},
        {"body", body_name},
        {"exit_reason", exit_reason_name(s.exit_reason)},
        {"duration_s", s.duration_s},
        {"velocity_bending_deg", out(s.velocity_bending_rad / deg)},
        {"atmospheric_bending_deg", finite_or_null(s.atmospheric_bending_rad / deg)},
        {"v_inf_in_mps", finite_or_null(s.conic_in.v_inf_mps)},
        {"v_inf_out_mps", out(s.conic_out.v_inf_mps)},
        {"v_inf_in_at_infinity_mps", finite_or_null(s.v_inf_in_at_infinity_mps)},
        {"v_inf_out_at_infinity_mps", out(s.v_inf_out_at_infinity_mps)},
        {"eccentricity_in", finite_or_null(s.conic_in.eccentricity)},
        {"eccentricity_out", finite_or_null(s.conic_out.eccentricity)},
        {"inclination_in_deg", finite_or_null(s.conic_in.inclination_rad / deg)},
        {"inclination_out_deg", finite_or_null(s.conic_out.inclination_rad / deg)},
        {"raan_in_deg", finite_or_null(s.conic_in.raan_rad / deg)},
        {"raan_out_deg", finite_or_null(s.conic_out.raan_rad / deg)},
        {"max_g_load", s.max_g_load},
        {"max_heat_flux_w_cm2", s.max_heat_flux_w_m2 * 1e-4},
        {"max_convective_heat_flux_w_cm2", s.max_convective_w_m2 * 1e-4},
        {"max_radiative_heat_flux_w_cm2", s.max_radiative_w_m2 * 1e-4},
        {"heat_load_j_cm2", s.heat_load_j_m2 * 1e-4},
        {"max_leading_edge_heat_flux_w_cm2", s.max_leading_edge_heat_flux_w_m2 * 1e-4},
        {"leading_edge_heat_load_j_cm2", s.leading_edge_heat_load_j_m2 * 1e-4},
        {"max_radiative_above_table_w_cm2", s.max_radiative_above_table_w_m2 * 1e-4},
        // The radiative table was used beyond its range where it mattered: at >= 1 % of the peak.
        {"radiative_table_exceeded", s.max_radiative_above_table_w_m2 > 0.01 * s.max_heat_flux_w_m2},
        {"min_altitude_m", s.min_altitude_m},
        {"trapped_in_atmosphere", s.trapped_in_atmosphere},
        {"function_evaluations", s.function_evaluations},
        {"steps", s.steps},
        {"rejected_steps", s.rejected_steps},
    };
}

json trajectory_info(const SimulateSpec& spec, const std::vector<std::string>& passes) {
    return {{"frame", "planetocentric_inertial"},
            {"frame_description", "origin at the centre of " + spec.body_name +
                                      ", Z along its spin axis, X toward its prime meridian at the epoch; "
                                      "latitude and longitude are body-fixed"},
            {"epoch", spec.normalized.value("epoch", json("2000-01-01T12:00:00 TDB"))},
            {"epoch_tdb_s", spec.epoch_tdb_s},
            {"time_zero", "time_s = 0 is the epoch"},
            {"passes", passes}};
}

TrajectoryTable trajectory_table(const std::vector<Sample>& samples) {
    TrajectoryTable t;
    t.columns = {"time_s",
                 "x_m",
                 "y_m",
                 "z_m",
                 "vx_mps",
                 "vy_mps",
                 "vz_mps",
                 "altitude_m",
                 "latitude_deg",
                 "longitude_deg",
                 "airspeed_mps",
                 "flight_path_angle_deg",
                 "heading_deg",
                 "bank_deg",
                 "angle_of_attack_deg",
                 "density_kg_m3",
                 "mach",
                 "cl",
                 "cd",
                 "g_load",
                 "convective_heat_flux_w_cm2",
                 "radiative_heat_flux_w_cm2",
                 "heat_flux_w_cm2",
                 "atmospheric_bending_deg"};
    t.rows.reserve(samples.size());
    for (const auto& s : samples) {
        t.rows.push_back({s.time_s,
                          s.state[0],
                          s.state[1],
                          s.state[2],
                          s.state[3],
                          s.state[4],
                          s.state[5],
                          s.flight.altitude_m,
                          s.flight.latitude_rad / deg,
                          s.flight.longitude_rad / deg,
                          s.flight.speed_mps,
                          s.flight.flight_path_angle_rad / deg,
                          s.flight.heading_rad / deg,
                          s.control.bank_rad / deg,
                          s.control.alpha_rad / deg,
                          s.aero.density_kg_m3,
                          s.aero.mach,
                          s.aero.cl,
                          s.aero.cd,
                          s.aero.g_load,
                          s.aero.convective_w_m2 * 1e-4,
                          s.aero.radiative_w_m2 * 1e-4,
                          (s.aero.convective_w_m2 + s.aero.radiative_w_m2) * 1e-4,
                          s.atmospheric_bending_rad / deg});
    }
    return t;
}

}  // namespace aga::api
