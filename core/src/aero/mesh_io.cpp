#include "aga/aero/mesh_io.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>
#include <tuple>

#include "aga/aero/panel_methods.hpp"

namespace aga::aero {

namespace {

std::string lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return "";
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
}

}  // namespace

void write_stl(std::ostream& os, const TriangleMesh& mesh, const std::string& solid_name) {
    os << std::setprecision(12);
    os << "solid " << solid_name << '\n';
    for (const auto& t : mesh.triangles) {
        const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(t[2])];
        Eigen::Vector3d n = (b - a).cross(c - a);
        if (n.norm() > 0.0) n.normalize();
        os << "  facet normal " << n.x() << ' ' << n.y() << ' ' << n.z() << "\n    outer loop\n";
        for (const auto* v : {&a, &b, &c})
            os << "      vertex " << v->x() << ' ' << v->y() << ' ' << v->z() << '\n';
        os << "    endloop\n  endfacet\n";
    }
    os << "endsolid " << solid_name << '\n';
}

TriangleMesh read_stl(std::istream& is, double weld_tolerance_m) {
    TriangleMesh mesh;
    // Welding on a lattice of the tolerance: STL repeats every vertex per facet.
    const double q = weld_tolerance_m > 0.0 ? weld_tolerance_m : 1e-12;
    std::map<std::tuple<long long, long long, long long>, int> index;
    std::string line;
    std::vector<int> facet;
    int line_no = 0;
    bool in_solid = false;
    while (std::getline(is, line)) {
        ++line_no;
        std::istringstream ls(line);
        std::string word;
        if (!(ls >> word)) continue;
        word = lower(word);
        if (word == "solid") {
            in_solid = true;
        } else if (word == "vertex") {
            double x, y, z;
            if (!(ls >> x >> y >> z))
                throw MeshFormatError("STL line " + std::to_string(line_no) +
                                      ": 'vertex' needs three numbers");
            const auto key = std::make_tuple(std::llround(x / q), std::llround(y / q), std::llround(z / q));
            auto it = index.find(key);
            if (it == index.end()) {
                mesh.vertices.emplace_back(x, y, z);
                it = index.emplace(key, static_cast<int>(mesh.vertices.size()) - 1).first;
            }
            facet.push_back(it->second);
        } else if (word == "endloop") {
            if (facet.size() != 3)
                throw MeshFormatError("STL line " + std::to_string(line_no) +
                                      ": a facet must have three vertices");
            mesh.triangles.push_back({facet[0], facet[1], facet[2]});
            facet.clear();
        }
    }
    if (!in_solid) throw MeshFormatError("not an ASCII STL file (no 'solid' line)");
    if (mesh.triangles.empty()) throw MeshFormatError("the STL file has no facets");
    mesh.parts.assign(mesh.triangles.size(), SurfacePart::other);
    return mesh;
}

void write_sparta_surface(std::ostream& os, const TriangleMesh& mesh, const std::string& title) {
    os << std::setprecision(12);
    os << "# " << title << " (SPARTA surface file, body frame: x forward, z down)\n\n";
    os << mesh.vertices.size() << " points\n" << mesh.triangles.size() << " triangles\n\nPoints\n\n";
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        const auto& v = mesh.vertices[i];
        os << i + 1 << ' ' << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    }
    os << "\nTriangles\n\n";
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
        const auto& t = mesh.triangles[i];
        os << i + 1 << ' ' << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
    }
}

TriangleMesh read_sparta_surface(std::istream& is) {
    TriangleMesh mesh;
    std::string line;
    long long n_points = -1, n_triangles = -1;
    int line_no = 0;
    // Header: the first line is a title; then "N points" and "M triangles" until a section keyword.
    enum class Section { header, points, triangles } section = Section::header;
    bool first = true;
    while (std::getline(is, line)) {
        ++line_no;
        const auto hash = line.find('#');
        std::string content = trim(hash == std::string::npos ? line : line.substr(0, hash));
        if (first) {
            first = false;
            continue;  // title line (SPARTA skips it)
        }
        if (content.empty()) continue;
        std::istringstream ls(content);
        const std::string kw = lower(content);
        if (kw == "points") {
            section = Section::points;
            continue;
        }
        if (kw == "triangles") {
            section = Section::triangles;
            continue;
        }
        if (section == Section::header) {
            long long count;
            std::string what;
            if (!(ls >> count >> what))
                throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) +
                                      ": expected 'N points' or 'M triangles'");
            what = lower(what);
            if (what == "points")
                n_points = count;
            else if (what == "triangles")
                n_triangles = count;
            else if (what == "lines")
                throw MeshFormatError("a 2-D SPARTA surface (lines) is not a vehicle surface");
            else
                throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) +
                                      ": unknown header (expected 'N points' or 'M triangles')");
            continue;
        }
        long long id;
        if (section == Section::points) {
            double x, y, z;
            if (!(ls >> id >> x >> y >> z))
                throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) +
                                      ": expected 'id x y z'");
            if (id != static_cast<long long>(mesh.vertices.size()) + 1)
                throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) +
                                      ": point ids must run 1, 2, 3, ...");
            mesh.vertices.emplace_back(x, y, z);
        } else {
            // "id p1 p2 p3", or "id type p1 p2 p3" (SPARTA's optional surface type).
            std::vector<long long> v;
            for (long long x; ls >> x;) v.push_back(x);
            if (v.size() != 4 && v.size() != 5)
                throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) +
                                      ": expected 'id [type] p1 p2 p3'");
            id = v[0];
            const long long a = v[v.size() - 3], b = v[v.size() - 2], c = v[v.size() - 1];
            if (id != static_cast<long long>(mesh.triangles.size()) + 1)
                throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) +
                                      ": triangle ids must run 1, 2, 3, ...");
            for (long long p : {a, b, c})
                if (p < 1 || (n_points >= 0 && p > n_points))
                    throw MeshFormatError("SPARTA surface line " + std::to_string(line_no) + ": point " +
                                          std::to_string(p) + " does not exist");
            mesh.triangles.push_back(
                {static_cast<int>(a - 1), static_cast<int>(b - 1), static_cast<int>(c - 1)});
        }
    }
    if (n_points < 0 || n_triangles < 0)
        throw MeshFormatError("SPARTA surface: missing 'N points' or 'M triangles' header");
    if (static_cast<long long>(mesh.vertices.size()) != n_points)
        throw MeshFormatError("SPARTA surface: the header announces " + std::to_string(n_points) +
                              " points, the file has " + std::to_string(mesh.vertices.size()));
    if (static_cast<long long>(mesh.triangles.size()) != n_triangles)
        throw MeshFormatError("SPARTA surface: the header announces " + std::to_string(n_triangles) +
                              " triangles, the file has " + std::to_string(mesh.triangles.size()));
    mesh.parts.assign(mesh.triangles.size(), SurfacePart::other);
    return mesh;
}

SurfaceLoads read_sparta_surface_dump(std::istream& is) {
    SurfaceLoads loads;
    std::string line;
    int line_no = 0;
    bool reading = false;
    long long expected = -1;
    std::vector<int> column;  // positions of id, px, py, pz, shx, shy, shz
    while (std::getline(is, line)) {
        ++line_no;
        const std::string t = trim(line);
        if (t.rfind("ITEM:", 0) == 0) {
            reading = false;
            const std::string item = trim(t.substr(5));
            if (item.rfind("NUMBER OF SURFS", 0) == 0) {
                std::getline(is, line);
                ++line_no;
                try {
                    expected = std::stoll(trim(line));
                } catch (const std::exception&) {
                    throw MeshFormatError("SPARTA dump line " + std::to_string(line_no) +
                                          ": 'NUMBER OF SURFS' needs a count");
                }
            } else if (item.rfind("SURFS", 0) == 0) {
                // A new snapshot: keep only the last one in the file.
                loads = SurfaceLoads{};
                std::istringstream hs(item.substr(5));
                std::vector<std::string> names;
                for (std::string w; hs >> w;) names.push_back(lower(w));
                if (names.size() < 7)
                    throw MeshFormatError(
                        "SPARTA dump line " + std::to_string(line_no) +
                        ": need the columns id px py pz shx shy shz (or id and six compute values)");
                column.assign(7, -1);
                const char* wanted[7] = {"id", "px", "py", "pz", "shx", "shy", "shz"};
                for (std::size_t k = 0; k < names.size(); ++k)
                    for (int w = 0; w < 7; ++w)
                        if (names[k] == wanted[w]) column[static_cast<std::size_t>(w)] = static_cast<int>(k);
                if (column[0] < 0)
                    throw MeshFormatError("SPARTA dump line " + std::to_string(line_no) + ": no 'id' column");
                // Compute/fix columns (c_ID[1..6], f_ID[1..6]) carry px..shz in the order requested.
                int next = column[0] + 1;
                for (int w = 1; w < 7; ++w)
                    if (column[static_cast<std::size_t>(w)] < 0) column[static_cast<std::size_t>(w)] = next++;
                for (int w = 1; w < 7; ++w)
                    if (column[static_cast<std::size_t>(w)] >= static_cast<int>(names.size()))
                        throw MeshFormatError("SPARTA dump line " + std::to_string(line_no) +
                                              ": missing column '" + std::string(wanted[w]) + "'");
                reading = true;
            }
            continue;
        }
        if (!reading || t.empty()) continue;
        std::istringstream ls(t);
        std::vector<double> v;
        for (double x; ls >> x;) v.push_back(x);
        std::size_t need = 0;
        for (int c : column) need = std::max(need, static_cast<std::size_t>(c) + 1);
        if (v.size() < need)
            throw MeshFormatError("SPARTA dump line " + std::to_string(line_no) + ": expected " +
                                  std::to_string(need) + " numbers");
        auto at = [&](int w) { return v[static_cast<std::size_t>(column[static_cast<std::size_t>(w)])]; };
        loads.ids.push_back(static_cast<int>(std::llround(at(0))));
        loads.pressure_pa.emplace_back(at(1), at(2), at(3));
        loads.shear_pa.emplace_back(at(4), at(5), at(6));
    }
    if (loads.ids.empty()) throw MeshFormatError("SPARTA dump: no 'ITEM: SURFS' section with data");
    if (expected >= 0 && static_cast<long long>(loads.ids.size()) != expected)
        throw MeshFormatError("SPARTA dump: 'NUMBER OF SURFS' says " + std::to_string(expected) +
                              ", the last snapshot has " + std::to_string(loads.ids.size()) + " rows");
    return loads;
}

AeroCoefficients integrate_surface_loads(const TriangleMesh& mesh, const SurfaceLoads& loads,
                                         double alpha_rad, double beta_rad, double dynamic_pressure_pa,
                                         double reference_area_m2) {
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < loads.ids.size(); ++k) {
        const int id = loads.ids[k];
        if (id < 1 || static_cast<std::size_t>(id) > mesh.size())
            throw MeshFormatError("SPARTA dump: surface id " + std::to_string(id) +
                                  " is not a triangle of the mesh");
        const auto& t = mesh.triangles[static_cast<std::size_t>(id - 1)];
        const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(t[2])];
        const double area = 0.5 * (b - a).cross(c - a).norm();
        // SPARTA's px..shz are the force per area exerted by the gas on the face: summed, this is
        // F^B of Eq. (4.7) in newtons.
        force += (loads.pressure_pa[k] + loads.shear_pa[k]) * area;
    }
    const Eigen::Vector3d ca =
        body_to_aerodynamic(alpha_rad, beta_rad) * force / (dynamic_pressure_pa * reference_area_m2);
    return AeroCoefficients{-ca.z(), -ca.x(), ca.y()};
}

AeroDatabase database_from_surface_loads(const TriangleMesh& mesh, const std::vector<SurfaceLoadCase>& cases,
                                         DatabaseAxis axis, double s_ref) {
    if (cases.empty()) throw DatabaseFormatError("alpha_deg", "no DSMC cases given");
    std::vector<double> alphas, xs;
    for (const auto& c : cases) {
        alphas.push_back(c.alpha_rad);
        xs.push_back(c.x);
    }
    std::sort(alphas.begin(), alphas.end());
    alphas.erase(std::unique(alphas.begin(), alphas.end()), alphas.end());
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    AeroDatabase db;
    db.regime = "free_molecular";
    db.axis = axis;
    db.alpha_rad = alphas;
    db.x = xs;
    db.reference_area_m2 = s_ref;
    const std::size_t n = alphas.size() * xs.size();
    if (cases.size() != n)
        throw DatabaseFormatError(
            "alpha_deg", "the DSMC cases do not form a full grid: " + std::to_string(alphas.size()) +
                             " angles x " + std::to_string(xs.size()) + " flow values need " +
                             std::to_string(n) + " cases, " + std::to_string(cases.size()) + " were given");
    db.cl.assign(n, std::nan(""));
    db.cd.assign(n, std::nan(""));
    db.cs.assign(n, std::nan(""));
    for (const auto& c : cases) {
        const auto i = static_cast<std::size_t>(std::lower_bound(alphas.begin(), alphas.end(), c.alpha_rad) -
                                                alphas.begin());
        const auto j = static_cast<std::size_t>(std::lower_bound(xs.begin(), xs.end(), c.x) - xs.begin());
        const std::size_t k = db.index(i, j);
        if (!std::isnan(db.cl[k]))
            throw DatabaseFormatError("alpha_deg", "two DSMC cases at the same grid point");
        if (!(c.dynamic_pressure_pa > 0.0))
            throw DatabaseFormatError("dynamic_pressure_pa", "the dynamic pressure must be positive");
        const AeroCoefficients coef =
            integrate_surface_loads(mesh, c.loads, c.alpha_rad, 0.0, c.dynamic_pressure_pa, s_ref);
        db.cl[k] = coef.cl;
        db.cd[k] = coef.cd;
        db.cs[k] = coef.cs;
    }
    return db;
}

}  // namespace aga::aero
