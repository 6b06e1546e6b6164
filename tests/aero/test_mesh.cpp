// Geometry verification (docs/aerodynamics.md, "Verification"): Starkey-Lewis waverider
// Eqs. (4.2)-(4.5), Table 4.1, mesh topology for SPARTA (Appendix A) and the area/volume integrals
// against analytic shapes.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>

#include "aga/aero/mesh.hpp"
#include "aga/aero/mesh_io.hpp"
#include "aga/aero/waverider.hpp"

using namespace aga::aero;

namespace {
constexpr double deg = std::numbers::pi / 180.0;
}

TEST(WaveriderGeometry, Table41ReferenceAreaEq45) {
    // Eq. (4.5): w l / (n + 1) = 2 * 5 / 1.5 = 6.67 m^2 for all three configurations.
    for (int c = 1; c <= 3; ++c)
        EXPECT_NEAR(waverider_planform_area(table_4_1_configuration(c)), 6.67, 0.005);
}

TEST(WaveriderGeometry, Table41Volumes) {
    // Table 4.1: V = 1.17 m^3 (configurations 1 and 3), 4.33 m^3 (configuration 2).
    const double expected[3] = {1.17, 4.33, 1.17};
    for (int c = 1; c <= 3; ++c) {
        const auto p = table_4_1_configuration(c);
        EXPECT_NEAR(waverider_volume(p), expected[c - 1], 0.005) << "configuration " << c;
        const TriangleMesh mesh = make_waverider_mesh(p, {80, 48, 1.6});
        EXPECT_NEAR(signed_volume(mesh), expected[c - 1], 0.006) << "configuration " << c << " (mesh)";
    }
}

TEST(WaveriderGeometry, MeshIsWatertightAndOutward) {
    for (int c = 1; c <= 3; ++c) {
        const TriangleMesh mesh = make_waverider_mesh(table_4_1_configuration(c));
        const WatertightReport r = check_watertight(mesh);
        EXPECT_TRUE(r.ok()) << r.message;
        EXPECT_EQ(r.boundary_edges, 0u);
        EXPECT_GT(signed_volume(mesh), 0.0);  // outward normals
        EXPECT_GE(mesh.size(), 2000u);
        // Every part faces its own side: upper up (-Z_B), lower down (+Z_B), base aft (-X_B).
        for (const Panel& p : make_panels(mesh)) {
            if (p.part == SurfacePart::upper) {
                EXPECT_LT(p.normal.z(), 0.0);
            } else if (p.part == SurfacePart::lower) {
                EXPECT_GT(p.normal.z(), 0.0);
            } else if (p.part == SurfacePart::base) {
                EXPECT_NEAR(p.normal.x(), -1.0, 1e-12);
            }
        }
    }
}

TEST(WaveriderGeometry, OtherParameterCornersStayWatertight) {
    // n = 1 (triangular planform with a ridge), odd span count, theta < delta, coarse meshes.
    const WaveriderParameters cases[] = {{2.0, 5.0, 1.0, 5 * deg, 9 * deg},
                                         {3.0, 4.0, 0.2, 10 * deg, 40 * deg},
                                         {2.0, 5.0, 0.6, 5 * deg, 7 * deg}};
    const WaveriderMeshOptions opts[] = {{40, 24, 1.6}, {3, 3, 1.0}, {10, 7, 2.0}};
    for (const auto& p : cases)
        for (const auto& o : opts) {
            const TriangleMesh mesh = make_waverider_mesh(p, o);
            const auto r = check_watertight(mesh);
            EXPECT_TRUE(r.ok()) << r.message;
            EXPECT_GT(signed_volume(mesh), 0.0);
        }
}

TEST(WaveriderGeometry, PlanformVolumeAndBaseConvergeToAnalytic) {
    const WaveriderParameters p{2.0, 5.0, 0.6, 5 * deg, 7 * deg};
    const TriangleMesh mesh = make_waverider_mesh(p, {160, 96, 1.6});
    EXPECT_NEAR(planform_area(mesh) / waverider_planform_area(p), 1.0, 2e-3);
    EXPECT_NEAR(signed_volume(mesh) / waverider_volume(p), 1.0, 2e-3);
    double base = 0.0;
    for (const Panel& q : make_panels(mesh))
        if (q.part == SurfacePart::base) base += q.area;
    EXPECT_NEAR(base / waverider_base_area(p), 1.0, 2e-3);
    // The leading edge lies on both surfaces: the mesh's bounding box is the planform w x l.
    double ymax = 0.0, xmin = 0.0;
    for (const auto& v : mesh.vertices) {
        ymax = std::max(ymax, v.y());
        xmin = std::min(xmin, v.x());
    }
    EXPECT_NEAR(ymax, 1.0, 1e-12);
    EXPECT_NEAR(xmin, -5.0, 1e-12);
}

TEST(WaveriderGeometry, InvalidParametersAreNamed) {
    auto problem = [](WaveriderParameters p) {
        return check_parameters(p).value_or(ParameterProblem{"", ""}).parameter;
    };
    WaveriderParameters ok{2.0, 5.0, 0.5, 5 * deg, 9 * deg};
    EXPECT_EQ(problem(ok), "");
    auto p = ok;
    p.n = 0.0;
    EXPECT_EQ(problem(p), "n");
    p.n = 1.2;
    EXPECT_EQ(problem(p), "n");
    p = ok;
    p.width_m = -1;
    EXPECT_EQ(problem(p), "width_m");
    p = ok;
    p.length_m = 0;
    EXPECT_EQ(problem(p), "length_m");
    p = ok;
    p.wedge_angle_rad = 10 * deg;  // above the shock angle
    EXPECT_EQ(problem(p), "wedge_angle_deg");
    p = ok;
    p.shock_angle_rad = 45 * deg;
    EXPECT_EQ(problem(p), "shock_angle_deg");
    p = ok;
    p.wedge_angle_rad = 0.0;
    EXPECT_EQ(problem(p), "wedge_angle_deg");
    EXPECT_THROW(make_waverider_mesh(p), std::invalid_argument);
    // Table 4.1's configurations 2 and 3 have theta = delta and must stay valid.
    EXPECT_EQ(problem(table_4_1_configuration(2)), "");
    EXPECT_EQ(problem(table_4_1_configuration(3)), "");
}

TEST(ReferenceShapes, CubeAreaAndVolumeExact) {
    const TriangleMesh cube = make_box_mesh(2.0, 3.0, 4.0, 3);
    EXPECT_TRUE(check_watertight(cube).ok());
    EXPECT_NEAR(signed_volume(cube), 24.0, 1e-12);
    EXPECT_NEAR(surface_area(cube), 2 * (6 + 8 + 12), 1e-12);
    EXPECT_NEAR(planform_area(cube), 6.0, 1e-12);
    EXPECT_NEAR(frontal_area(cube), 12.0, 1e-12);
}

TEST(ReferenceShapes, SphereAreaAndVolumeConverge) {
    const double r = 1.5;
    const TriangleMesh s = make_sphere_mesh(r, 5);
    EXPECT_TRUE(check_watertight(s).ok());
    EXPECT_NEAR(signed_volume(s) / (4.0 / 3.0 * std::numbers::pi * r * r * r), 1.0, 1e-3);
    EXPECT_NEAR(surface_area(s) / (4.0 * std::numbers::pi * r * r), 1.0, 1e-3);
    EXPECT_NEAR(planform_area(s) / (std::numbers::pi * r * r), 1.0, 1e-3);
}

TEST(MeshTopology, DetectsHolesAndFlippedTriangles) {
    TriangleMesh m = make_box_mesh(1, 1, 1, 2);
    TriangleMesh hole = m;
    hole.triangles.pop_back();
    hole.parts.pop_back();
    auto r = check_watertight(hole);
    EXPECT_FALSE(r.watertight);
    EXPECT_EQ(r.boundary_edges, 3u);
    EXPECT_FALSE(r.message.empty());
    TriangleMesh flipped = m;
    std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
    r = check_watertight(flipped);
    EXPECT_TRUE(r.watertight);
    EXPECT_FALSE(r.consistently_oriented);
    EXPECT_EQ(r.misoriented_edges, 3u);
    TriangleMesh inside_out = m;
    for (auto& t : inside_out.triangles) std::swap(t[1], t[2]);
    EXPECT_LT(signed_volume(inside_out), 0.0);
    orient_outward(inside_out);
    EXPECT_NEAR(signed_volume(inside_out), 1.0, 1e-12);
}

TEST(MeshFiles, StlRoundTripIsWatertight) {
    const TriangleMesh mesh = make_waverider_mesh(table_4_1_configuration(1), {20, 12, 1.6});
    std::stringstream ss;
    write_stl(ss, mesh);
    EXPECT_NE(ss.str().find("facet normal"), std::string::npos);
    const TriangleMesh back = read_stl(ss, 1e-9);
    EXPECT_EQ(back.size(), mesh.size());
    EXPECT_EQ(back.vertices.size(), mesh.vertices.size());
    EXPECT_TRUE(check_watertight(back).ok());
    EXPECT_NEAR(signed_volume(back), signed_volume(mesh), 1e-9);
}

TEST(MeshFiles, SpartaSurfaceFollowsAppendixA) {
    const TriangleMesh mesh = make_waverider_mesh(table_4_1_configuration(1), {20, 12, 1.6});
    std::stringstream ss;
    write_sparta_surface(ss, mesh);
    const std::string text = ss.str();
    EXPECT_NE(text.find(std::to_string(mesh.vertices.size()) + " points\n"), std::string::npos);
    EXPECT_NE(text.find(std::to_string(mesh.size()) + " triangles\n"), std::string::npos);
    EXPECT_NE(text.find("\nPoints\n"), std::string::npos);
    EXPECT_NE(text.find("\nTriangles\n"), std::string::npos);
    const TriangleMesh back = read_sparta_surface(ss);
    EXPECT_EQ(back.triangles, mesh.triangles);
    EXPECT_NEAR(signed_volume(back), signed_volume(mesh), 1e-9);
    // The Appendix A example layout (title, counts, sections) parses.
    std::istringstream example(
        "Tetra\n\n4 points\n4 triangles\n\nPoints\n\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n\nTriangles\n\n"
        "1 1 3 2\n2 1 2 4\n3 1 4 3\n4 2 3 4\n");
    const TriangleMesh tet = read_sparta_surface(example);
    EXPECT_TRUE(check_watertight(tet).ok());
    EXPECT_NEAR(signed_volume(tet), 1.0 / 6.0, 1e-15);
    // With SPARTA's optional per-triangle type column.
    std::istringstream typed(
        "Tetra\n4 points\n4 triangles\nPoints\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\nTriangles\n"
        "1 1 1 3 2\n2 1 1 2 4\n3 2 1 4 3\n4 2 2 3 4\n");
    EXPECT_EQ(read_sparta_surface(typed).triangles, tet.triangles);
    std::istringstream bad(
        "x\n3 points\n1 triangles\nPoints\n1 0 0 0\n2 1 0 0\n3 0 1 0\nTriangles\n1 1 2 7\n");
    EXPECT_THROW(read_sparta_surface(bad), MeshFormatError);
}
