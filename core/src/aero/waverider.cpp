#include "aga/aero/waverider.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace aga::aero {

namespace {
constexpr double deg = std::numbers::pi / 180.0;
}

WaveriderParameters table_4_1_configuration(int index) {
    // Table 4.1: w, l, n, theta, delta.
    switch (index) {
        case 1:
            return {2.0, 5.0, 0.5, 5.0 * deg, 9.0 * deg};
        case 2:
            return {2.0, 5.0, 0.5, 18.0 * deg, 18.0 * deg};
        case 3:
            return {2.0, 5.0, 0.5, 5.0 * deg, 5.0 * deg};
        default:
            throw std::invalid_argument("Table 4.1 has configurations 1, 2 and 3");
    }
}

std::optional<ParameterProblem> check_parameters(const WaveriderParameters& p) {
    if (!(std::isfinite(p.width_m) && p.width_m > 0.0))
        return ParameterProblem{"width_m", "the width must be a positive number of metres"};
    if (!(std::isfinite(p.length_m) && p.length_m > 0.0))
        return ParameterProblem{"length_m", "the length must be a positive number of metres"};
    if (!(std::isfinite(p.n) && p.n > 0.0 && p.n <= 1.0))
        return ParameterProblem{
            "n", "the planform exponent n must lie in (0, 1] (0 is a rectangle, 1 a triangle)"};
    const double max_angle = 45.0 * deg;
    if (!(std::isfinite(p.wedge_angle_rad) && p.wedge_angle_rad > 0.0 && p.wedge_angle_rad < max_angle))
        return ParameterProblem{"wedge_angle_deg", "the wedge angle must lie in (0, 45) degrees"};
    if (!(std::isfinite(p.shock_angle_rad) && p.shock_angle_rad > 0.0 && p.shock_angle_rad < max_angle))
        return ParameterProblem{"shock_angle_deg", "the shock angle must lie in (0, 45) degrees"};
    // Compared with a tolerance so that 18 deg and 18 deg given in degrees stay equal.
    if (p.wedge_angle_rad > p.shock_angle_rad * (1.0 + 1e-12))
        return ParameterProblem{
            "wedge_angle_deg",
            "the wedge angle must not exceed the shock angle (0 < wedge <= shock < 45 degrees)"};
    return std::nullopt;
}

double waverider_planform_area(const WaveriderParameters& p) { return p.width_m * p.length_m / (p.n + 1.0); }

double waverider_volume(const WaveriderParameters& p) {
    // Integral of the thickness (x - x_le(y)) tan(theta) over the planform; see the header.
    return p.width_m * p.length_m * p.length_m * std::tan(p.wedge_angle_rad) / ((p.n + 1.0) * (p.n + 2.0));
}

double waverider_base_area(const WaveriderParameters& p) {
    return p.width_m * p.length_m * std::tan(p.wedge_angle_rad) / (p.n + 1.0);
}

TriangleMesh make_waverider_mesh(const WaveriderParameters& p, const WaveriderMeshOptions& options) {
    if (const auto problem = check_parameters(p))
        throw std::invalid_argument(problem->parameter + ": " + problem->message);
    const int n_st = std::max(2, options.streamwise_stations);
    int m_sp = std::max(2, options.spanwise_intervals);
    if (m_sp % 2) ++m_sp;  // keep the symmetry plane y = 0 a grid line (a ridge for n = 1)
    const double clustering = options.clustering > 0.0 ? options.clustering : 1.0;

    const double l = p.length_m;
    const double a_coef = 0.5 * p.width_m / std::pow(l, p.n);  // A of Eq. (4.2)
    const double tan_theta = std::tan(p.wedge_angle_rad);
    const double tan_delta = std::tan(p.shock_angle_rad);

    TriangleMesh mesh;
    // Body frame: X_B = -x, Y_B = y, Z_B = z.
    auto add = [&](double x, double y, double z) {
        mesh.vertices.emplace_back(-x, y, z);
        return static_cast<int>(mesh.vertices.size()) - 1;
    };
    const int nose = add(0.0, 0.0, 0.0);
    // up[i][j], lo[i][j] for stations i = 1..n_st and span points j = 0..m_sp; the two leading-edge
    // points of each station (j = 0, m_sp) are shared by both surfaces.
    std::vector<std::vector<int>> up(static_cast<std::size_t>(n_st + 1)),
        lo(static_cast<std::size_t>(n_st + 1));
    for (int i = 1; i <= n_st; ++i) {
        const double x = l * std::pow(static_cast<double>(i) / n_st, clustering);
        const double y_le = a_coef * std::pow(x, p.n);  // Eq. (4.2)
        auto& u = up[static_cast<std::size_t>(i)];
        auto& w = lo[static_cast<std::size_t>(i)];
        u.resize(static_cast<std::size_t>(m_sp + 1));
        w.resize(static_cast<std::size_t>(m_sp + 1));
        for (int j = 0; j <= m_sp; ++j) {
            const double eta = -1.0 + 2.0 * j / m_sp;
            const double y = eta * y_le;
            // x_le(y) = (|y|/A)^(1/n) = |eta|^(1/n) x, computed from eta to keep the leading
            // edge points exactly on both surfaces.
            const double x_le = std::pow(std::abs(eta), 1.0 / p.n) * x;
            const double z_u = x_le * tan_delta;                                // Eq. (4.3)
            const double z_l = x * tan_theta - x_le * (tan_theta - tan_delta);  // Eq. (4.4)
            u[static_cast<std::size_t>(j)] = add(x, y, z_u);
            if (j == 0 || j == m_sp)
                w[static_cast<std::size_t>(j)] = u[static_cast<std::size_t>(j)];
            else
                w[static_cast<std::size_t>(j)] = add(x, y, z_l);
        }
    }

    // Orientation is fixed per triangle from the part's known outward side (upper: -Z_B,
    // lower: +Z_B, base: -X_B); every triangle of the upper and lower surfaces projects onto the
    // planform with non-zero area, so the sign test is never ambiguous.
    auto push = [&](int a, int b, int c, SurfacePart part) {
        const Eigen::Vector3d nrm =
            (mesh.vertices[static_cast<std::size_t>(b)] - mesh.vertices[static_cast<std::size_t>(a)])
                .cross(mesh.vertices[static_cast<std::size_t>(c)] -
                       mesh.vertices[static_cast<std::size_t>(a)]);
        double side = 0.0;
        switch (part) {
            case SurfacePart::upper:
                side = -nrm.z();
                break;
            case SurfacePart::lower:
                side = nrm.z();
                break;
            default:
                side = -nrm.x();
                break;
        }
        if (side < 0.0) std::swap(b, c);
        mesh.triangles.push_back({a, b, c});
        mesh.parts.push_back(part);
    };
    for (int s = 0; s < 2; ++s) {
        const auto& grid = s == 0 ? up : lo;
        const SurfacePart part = s == 0 ? SurfacePart::upper : SurfacePart::lower;
        for (int j = 0; j < m_sp; ++j)
            push(nose, grid[1][static_cast<std::size_t>(j)], grid[1][static_cast<std::size_t>(j + 1)], part);
        for (int i = 1; i < n_st; ++i)
            for (int j = 0; j < m_sp; ++j) {
                const int a = grid[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
                const int b = grid[static_cast<std::size_t>(i + 1)][static_cast<std::size_t>(j)];
                const int c = grid[static_cast<std::size_t>(i + 1)][static_cast<std::size_t>(j + 1)];
                const int d = grid[static_cast<std::size_t>(i)][static_cast<std::size_t>(j + 1)];
                // Diagonals mirrored about y = 0 so the mesh is symmetric and C_S vanishes at
                // beta = 0 to rounding, not just to discretisation error.
                if (2 * j < m_sp) {
                    push(a, b, c, part);
                    push(a, c, d, part);
                } else {
                    push(a, b, d, part);
                    push(b, c, d, part);
                }
            }
    }
    const auto& ub = up[static_cast<std::size_t>(n_st)];
    const auto& lb = lo[static_cast<std::size_t>(n_st)];
    for (int j = 0; j < m_sp; ++j) {
        const int u0 = ub[static_cast<std::size_t>(j)], u1 = ub[static_cast<std::size_t>(j + 1)];
        const int l0 = lb[static_cast<std::size_t>(j)], l1 = lb[static_cast<std::size_t>(j + 1)];
        if (u0 == l0) {
            push(u0, u1, l1, SurfacePart::base);
        } else if (u1 == l1) {
            push(u0, u1, l0, SurfacePart::base);
        } else if (2 * j < m_sp) {
            push(u0, u1, l1, SurfacePart::base);
            push(u0, l1, l0, SurfacePart::base);
        } else {
            push(u0, u1, l0, SurfacePart::base);
            push(u1, l1, l0, SurfacePart::base);
        }
    }
    return mesh;
}

}  // namespace aga::aero
