#include "aga/aero/mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <unordered_map>
#include <utility>

namespace aga::aero {

namespace {

Eigen::Vector3d area_vector(const TriangleMesh& mesh, std::size_t i) {
    const auto& t = mesh.triangles[i];
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(t[2])];
    return 0.5 * (b - a).cross(c - a);
}

}  // namespace

std::vector<Panel> make_panels(const TriangleMesh& mesh) {
    std::vector<Panel> panels;
    panels.reserve(mesh.size());
    for (std::size_t i = 0; i < mesh.size(); ++i) {
        const auto& t = mesh.triangles[i];
        Panel p;
        const Eigen::Vector3d av = area_vector(mesh, i);
        p.area = av.norm();
        if (p.area <= 0.0) continue;  // a degenerate triangle carries no force
        p.normal = av / p.area;
        p.centroid =
            (mesh.vertices[static_cast<std::size_t>(t[0])] + mesh.vertices[static_cast<std::size_t>(t[1])] +
             mesh.vertices[static_cast<std::size_t>(t[2])]) /
            3.0;
        p.part = mesh.part(i);
        panels.push_back(p);
    }
    return panels;
}

WatertightReport check_watertight(const TriangleMesh& mesh) {
    WatertightReport r;
    const auto nv = static_cast<std::int64_t>(mesh.vertices.size());
    // Directed-edge counts keyed by (from, to): an edge of a closed, consistently oriented
    // surface appears exactly once in each direction.
    std::unordered_map<std::uint64_t, int> directed;
    directed.reserve(mesh.size() * 3);
    auto key = [](std::int64_t a, std::int64_t b) {
        return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint64_t>(b);
    };
    for (std::size_t i = 0; i < mesh.size(); ++i) {
        const auto& t = mesh.triangles[i];
        bool bad_index = false;
        for (int k = 0; k < 3; ++k)
            if (t[static_cast<std::size_t>(k)] < 0 || t[static_cast<std::size_t>(k)] >= nv) bad_index = true;
        if (bad_index) {
            r.message = "triangle " + std::to_string(i + 1) + " refers to a point that does not exist";
            return r;
        }
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || area_vector(mesh, i).norm() == 0.0) {
            ++r.degenerate_triangles;
            if (r.message.empty()) r.message = "triangle " + std::to_string(i + 1) + " is degenerate";
        }
        for (int k = 0; k < 3; ++k)
            ++directed[key(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)])];
    }
    for (const auto& [k, count] : directed) {
        const std::int64_t a = static_cast<std::int64_t>(k >> 32);
        const std::int64_t b = static_cast<std::int64_t>(k & 0xffffffffu);
        if (a > b && directed.count(key(b, a))) continue;  // counted from the other side
        const auto it = directed.find(key(b, a));
        const int reverse = it == directed.end() ? 0 : it->second;
        const int total = count + reverse;
        if (total == 1) {
            ++r.boundary_edges;
            if (r.message.empty())
                r.message = "edge " + std::to_string(a + 1) + "-" + std::to_string(b + 1) +
                            " belongs to one triangle only";
        } else if (total > 2) {
            ++r.non_manifold_edges;
            if (r.message.empty())
                r.message = "edge " + std::to_string(a + 1) + "-" + std::to_string(b + 1) + " belongs to " +
                            std::to_string(total) + " triangles";
        } else if (count != 1 || reverse != 1) {
            ++r.misoriented_edges;
            if (r.message.empty())
                r.message = "edge " + std::to_string(a + 1) + "-" + std::to_string(b + 1) +
                            " is traversed twice in the same direction (inconsistent normals)";
        }
    }
    r.watertight = mesh.size() > 0 && r.boundary_edges == 0 && r.non_manifold_edges == 0;
    r.consistently_oriented = r.misoriented_edges == 0;
    if (mesh.size() == 0) r.message = "the mesh has no triangles";
    return r;
}

double signed_volume(const TriangleMesh& mesh) {
    double v = 0.0;
    for (const auto& t : mesh.triangles) {
        const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(t[2])];
        v += a.dot(b.cross(c));
    }
    return v / 6.0;
}

double surface_area(const TriangleMesh& mesh) {
    double s = 0.0;
    for (std::size_t i = 0; i < mesh.size(); ++i) s += area_vector(mesh, i).norm();
    return s;
}

double planform_area(const TriangleMesh& mesh) {
    double s = 0.0;
    for (std::size_t i = 0; i < mesh.size(); ++i) s += std::abs(area_vector(mesh, i).z());
    return 0.5 * s;
}

double frontal_area(const TriangleMesh& mesh) {
    double s = 0.0;
    for (std::size_t i = 0; i < mesh.size(); ++i) s += std::abs(area_vector(mesh, i).x());
    return 0.5 * s;
}

void orient_outward(TriangleMesh& mesh) {
    if (signed_volume(mesh) >= 0.0) return;
    for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
}

TriangleMesh make_sphere_mesh(double radius_m, int subdivisions) {
    if (!(radius_m > 0.0) || subdivisions < 0 || subdivisions > 8)
        throw std::invalid_argument("make_sphere_mesh: radius > 0 and 0 <= subdivisions <= 8");
    TriangleMesh m;
    const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
    const double raw[12][3] = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                               {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                               {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
    for (const auto& r : raw) m.vertices.push_back(Eigen::Vector3d(r[0], r[1], r[2]).normalized());
    m.triangles = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                   {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                   {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (int level = 0; level < subdivisions; ++level) {
        // Midpoints shared between neighbouring triangles keep the surface watertight.
        std::map<std::pair<int, int>, int> midpoint;
        auto mid = [&](int a, int b) {
            const auto k = std::minmax(a, b);
            const auto it = midpoint.find(k);
            if (it != midpoint.end()) return it->second;
            m.vertices.push_back(
                (m.vertices[static_cast<std::size_t>(a)] + m.vertices[static_cast<std::size_t>(b)])
                    .normalized());
            const int id = static_cast<int>(m.vertices.size()) - 1;
            midpoint.emplace(k, id);
            return id;
        };
        std::vector<std::array<int, 3>> next;
        next.reserve(m.triangles.size() * 4);
        for (const auto& t : m.triangles) {
            const int a = mid(t[0], t[1]), b = mid(t[1], t[2]), c = mid(t[2], t[0]);
            next.push_back({t[0], a, c});
            next.push_back({t[1], b, a});
            next.push_back({t[2], c, b});
            next.push_back({a, b, c});
        }
        m.triangles = std::move(next);
    }
    for (auto& v : m.vertices) v *= radius_m;
    m.parts.assign(m.triangles.size(), SurfacePart::other);
    orient_outward(m);
    return m;
}

TriangleMesh make_box_mesh(double lx_m, double ly_m, double lz_m, int n) {
    if (!(lx_m > 0.0 && ly_m > 0.0 && lz_m > 0.0) || n < 1)
        throw std::invalid_argument("make_box_mesh: positive sizes and n >= 1");
    TriangleMesh m;
    const Eigen::Vector3d half(lx_m / 2, ly_m / 2, lz_m / 2);
    // Vertices are welded through a map on their integer lattice coordinates so the six faces
    // share their edges.
    std::map<std::array<int, 3>, int> index;
    auto vertex = [&](std::array<int, 3> ijk) {
        const auto it = index.find(ijk);
        if (it != index.end()) return it->second;
        m.vertices.emplace_back(-half.x() + lx_m * ijk[0] / n, -half.y() + ly_m * ijk[1] / n,
                                -half.z() + lz_m * ijk[2] / n);
        const int id = static_cast<int>(m.vertices.size()) - 1;
        index.emplace(ijk, id);
        return id;
    };
    for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;  // (u, v, axis) is right-handed
        for (int side = 0; side < 2; ++side) {
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    auto at = [&](int a, int b) {
                        std::array<int, 3> ijk{};
                        ijk[static_cast<std::size_t>(axis)] = side * n;
                        ijk[static_cast<std::size_t>(u)] = a;
                        ijk[static_cast<std::size_t>(v)] = b;
                        return vertex(ijk);
                    };
                    const int p00 = at(i, j), p10 = at(i + 1, j), p11 = at(i + 1, j + 1), p01 = at(i, j + 1);
                    // Counter-clockwise in (u, v) has its normal along +axis: keep it on the
                    // far side, reverse it on the near side.
                    if (side == 1) {
                        m.triangles.push_back({p00, p10, p11});
                        m.triangles.push_back({p00, p11, p01});
                    } else {
                        m.triangles.push_back({p00, p11, p10});
                        m.triangles.push_back({p00, p01, p11});
                    }
                }
        }
    }
    m.parts.assign(m.triangles.size(), SurfacePart::other);
    return m;
}

}  // namespace aga::aero
