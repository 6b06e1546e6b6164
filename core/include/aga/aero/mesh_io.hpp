#pragma once
// File formats for meshes and DSMC results. Streams and strings only: opening files is the
// caller's business (core does no I/O of its own).
//
// - ASCII STL ("solid NAME / facet normal / outer loop / vertex ... / endsolid").
// - SPARTA surface file (Appendix A): a title line, "N points", "M triangles", a "Points" section
//   "id x y z" and a "Triangles" section "id p1 p2 p3" (1-based point ids, counter-clockwise seen
//   from outside, i.e. the normal points into the flow).
// - SPARTA `dump surf` output of `compute ID surf all all px py pz shx shy shz` (Appendix A),
//   integrated into C_L, C_S, C_D.

#include <istream>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "aga/aero/database.hpp"
#include "aga/aero/mesh.hpp"
#include "aga/aerodynamics.hpp"

namespace aga::aero {

// A malformed file: `what()` says where (line number) and what was expected.
class MeshFormatError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

void write_stl(std::ostream& os, const TriangleMesh& mesh, const std::string& solid_name = "waverider");
// Reads ASCII STL, welding vertices closer than `weld_tolerance_m` so the result can be checked
// for watertightness.
TriangleMesh read_stl(std::istream& is, double weld_tolerance_m = 1e-9);

void write_sparta_surface(std::ostream& os, const TriangleMesh& mesh, const std::string& title = "waverider");
TriangleMesh read_sparta_surface(std::istream& is);

// Per-face pressure and shear from SPARTA: force per unit area on the face by the gas (Pa), in
// the mesh's frame, one row per triangle id.
struct SurfaceLoads {
    std::vector<int> ids;  // 1-based triangle ids
    std::vector<Eigen::Vector3d> pressure_pa;
    std::vector<Eigen::Vector3d> shear_pa;
};
// Parses the last snapshot of a dump file ("ITEM: SURFS id c_1[1] ... c_1[6]" or named px ... shz
// columns; the six values follow the id in the order px py pz shx shy shz).
SurfaceLoads read_sparta_surface_dump(std::istream& is);

// Integrates the loads over the mesh's triangles (F^B = sum (p + sh) A_i, the force of Eq. 4.7 in
// physical units) and returns the coefficients of Eq. (4.8) for free-stream dynamic pressure q
// and reference area S_ref. The mesh must be in the body frame (X_B forward, Z_B down) with the
// flow coming at (alpha, beta); throws MeshFormatError when an id does not exist in the mesh.
AeroCoefficients integrate_surface_loads(const TriangleMesh& mesh, const SurfaceLoads& loads,
                                         double alpha_rad, double beta_rad, double dynamic_pressure_pa,
                                         double reference_area_m2);

// One DSMC run: the attitude and flow value it was made at, its free-stream dynamic pressure and
// its per-face loads (forces in the frame of the surface file, i.e. the flow direction rotated,
// not the surface).
struct SurfaceLoadCase {
    double alpha_rad = 0.0;
    double x = 0.0;  // speed ratio or velocity, per the database axis
    double dynamic_pressure_pa = 0.0;
    SurfaceLoads loads;
};
// Integrates every case (beta = 0) into a database over (alpha, x); the cases must form a full
// grid. Throws DatabaseFormatError (column "alpha_deg") otherwise, MeshFormatError for bad ids.
AeroDatabase database_from_surface_loads(const TriangleMesh& mesh, const std::vector<SurfaceLoadCase>& cases,
                                         DatabaseAxis axis, double reference_area_m2);

}  // namespace aga::aero
