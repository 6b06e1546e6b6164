#pragma once
// Closed triangulated surfaces for the panel methods of Section 4.3 and for DSMC (Appendix A):
// vertices and triangles, per-triangle part tags (so the base-pressure correction of Eq. 4.16 can
// find the base panels), and the checks SPARTA needs (watertight, outward normals).
//
// Coordinates are the body-fixed frame of Section 2.1: X_B forward, Z_B down, Y_B completing the
// right-handed frame (to starboard).

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace aga::aero {

// Which part of the vehicle a triangle belongs to; only `base` changes the physics (Eq. 4.16).
enum class SurfacePart { upper, lower, base, other };

struct TriangleMesh {
    std::vector<Eigen::Vector3d> vertices;
    std::vector<std::array<int, 3>> triangles;  // indices into vertices, counter-clockwise seen from outside
    std::vector<SurfacePart> parts;             // one per triangle (empty: all `other`)

    std::size_t size() const { return triangles.size(); }
    SurfacePart part(std::size_t i) const { return parts.empty() ? SurfacePart::other : parts[i]; }
};

// One flat panel of Eq. (4.7): area A_i, outward unit normal n_i, centroid.
struct Panel {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    double area = 0.0;
    SurfacePart part = SurfacePart::other;
};

std::vector<Panel> make_panels(const TriangleMesh& mesh);

// Topology check for SPARTA and for the divergence-theorem volume: every undirected edge is used
// by exactly two triangles, and those two traverse it in opposite directions (consistent
// orientation). Reports the first offending edge.
struct WatertightReport {
    bool watertight = false;  // every edge shared by exactly two triangles
    bool consistently_oriented = false;
    std::size_t boundary_edges = 0;        // used once
    std::size_t non_manifold_edges = 0;    // used three or more times
    std::size_t misoriented_edges = 0;     // used twice in the same direction
    std::size_t degenerate_triangles = 0;  // zero area or repeated vertex
    std::string message;                   // empty when fine
    bool ok() const { return watertight && consistently_oriented && degenerate_triangles == 0; }
};
WatertightReport check_watertight(const TriangleMesh& mesh);

// Signed volume by the divergence theorem, sum of (1/6) p0 . (p1 x p2): positive when the
// normals point outward.
double signed_volume(const TriangleMesh& mesh);
double surface_area(const TriangleMesh& mesh);
// Area of the shadow on the X_B-Y_B plane (looking along Z_B): the waverider's planform area,
// Eq. (4.5). For a closed surface half the sum of |n_z| A_i.
double planform_area(const TriangleMesh& mesh);
// Projection on the Y_B-Z_B plane (frontal area).
double frontal_area(const TriangleMesh& mesh);

// Flips every triangle when the signed volume is negative, so normals point outward.
void orient_outward(TriangleMesh& mesh);

// Reference shapes for verification.
// Sphere from a subdivided icosahedron (20 * 4^level triangles) projected on radius r.
TriangleMesh make_sphere_mesh(double radius_m, int subdivisions);
// Axis-aligned box centred on the origin, each face split into n x n quads (2 triangles each).
TriangleMesh make_box_mesh(double lx_m, double ly_m, double lz_m, int n);

}  // namespace aga::aero
