// Panel-method verification (docs/aerodynamics.md, "Panel methods"): Eqs. (4.6)-(4.16) against
// closed-form results.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <sstream>

#include "aga/aero/mesh.hpp"
#include "aga/aero/mesh_io.hpp"
#include "aga/aero/panel_methods.hpp"
#include "aga/aero/waverider.hpp"

using namespace aga::aero;

namespace {
constexpr double deg = std::numbers::pi / 180.0;
const double inf = std::numeric_limits<double>::infinity();

// Free-molecular sphere drag, diffuse reflection (sigma_N = sigma_T = 1), S_ref = pi r^2: the
// closed form obtained by integrating Eqs. (4.10)-(4.11) over a sphere.
double sphere_fm_drag(double s, double tw_tinf) {
    const double sp = std::sqrt(std::numbers::pi);
    return (2 * s * s + 1) / (sp * s * s * s) * std::exp(-s * s) +
           (4 * s * s * s * s + 4 * s * s - 1) / (2 * s * s * s * s) * std::erf(s) +
           2 * sp / (3 * s) * std::sqrt(tw_tinf);
}
}  // namespace

TEST(AerodynamicFrame, Eq29Rows) {
    // X_A (airspeed) in body axes has +Z_B for nose up (alpha > 0) and +Y_B for nose left (beta > 0).
    const Eigen::Matrix3d c = body_to_aerodynamic(10 * deg, 5 * deg);
    EXPECT_GT(c(0, 2), 0.0);
    EXPECT_GT(c(0, 1), 0.0);
    EXPECT_NEAR((c * c.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-15);
    EXPECT_NEAR(c.determinant(), 1.0, 1e-15);
}

TEST(Newtonian, CpMaxEq49) {
    // M -> inf, gamma = 1.4: 1.839; gamma -> 1 gives the plain Newtonian 2 (Section 4.3.1).
    EXPECT_NEAR(newtonian_cp_max(inf, 1.4), 1.8394, 1e-4);
    EXPECT_NEAR(newtonian_cp_max(1e6, 1.4), newtonian_cp_max(inf, 1.4), 1e-9);
    EXPECT_NEAR(newtonian_cp_max(inf, 1.000001), 2.0, 1e-5);
    // Rayleigh pitot: p02/p_inf = 129.22 at M = 10, gamma 1.4 -> Cp,max = (129.22 - 1) / 70 = 1.8317.
    EXPECT_NEAR(newtonian_cp_max(10.0, 1.4), 1.8317, 2e-4);
    EXPECT_LT(newtonian_cp_max(2.0, 1.4), newtonian_cp_max(10.0, 1.4));
}

TEST(Newtonian, GabeaudBasePressureEq416) {
    EXPECT_LT(gabeaud_base_pressure(2.0, 1.4), 0.0);
    EXPECT_NEAR(gabeaud_base_pressure(inf, 1.4), 0.0, 0.0);
    EXPECT_LT(std::abs(gabeaud_base_pressure(40.0, 1.4)), 1e-3);
    EXPECT_GT(std::abs(gabeaud_base_pressure(2.0, 1.4)), std::abs(gabeaud_base_pressure(5.0, 1.4)));
}

TEST(Newtonian, FlatPlateTwoSinSquared) {
    // A thin plate of unit area normal to Z_B: C_N = C_p,max sin^2(alpha) (Eq. 4.9), i.e. 2 sin^2
    // alpha for the plain Newtonian limit; C_L = C_N cos(alpha), C_D = C_N sin(alpha).
    const auto panels = make_panels(make_box_mesh(1.0, 1.0, 1e-7, 1));
    NewtonianSettings plain{1.000001, false};
    for (double a_deg : {2.0, 10.0, 25.0, 45.0, 70.0}) {
        const double a = a_deg * deg;
        const auto c = newtonian_coefficients(panels, a, 0.0, inf, 1.0, plain);
        const double cn = std::hypot(c.cl, c.cd);
        EXPECT_NEAR(cn, 2 * std::sin(a) * std::sin(a), 1e-5) << a_deg;
        EXPECT_NEAR(c.cl, cn * std::cos(a), 1e-5);
        EXPECT_NEAR(c.cd, cn * std::sin(a), 1e-5);
        EXPECT_NEAR(c.cs, 0.0, 1e-12);
    }
}

TEST(Newtonian, OptionalSkinFrictionOnAFlatPlate) {
    // A plate aligned with the flow (alpha = 0): both faces wetted, C_D = 2 C_f (per face area), no lift.
    const auto panels = make_panels(make_box_mesh(1.0, 1.0, 1e-9, 1));
    NewtonianSettings st{1.4, false, 0.003};
    const auto c = newtonian_coefficients(panels, 0.0, 0.0, 20, 1.0, st);
    EXPECT_NEAR(c.cd, 2 * 0.003, 1e-8);
    EXPECT_NEAR(c.cl, 0.0, 1e-12);
    // Off by default (the seed's Eq. 4.9 has no shear).
    EXPECT_NEAR(newtonian_coefficients(panels, 0.0, 0.0, 20, 1.0).cd, 0.0, 1e-8);  // the 1e-9 m front edge
}

TEST(Newtonian, SphereDragIsHalfCpMax) {
    // Newtonian sphere: C_D = C_p,max / 2 on the frontal area pi r^2, C_L = 0.
    const auto panels = make_panels(make_sphere_mesh(1.0, 5));
    const auto c = newtonian_coefficients(panels, 0.0, 0.0, inf, std::numbers::pi);
    EXPECT_NEAR(c.cd, newtonian_cp_max(inf, 1.4) / 2, 2e-3);
    EXPECT_NEAR(c.cl, 0.0, 1e-3);
}

TEST(FreeMolecular, PlateLoadsEqs410411) {
    FreeMolecularSettings st;
    // Normal incidence, large s: C_p -> 2 (2 - sigma_N) / 2 ... = 2 for sigma_N = 1, no shear.
    auto l = schaaf_chambre_load(1.0, 200.0, st);
    EXPECT_NEAR(l.cp, 2.0, 0.01);
    EXPECT_NEAR(l.ct, 0.0, 1e-12);
    // Grazing flow on the lee side of a plate: both vanish as s grows (no thermal flux reaches it).
    l = schaaf_chambre_load(-0.5, 30.0, st);
    EXPECT_LT(std::abs(l.cp), 1e-12);
    EXPECT_LT(std::abs(l.ct), 1e-12);
    // Specular reflection (sigma = 0): no shear at all, pressure 2 (2 s^2 sin^2 + 1)/s^2 ... -> 4 sin^2.
    FreeMolecularSettings spec{0.0, 0.0, 1.0, false};
    l = schaaf_chambre_load(std::sin(30 * deg), 100.0, spec);
    EXPECT_NEAR(l.ct, 0.0, 1e-15);
    EXPECT_NEAR(l.cp, 4 * 0.25, 1e-3);
}

TEST(FreeMolecular, SphereDragTendsToTwo) {
    // The seed's Fig. 6.6 check: C_L = 0 and C_D -> 2 as the speed ratio grows; here against the
    // closed-form sphere integral at every s.
    const auto panels = make_panels(make_sphere_mesh(1.0, 5));
    const double s_ref = std::numbers::pi;
    double previous = inf;
    for (double s : {1.0, 2.0, 4.0, 8.0, 15.0, 30.0, 100.0}) {
        const auto c = free_molecular_coefficients(panels, 0.0, 0.0, s, s_ref);
        EXPECT_NEAR(c.cd / sphere_fm_drag(s, 1.0), 1.0, 2e-3) << "s = " << s;
        EXPECT_NEAR(c.cl, 0.0, 2e-3);
        EXPECT_LT(c.cd, previous);
        previous = c.cd;
        const auto tilted = free_molecular_coefficients(panels, 20 * deg, 0.0, s, s_ref);
        EXPECT_NEAR(tilted.cl, 0.0, 2e-3);
        EXPECT_NEAR(tilted.cd, c.cd, 2e-3);
    }
    EXPECT_NEAR(previous, 2.0, 0.015);
}

TEST(Symmetry, LiftZeroAtZeroAlphaAndSideForceZeroAtZeroBeta) {
    // Body symmetric in Z (a box): C_L = 0 at alpha = 0. Waverider (symmetric in Y): C_S = 0 at beta = 0.
    const auto box = make_panels(make_box_mesh(3.0, 1.0, 0.5, 4));
    FreeMolecularSettings fm;
    EXPECT_NEAR(newtonian_coefficients(box, 0, 0, 20, 1.0).cl, 0.0, 1e-12);
    EXPECT_NEAR(free_molecular_coefficients(box, 0, 0, 10, 1.0, fm).cl, 0.0, 1e-12);
    EXPECT_NEAR(newtonian_coefficients(box, 0, 0, 20, 1.0).cs, 0.0, 1e-12);
    const auto wr = make_panels(make_waverider_mesh(table_4_1_configuration(1)));
    const double s_ref = waverider_planform_area(table_4_1_configuration(1));
    for (double a : {-5.0, 0.0, 8.0, 20.0}) {
        EXPECT_NEAR(newtonian_coefficients(wr, a * deg, 0, 40, s_ref).cs, 0.0, 1e-12);
        EXPECT_NEAR(free_molecular_coefficients(wr, a * deg, 0, 20, s_ref, fm).cs, 0.0, 1e-12);
    }
    // ... and a sideslip does give a side force (so the check above can fail).
    EXPECT_GT(std::abs(newtonian_coefficients(wr, 5 * deg, 10 * deg, 40, s_ref).cs), 1e-3);
    // Antisymmetry in beta.
    const auto p = newtonian_coefficients(wr, 5 * deg, 10 * deg, 40, s_ref);
    const auto m = newtonian_coefficients(wr, 5 * deg, -10 * deg, 40, s_ref);
    EXPECT_NEAR(p.cs, -m.cs, 1e-12);
    EXPECT_NEAR(p.cl, m.cl, 1e-12);
}

TEST(Waverider, PlanarLowerSurfaceMatchesInclinedPlate) {
    // With theta = delta (configuration 3) Eq. (4.4) makes the lower surface the plane z = x tan(theta)
    // over the whole planform, and Eq. (4.3) makes the upper surface parallel to X_B. For alpha >= 0
    // only the lower plane sees the flow, at inclination theta + alpha, on an area S_ref / cos(theta):
    //   C_L = C_p,max sin^2(theta + alpha) cos(theta + alpha) / cos(theta)
    //   C_D = C_p,max sin^3(theta + alpha) / cos(theta)
    // (the small residue is the nose fan triangles of the cylindrical upper surface).
    const auto p = table_4_1_configuration(3);
    const auto wr = make_panels(make_waverider_mesh(p));
    const double cpm = newtonian_cp_max(40, 1.4), th = p.wedge_angle_rad;
    NewtonianSettings no_base{1.4, false};
    for (double a_deg : {0.0, 4.0, 12.0}) {
        const double a = a_deg * deg;
        const auto c = newtonian_coefficients(wr, a, 0.0, 40, waverider_planform_area(p), no_base);
        const double sn = std::sin(th + a);
        EXPECT_NEAR(c.cl, cpm * sn * sn * std::cos(th + a) / std::cos(th), 2e-3 * c.cl) << a_deg;
        EXPECT_NEAR(c.cd, cpm * sn * sn * sn / std::cos(th), 2e-3 * c.cd) << a_deg;
    }
    // Configuration 1 (theta < delta) has a spanwise-sloped lower surface: less lift at alpha = 0.
    const auto p1 = table_4_1_configuration(1);
    const auto c1 =
        newtonian_coefficients(make_panels(make_waverider_mesh(p1)), 0, 0, 40, waverider_planform_area(p1));
    EXPECT_GT(c1.cl, 0.0);
    EXPECT_LT(c1.cl, cpm * std::sin(th) * std::sin(th));
}

TEST(Waverider, BasePressureGivesDragPeakBelowMach5Fig46) {
    // Fig. 4.6 (w = 2, l = 5, n = 0.6, theta = 5, delta = 7, alpha = 0): without Eq. (4.16) C_D rises
    // with Mach from M = 1; with it, C_D falls toward M = 5 (a peak near M = 1).
    const WaveriderParameters p{2.0, 5.0, 0.6, 5 * deg, 7 * deg};
    const auto wr = make_panels(make_waverider_mesh(p));
    const double s = waverider_planform_area(p);
    NewtonianSettings with{1.4, true}, without{1.4, false};
    EXPECT_LT(newtonian_coefficients(wr, 0, 0, 1.2, s, without).cd,
              newtonian_coefficients(wr, 0, 0, 5, s, without).cd);
    EXPECT_GT(newtonian_coefficients(wr, 0, 0, 1.2, s, with).cd,
              newtonian_coefficients(wr, 0, 0, 5, s, with).cd);
    EXPECT_GT(newtonian_coefficients(wr, 0, 0, 2, s, with).cd,
              newtonian_coefficients(wr, 0, 0, 4, s, with).cd);
    // At M = 40 the correction is negligible (Section 4.3.4).
    EXPECT_NEAR(newtonian_coefficients(wr, 0, 0, 40, s, with).cd,
                newtonian_coefficients(wr, 0, 0, 40, s, without).cd, 2e-4);
}

TEST(Transition, BridgingEq413) {
    EXPECT_DOUBLE_EQ(bridging_function(1e-4), 0.0);
    EXPECT_DOUBLE_EQ(bridging_function(0.01), 0.0);
    EXPECT_NEAR(bridging_function(1.0), 0.5, 1e-15);
    EXPECT_DOUBLE_EQ(bridging_function(100.0), 1.0);
    EXPECT_DOUBLE_EQ(bridging_function(1e5), 1.0);
    EXPECT_DOUBLE_EQ(bridging_function(inf), 1.0);
    EXPECT_DOUBLE_EQ(bridging_function(0.0), 0.0);
    double prev = -1;
    for (double lg = -3; lg <= 3; lg += 0.1) {
        const double f = bridging_function(std::pow(10.0, lg));
        EXPECT_GE(f, prev);
        prev = f;
    }
    // The 10^-3 < Kn < 10 band of Section 4.1 with c = 3.
    EXPECT_NEAR(bridging_function(0.1, 3.0), 0.5, 1e-15);
    EXPECT_NEAR(knudsen_number(0.5, 5.0), 0.1, 1e-15);
    const aga::AeroCoefficients a{1, 2, 3}, b{3, 6, 9};
    const auto m = bridge(a, b, 0.25);
    EXPECT_DOUBLE_EQ(m.cl, 1.5);
    EXPECT_DOUBLE_EQ(m.cd, 3.0);
    EXPECT_DOUBLE_EQ(m.cs, 4.5);
}

TEST(SpartaDump, IntegratedLoadsMatchPanelMethod) {
    // Synthesize a dump whose per-face pressure is the Newtonian one (force per area -q C_p n),
    // then import it: the coefficients must equal newtonian_coefficients.
    const auto p = table_4_1_configuration(1);
    const TriangleMesh mesh = make_waverider_mesh(p, {20, 12, 1.6});
    const auto panels = make_panels(mesh);
    const double alpha = 8 * deg, q = 123.0, s_ref = waverider_planform_area(p);
    const Eigen::Vector3d v = body_to_aerodynamic(alpha, 0).row(0).transpose();
    const double cpm = newtonian_cp_max(inf, 1.4);
    std::ostringstream os;
    os << "ITEM: TIMESTEP\n0\nITEM: NUMBER OF SURFS\n"
       << mesh.size() << "\nITEM: BOX BOUNDS oo oo oo\n-1 1\n-1 1\n-1 1\n";
    os << "ITEM: SURFS id c_3[1] c_3[2] c_3[3] c_3[4] c_3[5] c_3[6]\n";
    os.precision(17);
    for (std::size_t i = 0; i < panels.size(); ++i) {
        const double st = panels[i].normal.dot(v);
        const double cp = st > 0 ? cpm * st * st : 0.0;
        const Eigen::Vector3d f = -q * cp * panels[i].normal;
        os << i + 1 << ' ' << f.x() << ' ' << f.y() << ' ' << f.z() << " 0 0 0\n";
    }
    std::istringstream is(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF SURFS\n1\nITEM: SURFS id c_3[1] c_3[2] c_3[3] c_3[4] "
        "c_3[5] c_3[6]\n1 9 9 9 9 9 9\n" +
        os.str());  // an earlier snapshot that must be ignored
    const SurfaceLoads loads = read_sparta_surface_dump(is);
    ASSERT_EQ(loads.ids.size(), mesh.size());
    const auto imported = integrate_surface_loads(mesh, loads, alpha, 0, q, s_ref);
    NewtonianSettings no_base{1.4, false};
    const auto direct = newtonian_coefficients(panels, alpha, 0, inf, s_ref, no_base);
    EXPECT_NEAR(imported.cl, direct.cl, 1e-12);
    EXPECT_NEAR(imported.cd, direct.cd, 1e-12);
    EXPECT_NEAR(imported.cs, direct.cs, 1e-12);
    // Named columns in another order, and a missing column.
    std::istringstream named("ITEM: SURFS id shx shy shz px py pz\n1 1 0 0 0 0 2\n");
    const auto l2 = read_sparta_surface_dump(named);
    EXPECT_DOUBLE_EQ(l2.pressure_pa[0].z(), 2.0);
    EXPECT_DOUBLE_EQ(l2.shear_pa[0].x(), 1.0);
    std::istringstream missing("ITEM: SURFS id px py pz\n1 0 0 0\n");
    EXPECT_THROW(read_sparta_surface_dump(missing), MeshFormatError);
    std::istringstream bad_count("ITEM: NUMBER OF SURFS\nmany\n");
    EXPECT_THROW(read_sparta_surface_dump(bad_count), MeshFormatError);
    std::istringstream short_row("ITEM: SURFS id px py pz shx shy shz\n1 0 0 0 0 x 0\n");
    EXPECT_THROW(read_sparta_surface_dump(short_row), MeshFormatError);
    std::istringstream empty("");
    EXPECT_THROW(read_sparta_surface_dump(empty), MeshFormatError);
}
