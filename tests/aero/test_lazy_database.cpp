// Tables filled on demand (aga/aero/lazy_database.hpp): a waverider model computes only the cells
// its look-ups read, each equal bit for bit to the value of a table filled up front, from any
// number of threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <thread>
#include <vector>

#include "aga/aero/lazy_database.hpp"
#include "aga/aero/waverider_aerodynamics.hpp"

using namespace aga::aero;

namespace {
constexpr double deg = std::numbers::pi / 180.0;

WaveriderSettings settings() {
    WaveriderSettings s;
    s.geometry = table_4_1_configuration(1);
    s.mesh.streamwise_stations = 12;
    s.mesh.spanwise_intervals = 8;
    return s;  // the default grids: 41 x 20 continuum and 41 x 15 free-molecular cells
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_table(const AeroDatabase& a, const AeroDatabase& b) {
    ASSERT_EQ(a.cl.size(), b.cl.size());
    for (std::size_t k = 0; k < a.cl.size(); ++k) {
        EXPECT_TRUE(same_bits(a.cl[k], b.cl[k])) << k;
        EXPECT_TRUE(same_bits(a.cd[k], b.cd[k])) << k;
        EXPECT_TRUE(same_bits(a.cs[k], b.cs[k])) << k;
    }
}

aga::FlowConditions flow_at(double mach, double mean_free_path_m) {
    aga::FlowConditions f;
    f.mach = mach;
    f.airspeed_mps = 250.0 * mach;
    f.temperature_k = 160.0;
    f.gas_constant_j_kg_k = 191.0;
    f.mean_free_path_m = mean_free_path_m;
    return f;
}
}  // namespace

TEST(LazyAeroDatabase, ComputesOnlyTheCellsALookupReads) {
    int calls = 0;
    AeroDatabase grid;
    grid.alpha_rad = {0.0, 0.1, 0.2, 0.3};
    grid.x = {1.0, 2.0, 4.0};
    const LazyAeroDatabase t(grid, [&](double a, double x) {
        ++calls;
        return aga::AeroCoefficients{a + x, a * x, -a};
    });
    EXPECT_EQ(t.cells(), 12u);
    EXPECT_EQ(t.cells_computed(), 0u);
    // Inside a cell: its four corners, and the bilinear value of a bilinear function is exact.
    const auto in = t.lookup(0.15, 3.0);
    EXPECT_EQ(t.cells_computed(), 4u);
    EXPECT_NEAR(in.coefficients.cl, 3.15, 1e-15);
    EXPECT_NEAR(in.coefficients.cd, 0.45, 1e-15);
    EXPECT_FALSE(in.clamped);
    // On a node the neighbours with weight zero are read (and so filled) too, (0.1, 2) once.
    EXPECT_NEAR(t.lookup(0.0, 1.0).coefficients.cl, 1.0, 1e-15);
    EXPECT_EQ(t.cells_computed(), 7u);
    EXPECT_EQ(calls, 7);
    EXPECT_TRUE(t.lookup(0.5, 9.0).clamped);
    const AeroDatabase& full = t.complete();
    EXPECT_EQ(t.cells_computed(), 12u);
    EXPECT_EQ(calls, 12);
    EXPECT_DOUBLE_EQ(full.cl[full.index(3, 2)], 0.3 + 4.0);
}

TEST(LazyAeroDatabase, AGivenTableIsComplete) {
    AeroDatabase db;
    db.alpha_rad = {0.0, 1.0};
    db.x = {1.0, 2.0};
    db.cl = {1, 2, 3, 4};
    db.cd = {1, 1, 1, 1};
    const LazyAeroDatabase t(db);
    EXPECT_EQ(t.cells_computed(), 4u);
    EXPECT_TRUE(t.complete().cs.empty());  // as given: C_S reads as zero
    EXPECT_EQ(t.lookup(0.5, 1.5).coefficients.cl, db.lookup(0.5, 1.5).coefficients.cl);
    EXPECT_EQ(t.lookup(0.5, 1.5).coefficients.cs, 0.0);
}

TEST(LazyAeroDatabase, AWaveriderPassAtOneAngleFillsTwoRowsAndEqualsTheEagerTables) {
    const WaveriderSettings s = settings();
    const auto model = build_waverider_aerodynamics(s);
    const auto& cont = *model->continuum_table();
    const auto& free = *model->free_molecular_table();
    // The build reads the two highest-Mach columns for the maximum L/D (Properties).
    EXPECT_EQ(cont.cells_computed(), 2 * s.grids.alpha_deg.size());
    EXPECT_EQ(free.cells_computed(), 0u);
    // A pass at 7.5 deg over every Mach and Knudsen number the grids hold.
    for (double m = 1.0; m <= 45.0; m += 0.25)
        for (double lambda : {0.0, 0.05, 0.5, 5.0, 1e3}) model->evaluate(7.5 * deg, 0.0, flow_at(m, lambda));
    EXPECT_LE(cont.cells_computed(), 2 * s.grids.alpha_deg.size() + 2 * s.grids.mach.size());
    EXPECT_LE(free.cells_computed(), 2 * s.grids.speed_ratio.size());
    EXPECT_GT(free.cells_computed(), 0u);

    // Every cell, filled lazily, is the eager tabulation's value bit for bit.
    const auto panels = make_panels(make_waverider_mesh(s.geometry, s.mesh));
    const double s_ref = waverider_planform_area(s.geometry);
    expect_same_table(model->continuum(),
                      make_continuum_database(panels, s_ref, s.grids.alpha_deg, s.grids.mach, s.continuum));
    expect_same_table(model->free_molecular(),
                      make_free_molecular_database(panels, s_ref, s.grids.alpha_deg, s.grids.speed_ratio,
                                                   s.free_molecular));
    // And so are the properties (refined on the same cells).
    const AeroDatabase eager =
        make_continuum_database(panels, s_ref, s.grids.alpha_deg, s.grids.mach, s.continuum);
    const MaxLiftToDrag best = refine_max_lift_to_drag(panels, s_ref, eager, eager.x.back(), s.continuum);
    EXPECT_TRUE(same_bits(model->properties().alpha_at_max_lift_to_drag_rad, best.alpha_rad));
    EXPECT_TRUE(same_bits(model->properties().max_lift_to_drag, best.lift_to_drag));
}

TEST(LazyAeroDatabase, ThreadsSharingAModelReadTheSameValues) {
    const auto model = build_waverider_aerodynamics(settings());
    const auto reference = build_waverider_aerodynamics(settings());
    reference->complete_tables();
    std::vector<std::thread> threads;
    std::vector<int> mismatches(4, 0);
    for (int t = 0; t < 4; ++t)
        threads.emplace_back([&, t] {
            for (int i = 0; i < 400; ++i) {
                const double a = (-10.0 + 0.1 * ((i * 7 + t * 13) % 400)) * deg;
                const auto f = flow_at(1.0 + 0.1 * ((i * 11 + t) % 420), i % 3 == 0 ? 0.0 : 0.3 * (i % 17));
                const auto x = model->evaluate(a, 0.0, f).coefficients;
                const auto y = reference->evaluate(a, 0.0, f).coefficients;
                if (!same_bits(x.cl, y.cl) || !same_bits(x.cd, y.cd) || !same_bits(x.cs, y.cs))
                    ++mismatches[t];
            }
        });
    for (auto& th : threads) th.join();
    for (int t = 0; t < 4; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
}
