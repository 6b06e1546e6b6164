// Databases, the run-time bridging model and its cache (docs/aerodynamics.md, "Run-time model"),
// and Table 4.1's qualitative result.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "aga/aero/database.hpp"
#include "aga/aero/waverider_aerodynamics.hpp"

using namespace aga::aero;

namespace {
constexpr double deg = std::numbers::pi / 180.0;

AeroDatabase bilinear_db() {
    AeroDatabase db;
    db.alpha_rad = {0.0, 0.1, 0.3};
    db.x = {1.0, 2.0, 5.0, 10.0};
    for (double a : db.alpha_rad)
        for (double x : db.x) {
            db.cl.push_back(1 + 2 * a + 3 * x + 4 * a * x);  // bilinear: reproduced exactly
            db.cd.push_back(0.5 + a * a + 0.01 * x);
            db.cs.push_back(-a);
        }
    return db;
}

WaveriderSettings quick_settings(int config) {
    WaveriderSettings s;
    s.geometry = table_4_1_configuration(config);
    s.grids.alpha_deg.clear();
    for (int a = -5; a <= 25; ++a) s.grids.alpha_deg.push_back(a);
    s.grids.mach = {2, 5, 10, 20, 40};
    s.grids.speed_ratio = {2, 5, 10, 20, 30};
    return s;
}
}  // namespace

TEST(AeroDatabase, BilinearExactInsideClampedAndFlaggedOutside) {
    const AeroDatabase db = bilinear_db();
    db.check();
    const auto in = db.lookup(0.2, 3.5);
    EXPECT_FALSE(in.clamped);
    EXPECT_NEAR(in.coefficients.cl, 1 + 0.4 + 10.5 + 4 * 0.2 * 3.5, 1e-12);
    EXPECT_NEAR(in.coefficients.cs, -0.2, 1e-12);
    const auto edge = db.lookup(0.3, 10.0);
    EXPECT_FALSE(edge.clamped);
    const auto out = db.lookup(0.5, 20.0);
    EXPECT_TRUE(out.clamped);
    EXPECT_NEAR(out.coefficients.cl, db.lookup(0.3, 10.0).coefficients.cl, 1e-12);
    EXPECT_TRUE(db.lookup(-1.0, 3.0).clamped);
    EXPECT_TRUE(db.lookup(0.1, std::nan("")).clamped);
}

TEST(AeroDatabase, CsvRoundTripAndErrors) {
    AeroDatabase db = bilinear_db();
    db.reference_area_m2 = 6.5;
    db.regime = "free_molecular";
    db.axis = DatabaseAxis::speed_ratio;
    std::stringstream ss;
    write_database_csv(ss, db);
    EXPECT_NE(ss.str().find("alpha_deg,speed_ratio,cl,cd,cs"), std::string::npos);
    const AeroDatabase back = read_database_csv(ss);
    EXPECT_EQ(back.axis, DatabaseAxis::speed_ratio);
    EXPECT_EQ(back.regime, "free_molecular");
    EXPECT_DOUBLE_EQ(back.reference_area_m2, 6.5);
    ASSERT_EQ(back.cl.size(), db.cl.size());
    for (std::size_t i = 0; i < db.cl.size(); ++i) EXPECT_NEAR(back.cl[i], db.cl[i], 1e-12);
    for (std::size_t i = 0; i < db.alpha_rad.size(); ++i)
        EXPECT_NEAR(back.alpha_rad[i], db.alpha_rad[i], 1e-14);

    // Rows in any order, cs optional, extra columns ignored.
    std::istringstream shuffled(
        "note,cd,alpha_deg,cl,mach\nx,0.2,10,1.0,5\nx,0.1,0,0.5,5\nx,0.3,10,1.5,10\nx,0.4,0,0.7,10\n");
    const AeroDatabase s = read_database_csv(shuffled);
    EXPECT_EQ(s.axis, DatabaseAxis::mach);
    EXPECT_NEAR(s.lookup(5 * deg, 7.5).coefficients.cl, (0.5 + 1.0 + 1.5 + 0.7) / 4, 1e-12);

    auto column_of = [](const std::string& text) {
        std::istringstream is(text);
        try {
            read_database_csv(is);
        } catch (const DatabaseFormatError& e) {
            return e.column();
        }
        return std::string("(no error)");
    };
    EXPECT_EQ(column_of("alpha_deg,mach,cl\n0,1,0.1\n"), "cd");
    EXPECT_EQ(column_of("mach,cl,cd\n1,0.1,0.2\n"), "alpha_deg");
    EXPECT_EQ(column_of("alpha_deg,cl,cd\n1,0.1,0.2\n"), "mach");
    EXPECT_EQ(column_of("alpha_deg,mach,cl,cd\n0,1,0.1,abc\n"), "cd");
    EXPECT_EQ(column_of("alpha_deg,mach,cl,cd\n0,1,0.1,0.2\n1,2,0.1,0.2\n"), "alpha_deg");  // not a full grid
}

TEST(AeroDatabase, MaxLiftToDragFindsThePeak) {
    AeroDatabase db;
    db.x = {1.0};
    for (int a = 0; a <= 30; a += 2) {
        db.alpha_rad.push_back(a * deg);
        const double ar = a * deg;
        // L/D = 3 - 50 (alpha - 0.15)^2 with C_D = 1: peak 3 at 0.15 rad (8.59 deg), between nodes.
        db.cl.push_back(3 - 50 * (ar - 0.15) * (ar - 0.15));
        db.cd.push_back(1.0);
    }
    const auto m = max_lift_to_drag(db, 1.0);
    EXPECT_NEAR(m.alpha_rad, 0.15, 1e-9);
    EXPECT_NEAR(m.lift_to_drag, 3.0, 0.01);
}

TEST(WaveriderModel, BridgesAtRunTimeEq413) {
    WaveriderCache cache;
    const auto model = cache.get_or_build(quick_settings(1));
    aga::FlowConditions flow;
    flow.airspeed_mps = 8000;
    flow.mach = 40;
    flow.temperature_k = 200;
    flow.gas_constant_j_kg_k = 287;
    flow.mean_free_path_m = 1e-6;  // Kn = 2e-7: continuum
    const double a = 10 * deg;
    const auto cont = model->evaluate(a, 0, flow);
    EXPECT_EQ(cont.bridging, 0.0);
    EXPECT_NEAR(cont.coefficients.cl, model->continuum().lookup(a, 40).coefficients.cl, 1e-15);
    const double s = 8000 / std::sqrt(2 * 287 * 200.0);
    flow.mean_free_path_m = std::numeric_limits<double>::infinity();
    const auto fm = model->evaluate(a, 0, flow);
    EXPECT_EQ(fm.bridging, 1.0);
    EXPECT_NEAR(fm.coefficients.cd, model->free_molecular().lookup(a, s).coefficients.cd, 1e-15);
    flow.mean_free_path_m = 5.0;  // Kn = 1 -> F = 0.5: the mean of the two
    const auto mid = model->evaluate(a, 0, flow);
    EXPECT_NEAR(mid.bridging, 0.5, 1e-12);
    EXPECT_NEAR(mid.coefficients.cd, 0.5 * (cont.coefficients.cd + fm.coefficients.cd), 1e-12);
    EXPECT_NEAR(model->coefficients(a, 0, flow).cl, mid.coefficients.cl, 0.0);
    // Outside the Mach grid: clamped and flagged.
    flow.mean_free_path_m = 0.0;
    flow.mach = 80;
    EXPECT_TRUE(model->evaluate(a, 0, flow).continuum_clamped);
    // The free-molecular regime has far lower L/D than the continuum one (shear drag).
    EXPECT_LT(fm.coefficients.cl / fm.coefficients.cd, cont.coefficients.cl / cont.coefficients.cd);
}

TEST(WaveriderModel, FreeMolecularTableOverVelocity) {
    // The seed's SPARTA database was over velocity: such a table is read at the airspeed.
    const auto built = build_waverider_aerodynamics(quick_settings(1));
    AeroDatabase fm;
    fm.regime = "free_molecular";
    fm.axis = DatabaseAxis::velocity_mps;
    fm.alpha_rad = {0.0, 10 * deg};
    fm.x = {4000.0, 8000.0};
    fm.cl = {0.1, 0.2, 0.3, 0.4};
    fm.cd = {1.0, 1.0, 1.0, 1.0};
    fm.cs = {0, 0, 0, 0};
    const auto m = assemble_aerodynamics(built->continuum(), fm, built->properties(), 2.0, "test");
    aga::FlowConditions flow;
    flow.airspeed_mps = 6000;
    flow.mach = 25;
    flow.mean_free_path_m = std::numeric_limits<double>::infinity();
    EXPECT_NEAR(m->coefficients(5 * deg, 0, flow).cl, 0.25, 1e-12);
    EXPECT_NEAR(*m->alpha_at_max_lift_to_drag_rad(), *built->alpha_at_max_lift_to_drag_rad(), 0.5 * deg);
}

TEST(WaveriderModel, CacheReturnsTheSameModel) {
    WaveriderCache cache(2);
    const auto a = make_waverider_aerodynamics(quick_settings(1), &cache);
    const auto b = make_waverider_aerodynamics(quick_settings(1), &cache);
    EXPECT_EQ(a.get(), b.get());
    EXPECT_EQ(cache.builds(), 1u);
    const auto c = make_waverider_aerodynamics(quick_settings(3), &cache);
    EXPECT_NE(a.get(), c.get());
    EXPECT_EQ(cache.builds(), 2u);
    make_waverider_aerodynamics(quick_settings(2), &cache);
    EXPECT_EQ(cache.size(), 2u);  // bounded
}

TEST(WaveriderModel, Table41ConfigurationsInContinuum) {
    // Section 4.4 / Fig. 4.9b, continuum at M = 40: configurations 1 and 3 have almost identical
    // L/D curves, configuration 2 (large frontal area) a much lower L/D. The modified Newtonian
    // method has no skin friction, so its L/D is far above the free-molecular values of Table 4.1;
    // it puts configuration 3 0.4 % above configuration 1 (converged in the mesh), so the ordering
    // of 1 and 3 is checked only as "within 1 %" (see docs/aerodynamics.md).
    double ld[3];
    for (int c = 1; c <= 3; ++c) {
        const auto m = build_waverider_aerodynamics(quick_settings(c));
        ld[c - 1] = m->properties().max_lift_to_drag;
        const double a = *m->alpha_at_max_lift_to_drag_rad();
        std::printf(
            "configuration %d: M=40 max L/D %.4f at alpha %.2f deg (C_L %.4f, C_D %.4f); V %.4f m^3; %zu "
            "panels\n",
            c, ld[c - 1], a / deg, m->properties().cl_at_max_lift_to_drag,
            m->properties().cd_at_max_lift_to_drag, m->properties().volume_m3, m->properties().panels);
        // The optimum lies where the lower surface is slightly inclined: -theta < alpha < 0.
        EXPECT_GT(a, -table_4_1_configuration(c).wedge_angle_rad);
        EXPECT_LT(a, 0.0);
        // The refined optimum is at least as good as every grid angle.
        for (std::size_t i = 0; i < m->continuum().alpha_rad.size(); ++i) {
            const auto k = m->continuum().lookup(m->continuum().alpha_rad[i], 40).coefficients;
            EXPECT_LE(k.cl / k.cd, ld[c - 1] * (1 + 1e-6));
        }
    }
    EXPECT_NEAR(ld[0] / ld[2], 1.0, 0.01);
    EXPECT_LT(ld[1], 0.5 * ld[0]);
    EXPECT_LT(ld[1], 0.5 * ld[2]);
}

TEST(WaveriderModel, Configuration1DatabaseIsFast) {
    // The target (docs/aerodynamics.md, "Performance"): 41 alpha x 20 Mach on >= 2000 panels in
    // under 1 s (Release); checked with slack here (shared CI machine), the figure is printed.
    WaveriderSettings s;
    s.geometry = table_4_1_configuration(1);
    const auto t0 = std::chrono::steady_clock::now();
    const auto m = build_waverider_aerodynamics(s);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(m->continuum().alpha_rad.size(), 41u);
    EXPECT_EQ(m->continuum().x.size(), 20u);
    EXPECT_GE(m->properties().panels, 2000u);
    std::printf(
        "configuration-1 databases (41 x 20 continuum + 41 x 15 free molecular, %zu panels): %.3f s\n",
        m->properties().panels, wall);
    EXPECT_LT(wall, 5.0);
    aga::FlowConditions flow;
    flow.mach = 23.3;
    flow.mean_free_path_m = 0.3;
    flow.airspeed_mps = 7000;
    flow.temperature_k = 210;
    flow.gas_constant_j_kg_k = 191;
    const int n = 1000000;
    double sink = 0;
    const auto t1 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sink += m->coefficients((i % 300) * 0.001, 0, flow).cl;
    const double per = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() / n;
    std::printf("bridged look-up (transition, two tables): %.1f ns (checksum %g)\n", per * 1e9, sink);
    EXPECT_LT(per, 2e-6);
    const auto& db = m->continuum();
    const auto t2 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) sink += db.lookup((i % 300) * 0.001, 5.0 + (i % 7)).coefficients.cd;
    const double per_db = std::chrono::duration<double>(std::chrono::steady_clock::now() - t2).count() / n;
    std::printf("single-table look-up: %.1f ns (checksum %g)\n", per_db * 1e9, sink);
    EXPECT_LT(per_db, 2e-6);
}
