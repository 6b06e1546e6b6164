// The `aerodb` job and the vehicle.aerodynamics "waverider" parser (docs/api.md, `aerodb` and
// `vehicle`; docs/aerodynamics.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "aga/aero/mesh_io.hpp"
#include "aga/aero/panel_methods.hpp"
#include "aga/api/aero_json.hpp"
#include "aga/api/job.hpp"

using aga::api::json;
using aga::api::ValidationError;

namespace {
constexpr double deg = std::numbers::pi / 180.0;

json contract_geometry() {
    return {{"type", "waverider"},    {"width_m", 2.0},        {"length_m", 5.0}, {"n", 0.5},
            {"wedge_angle_deg", 5.0}, {"shock_angle_deg", 9.0}};
}

std::string field_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const ValidationError& e) {
        return e.field() + " | " + e.what();
    }
    return "(no error)";
}

std::string temp_file(const std::string& name, const std::string& text) {
    const auto dir = std::filesystem::path(AGA_BINARY_DIR) / "aero_test_files";
    std::filesystem::create_directories(dir);
    const auto path = dir / name;
    std::ofstream(path) << text;
    return path.string();
}
}  // namespace

TEST(AerodbJob, ContractExample) {
    const json job = {{"type", "aerodb"}, {"spec", {{"geometry", contract_geometry()}}}};
    std::vector<double> progress;
    aga::api::JobContext ctx;
    ctx.progress = [&](double f) { progress.push_back(f); };
    const auto out = aga::api::run_job(job, ctx);
    const json& s = out.result.at("summary");
    EXPECT_NEAR(s.at("reference_area_m2").get<double>(), 6.67, 0.005);  // Table 4.1 / Eq. (4.5)
    EXPECT_NEAR(s.at("volume_m3").get<double>(), 1.17, 0.006);          // Table 4.1
    EXPECT_GE(s.at("panels").get<int>(), 2000);
    EXPECT_TRUE(s.at("watertight").get<bool>());
    EXPECT_GT(s.at("max_lift_to_drag").get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(s.at("mach_at_max_ld").get<double>(), 40.0);
    const double a = s.at("angle_of_attack_at_max_ld_deg").get<double>();
    EXPECT_GT(a, -5.0);
    EXPECT_LT(a, 0.0);
    const json& c = out.result.at("databases").at("continuum");
    EXPECT_EQ(c.at("alpha_deg").size(), 41u);
    EXPECT_EQ(c.at("mach").size(), 20u);
    EXPECT_EQ(c.at("cl").size(), 41u);
    EXPECT_EQ(c.at("cl")[0].size(), 20u);
    EXPECT_EQ(out.result.at("databases").at("free_molecular").at("axis"), "speed_ratio");
    EXPECT_EQ(out.result.at("spec").at("geometry").at("shock_angle_deg"), 9.0);
    ASSERT_FALSE(progress.empty());
    EXPECT_DOUBLE_EQ(progress.back(), 1.0);
    for (std::size_t i = 1; i < progress.size(); ++i) EXPECT_GE(progress[i], progress[i - 1]);
    std::printf(
        "aerodb contract example: S_ref %.4f m^2, V %.4f m^3, L/D max %.4f at %.3f deg, %d panels, %.3f s\n",
        s["reference_area_m2"].get<double>(), s["volume_m3"].get<double>(),
        s["max_lift_to_drag"].get<double>(), a, s["panels"].get<int>(), s["wall_s"].get<double>());

    // The same geometry again is served from the cache, and so is the vehicle parser.
    const auto again = aga::api::run_job(job);
    EXPECT_TRUE(again.result["summary"]["cached"].get<bool>());
    const auto v = aga::api::parse_waverider_aerodynamics(
        {{"model", "waverider"}, {"geometry", contract_geometry()}, {"angle_of_attack", "max_ld"}},
        "spec.vehicle.aerodynamics", {});
    EXPECT_NEAR(v.alpha_rad / deg, a, 1e-9);
    EXPECT_TRUE(v.alpha_is_max_ld);
    EXPECT_NEAR(v.reference_area_m2, 20.0 / 3.0, 1e-12);
    EXPECT_EQ(v.model->alpha_at_max_lift_to_drag_rad().value(), v.alpha_rad);
    const auto v2 = aga::api::parse_waverider_aerodynamics(
        {{"model", "waverider"}, {"geometry", contract_geometry()}}, "spec.vehicle.aerodynamics", {});
    EXPECT_EQ(v.model.get(), v2.model.get());
}

TEST(AerodbJob, OutputsFiles) {
    json spec = {{"geometry", contract_geometry()},
                 {"grids", {{"alpha_deg", {-2, 0, 2, 4}}, {"mach", {10, 40}}, {"speed_ratio", {10, 20}}}},
                 {"mesh", {{"streamwise_stations", 10}, {"spanwise_intervals", 8}}},
                 {"outputs", {"csv", "stl", "sparta_surface", "svg"}}};
    const auto out = aga::api::run_job({{"type", "aerodb"}, {"spec", spec}});
    const json& f = out.result.at("files");
    std::istringstream csv(f.at("continuum_csv").get<std::string>());
    const auto db = aga::aero::read_database_csv(csv);
    EXPECT_EQ(db.alpha_rad.size(), 4u);
    std::istringstream surf(f.at("sparta_surface").get<std::string>());
    EXPECT_TRUE(aga::aero::check_watertight(aga::aero::read_sparta_surface(surf)).ok());
    EXPECT_EQ(f.at("mesh_svg").get<std::string>().rfind("<svg", 0), 0u);
    EXPECT_NE(f.at("lift_to_drag_svg").get<std::string>().find("<polyline"), std::string::npos);
    std::istringstream stl(f.at("stl").get<std::string>());
    EXPECT_TRUE(aga::aero::check_watertight(aga::aero::read_stl(stl)).ok());
}

TEST(AerodbJob, InvalidGeometryNamesTheField) {
    auto run_with = [](const std::string& key, const json& value) {
        json g = contract_geometry();
        g[key] = value;
        return field_of([&] { aga::api::validate_job({{"type", "aerodb"}, {"spec", {{"geometry", g}}}}); });
    };
    EXPECT_EQ(run_with("n", 1.5).rfind("spec.geometry.n |", 0), 0u) << run_with("n", 1.5);
    EXPECT_NE(run_with("n", 1.5).find("(0, 1]"), std::string::npos);
    EXPECT_EQ(run_with("n", 0.0).rfind("spec.geometry.n |", 0), 0u);
    EXPECT_EQ(run_with("width_m", -2.0).rfind("spec.geometry.width_m |", 0), 0u);
    EXPECT_EQ(run_with("length_m", 0.0).rfind("spec.geometry.length_m |", 0), 0u);
    EXPECT_EQ(run_with("wedge_angle_deg", 12.0).rfind("spec.geometry.wedge_angle_deg |", 0), 0u);
    EXPECT_EQ(run_with("shock_angle_deg", 50.0).rfind("spec.geometry.shock_angle_deg |", 0), 0u);
    EXPECT_EQ(run_with("shock_angle_deg", "9").rfind("spec.geometry.shock_angle_deg |", 0), 0u);
    EXPECT_EQ(run_with("colour", "red").rfind("spec.geometry.colour |", 0), 0u);
    EXPECT_EQ(field_of([] {
                  aga::api::validate_job(
                      {{"type", "aerodb"},
                       {"spec", {{"geometry", contract_geometry()}, {"grids", {{"mach", {5, 3}}}}}}});
              }).rfind("spec.grids.mach |", 0),
              0u);
    EXPECT_EQ(field_of([] {
                  aga::api::validate_job({{"type", "aerodb"}, {"spec", json::object()}});
              }).rfind("spec.geometry |", 0),
              0u);
    // The vehicle form uses the caller's path.
    const std::string f = field_of([] {
        json g = contract_geometry();
        g["n"] = 2;
        aga::api::validate_waverider_aerodynamics({{"model", "waverider"}, {"geometry", g}},
                                                  "spec.vehicle.aerodynamics", {});
    });
    EXPECT_EQ(f.rfind("spec.vehicle.aerodynamics.geometry.n |", 0), 0u) << f;
    EXPECT_EQ(field_of([] {
                  aga::api::validate_waverider_aerodynamics(
                      {{"model", "waverider"}, {"geometry", contract_geometry()}, {"angle_of_attack", 60}},
                      "a", {});
              }).rfind("a.angle_of_attack |", 0),
              0u);
}

TEST(AerodbJob, DatabaseFilesAndImportedMeshes) {
    // Files are read as `aga run` reads them (local paths); the daemon's policy is tested in
    // tests/api/test_file_policy.cpp and tests/server/test_security.cpp.
    const aga::api::FilePolicy local = aga::api::FilePolicy::local();
    aga::api::ValidationContext vc;
    vc.files = local;
    aga::api::JobContext ctx;
    ctx.files = local;
    // A database file without a 'cd' column.
    const std::string bad_db = temp_file("no_cd.csv", "alpha_deg,mach,cl\n0,10,0.1\n");
    std::string f = field_of([&] {
        aga::api::validate_waverider_aerodynamics({{"model", "waverider"},
                                                   {"geometry", contract_geometry()},
                                                   {"databases", {{"continuum_file", bad_db}}}},
                                                  "a", vc);
    });
    EXPECT_EQ(f.rfind("a.databases.continuum_file |", 0), 0u) << f;
    EXPECT_NE(f.find("'cd'"), std::string::npos) << f;

    // A good continuum file replaces the computed continuum database.
    std::ostringstream csv;
    csv << "alpha_deg,mach,cl,cd\n";
    for (int a = -4; a <= 8; a += 2)
        for (double m : {10.0, 40.0})
            csv << a << ',' << m << ',' << 0.02 * (a + 5) << ',' << 0.01 + 0.001 * a * a << '\n';
    const std::string good_db = temp_file("good.csv", csv.str());
    const auto v = aga::api::parse_waverider_aerodynamics(
        {{"model", "waverider"},
         {"geometry", contract_geometry()},
         {"grids", {{"alpha_deg", {-4, 0, 4, 8}}, {"mach", {10, 40}}, {"speed_ratio", {10, 20}}}},
         {"databases", {{"continuum_file", good_db}}}},
        "a", vc);
    aga::FlowConditions flow;
    flow.mach = 40;
    flow.mean_free_path_m = 0;
    EXPECT_NEAR(v.model->coefficients(2 * deg, 0, flow).cl, 0.14, 1e-12);
    EXPECT_GT(v.alpha_rad, 0.0);  // the file's own optimum: L/D = 0.02 (a + 5) / (0.01 + 0.001 a^2)

    // An imported SPARTA surface with a missing triangle is rejected, naming the path.
    const auto mesh = aga::aero::make_waverider_mesh(aga::aero::table_4_1_configuration(1), {20, 12, 1.6});
    auto holed = mesh;
    holed.triangles.pop_back();
    holed.parts.pop_back();
    std::ostringstream hs;
    aga::aero::write_sparta_surface(hs, holed);
    const std::string holed_path = temp_file("holed.surf", hs.str());
    json geom = {{"type", "mesh"},
                 {"format", "sparta"},
                 {"path", holed_path},
                 {"reference_area_m2", 6.6667},
                 {"length_m", 5.0}};
    f = field_of([&] {
        aga::api::validate_job({{"type", "aerodb"}, {"spec", {{"geometry", geom}}}}, local);
    });
    EXPECT_EQ(f.rfind("spec.geometry.path |", 0), 0u) << f;
    EXPECT_NE(f.find("watertight"), std::string::npos) << f;

    // The intact mesh as STL gives the waverider's numbers (its flat aft faces are found as the base).
    std::ostringstream ss;
    aga::aero::write_stl(ss, mesh);
    geom = {{"type", "mesh"},
            {"path", temp_file("wr.stl", ss.str())},
            {"reference_area_m2", 20.0 / 3.0},
            {"length_m", 5.0}};
    json grids = {{"alpha_deg", {-3, -2, -1, 0, 1, 2}}, {"mach", {40}}, {"speed_ratio", {20}}};
    json mesh_opts = {{"streamwise_stations", 20}, {"spanwise_intervals", 12}};
    const auto a =
        aga::api::run_job({{"type", "aerodb"}, {"spec", {{"geometry", geom}, {"grids", grids}}}}, ctx);
    const auto b = aga::api::run_job(
        {{"type", "aerodb"},
         {"spec", {{"geometry", contract_geometry()}, {"grids", grids}, {"mesh", mesh_opts}}}});
    EXPECT_EQ(a.result["spec"]["geometry"]["format"], "stl");
    EXPECT_NEAR(a.result["summary"]["volume_m3"].get<double>(),
                b.result["summary"]["volume_m3"].get<double>(), 1e-9);
    EXPECT_NEAR(a.result["summary"]["max_lift_to_drag"].get<double>() /
                    b.result["summary"]["max_lift_to_drag"].get<double>(),
                1.0, 1e-3);
}

TEST(AerodbJob, Cancellation) {
    json g = contract_geometry();
    g["n"] = 0.77;  // not in the cache
    aga::api::JobContext ctx;
    int calls = 0;
    ctx.cancelled = [&] { return ++calls > 3; };
    EXPECT_THROW(aga::api::run_job({{"type", "aerodb"}, {"spec", {{"geometry", g}}}}, ctx),
                 aga::api::Cancelled);
    // Nothing half-built was cached.
    EXPECT_FALSE(
        aga::api::run_job(
            {{"type", "aerodb"},
             {"spec",
              {{"geometry", g}, {"grids", {{"alpha_deg", {0, 1}}, {"mach", {40}}, {"speed_ratio", {20}}}}}}})
            .result["summary"]["cached"]
            .get<bool>());
}

TEST(AerodbJob, DsmcDumpsBecomeTheFreeMolecularDatabase) {
    const aga::api::FilePolicy local = aga::api::FilePolicy::local();  // as `aga run` reads files
    aga::api::ValidationContext vc;
    vc.files = local;
    // Synthetic SPARTA output: per-face force per area -q (C_p n + C_t t) from Schaaf-Chambre
    // (Eqs. 4.10-4.11) at s = V / 338.8; imported through databases.free_molecular_dsmc the
    // database must reproduce the panel method at every case.
    namespace ae = aga::aero;
    const auto p = ae::table_4_1_configuration(1);
    const auto mesh = ae::make_waverider_mesh(p, {16, 10, 1.6});
    const auto panels = ae::make_panels(mesh);
    const double s_ref = ae::waverider_planform_area(p);
    std::ostringstream surf;
    ae::write_sparta_surface(surf, mesh);
    json cases = json::array();
    for (double a_deg : {0.0, 10.0})
        for (double v : {4000.0, 8000.0}) {
            const double s = v / 338.8, q = 1e-3 * v;
            const Eigen::Vector3d xa = ae::body_to_aerodynamic(a_deg * deg, 0).row(0).transpose();
            std::ostringstream d;
            d.precision(17);
            d << "ITEM: TIMESTEP\n100\nITEM: NUMBER OF SURFS\n"
              << panels.size() << "\nITEM: SURFS id px py pz shx shy shz\n";
            for (std::size_t i = 0; i < panels.size(); ++i) {
                const double st = panels[i].normal.dot(xa);
                const auto l = ae::schaaf_chambre_load(st, s, {});
                Eigen::Vector3d t = xa - st * panels[i].normal;
                t = t.norm() > 1e-12 ? Eigen::Vector3d(t.normalized()) : Eigen::Vector3d::Zero();
                const Eigen::Vector3d pr = -q * l.cp * panels[i].normal, sh = -q * l.ct * t;
                d << i + 1 << ' ' << pr.x() << ' ' << pr.y() << ' ' << pr.z() << ' ' << sh.x() << ' '
                  << sh.y() << ' ' << sh.z() << '\n';
            }
            const std::string name =
                "dump_" + std::to_string(int(a_deg)) + "_" + std::to_string(int(v)) + ".txt";
            cases.push_back({{"alpha_deg", a_deg},
                             {"velocity_mps", v},
                             {"dynamic_pressure_pa", q},
                             {"dump_file", temp_file(name, d.str())}});
        }
    const json dsmc = {
        {"surface_file", temp_file("dsmc.surf", surf.str())}, {"axis", "velocity_mps"}, {"cases", cases}};
    const json geom = contract_geometry();
    const auto v = aga::api::parse_waverider_aerodynamics(
        {{"model", "waverider"},
         {"geometry", geom},
         {"grids", {{"alpha_deg", {-2, 0, 2, 10}}, {"mach", {40}}, {"speed_ratio", {10}}}},
         {"databases", {{"free_molecular_dsmc", dsmc}}}},
        "a", vc);
    const auto& fm = v.waverider->free_molecular();
    EXPECT_EQ(fm.axis, ae::DatabaseAxis::velocity_mps);
    aga::FlowConditions flow;
    flow.mean_free_path_m = std::numeric_limits<double>::infinity();
    for (double a_deg : {0.0, 10.0})
        for (double vel : {4000.0, 8000.0}) {
            flow.airspeed_mps = vel;
            const auto direct = ae::free_molecular_coefficients(panels, a_deg * deg, 0, vel / 338.8, s_ref);
            const auto got = v.model->coefficients(a_deg * deg, 0, flow);
            EXPECT_NEAR(got.cl, direct.cl, 1e-9);
            EXPECT_NEAR(got.cd, direct.cd, 1e-9);
        }
    // An incomplete grid names the cases.
    json short_cases = dsmc;
    short_cases["cases"].erase(short_cases["cases"].begin());
    const std::string f = field_of([&] {
        aga::api::validate_waverider_aerodynamics({{"model", "waverider"},
                                                   {"geometry", geom},
                                                   {"databases", {{"free_molecular_dsmc", short_cases}}}},
                                                  "a", vc);
    });
    EXPECT_EQ(f.rfind("a.databases.free_molecular_dsmc.cases |", 0), 0u) << f;
}
