// The summary's heat loads and peaks against an independent reference. On free steps
// (core/src/simulator.cpp, Pass::summarise_step) they are a Lobatto quadrature on each step's
// interpolant and the maxima located on it; with steps on the instants, the trapezoid over the
// step ends and the maxima there (Pass::node). The reference is the same pass at tolerance 1e-12
// with steps ending every 1/64 s and every state sampled, the heat load by composite Simpson over
// the samples and each peak by the parabola through the three samples about the largest. The
// definition on the 0.25 s instants (a trapezoid over them, maxima taken there) is computed here
// from the reference's samples: free steps are far below its error and fail at its level, steps
// on the instants are that definition.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "aga/simulator.hpp"
#include "mars_pass.hpp"

using namespace aga;

namespace {

constexpr double fine_interval_s = 1.0 / 64.0;
constexpr int per_instant = 16;  // fine samples per 0.25 s instant

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

SimulationSettings pass(double speed, double fpa_deg, RadiativeModel radiative) {
    SimulationSettings s = aga::testing::mars_constant_pass(speed, fpa_deg);
    s.heating.radiative = radiative;
    s.heating.leading_edge_radius_m = 0.1;
    s.record_trajectory = false;
    return s;
}

using Field = std::function<double(const AeroState&)>;

struct Reference {
    std::vector<Sample> samples;  // every 1/64 s, then the end
};

Reference reference(SimulationSettings s, double bank_deg) {
    s.integrator.method = IntegratorMethod::rkf78;
    s.integrator.tolerance = {1e-12, 1e-12};
    s.integrator.guidance_interval_s = fine_interval_s;
    s.integrator.output_interval_s = fine_interval_s;
    s.record_trajectory = true;
    const SimulationResult r = aga::testing::fly_constant_bank(s, StepMode::guidance_instants, bank_deg);
    EXPECT_EQ(r.summary.exit_reason, ExitReason::exited_atmosphere);
    return {r.samples};
}

// The integral of a field over samples taken every `stride` fine samples (and the end): composite
// Simpson on the pairs of uniform intervals (trapezoid on an odd one left and the partial last),
// or the trapezoid throughout.
double integral(const std::vector<Sample>& smp, const Field& f, int stride, bool simpson) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i + 1 < smp.size(); i += static_cast<std::size_t>(stride)) idx.push_back(i);
    idx.push_back(smp.size() - 1);
    double sum = 0.0;
    std::size_t k = 0;
    const std::size_t last_uniform = idx.size() - 2;  // the interval to the end is partial
    while (k < last_uniform) {
        const Sample &a = smp[idx[k]], &b = smp[idx[k + 1]];
        if (simpson && k + 2 <= last_uniform) {
            const Sample& c = smp[idx[k + 2]];
            sum += (c.time_s - a.time_s) / 6.0 * (f(a.aero) + 4.0 * f(b.aero) + f(c.aero));
            k += 2;
        } else {
            sum += 0.5 * (b.time_s - a.time_s) * (f(a.aero) + f(b.aero));
            ++k;
        }
    }
    const Sample &a = smp[idx[k]], &b = smp[idx[k + 1]];
    return sum + 0.5 * (b.time_s - a.time_s) * (f(a.aero) + f(b.aero));
}

// The largest value of a field over samples every `stride`, refined (refine) by the vertex of the
// parabola through the largest and its neighbours.
double peak(const std::vector<Sample>& smp, const Field& f, int stride, bool refine) {
    std::size_t best = 0;
    for (std::size_t i = 0; i < smp.size(); i += static_cast<std::size_t>(stride))
        if (f(smp[i].aero) > f(smp[best].aero)) best = i;
    const double m = f(smp[best].aero);
    if (!refine || best == 0 || best + 1 >= smp.size()) return m;
    const double y0 = f(smp[best - 1].aero), y1 = m, y2 = f(smp[best + 1].aero);
    const double denom = y0 - 2.0 * y1 + y2;
    return denom < 0.0 ? y1 - 0.125 * (y2 - y0) * (y2 - y0) / denom : m;
}

// A summary quantity: the field of the samples it is the integral (heat loads) or the maximum of,
// and where the summary keeps it.
struct Quantity {
    std::string what;
    Field field;
    bool integral;
    double PassSummary::*summary;
};

Field member(double AeroState::*m) {
    return [m](const AeroState& a) { return a.*m; };
}

std::vector<Quantity> quantities() {
    const Field flux = [](const AeroState& a) { return a.convective_w_m2 + a.radiative_w_m2; };
    const Field leading_edge = member(&AeroState::leading_edge_w_m2);
    return {
        {"heat_load", flux, true, &PassSummary::heat_load_j_m2},
        {"leading_edge_heat_load", leading_edge, true, &PassSummary::leading_edge_heat_load_j_m2},
        {"max_g_load", member(&AeroState::g_load), false, &PassSummary::max_g_load},
        {"max_heat_flux", flux, false, &PassSummary::max_heat_flux_w_m2},
        {"max_convective", member(&AeroState::convective_w_m2), false, &PassSummary::max_convective_w_m2},
        {"max_radiative", member(&AeroState::radiative_w_m2), false, &PassSummary::max_radiative_w_m2},
        {"max_leading_edge", leading_edge, false, &PassSummary::max_leading_edge_heat_flux_w_m2},
    };
}

}  // namespace

TEST(SummaryAccuracy, FreeStepsAreFarMoreAccurateThanTheInstantsStepsOnTheInstantsAreThem) {
    // Mars passes flown as sweep cases and Monte Carlo samples fly them (free steps, nothing
    // recorded) with each method at 1e-10, and with steps on the instants: a 6 km/s entry lift up
    // and a 9 km/s entry lift down with convective heating (smooth in time), and the 9 km/s entry
    // with the radiative correlation too, whose Table 4.3 is interpolated linearly in the airspeed
    // (a kink every 200 m/s, where a rule of any order is only second-order accurate).
    struct Case {
        double speed, fpa, bank;
        RadiativeModel radiative;
    };
    for (const Case c :
         {Case{6000.0, -10.5, 0.0, RadiativeModel::none}, Case{9000.0, -11.0, 180.0, RadiativeModel::none},
          Case{9000.0, -11.0, 180.0, RadiativeModel::mars}}) {
        const SimulationSettings s = pass(c.speed, c.fpa, c.radiative);
        const Reference ref = reference(s, c.bank);
        const bool smooth = c.radiative == RadiativeModel::none;
        for (const auto& [method, mode] : {std::pair{IntegratorMethod::rkf45, StepMode::free},
                                           std::pair{IntegratorMethod::rkf78, StepMode::free},
                                           std::pair{IntegratorMethod::rkf45, StepMode::guidance_instants}}) {
            SimulationSettings flown = s;
            flown.integrator.method = method;
            const SimulationResult r = aga::testing::fly_constant_bank(flown, mode, c.bank);
            ASSERT_EQ(r.summary.exit_reason, ExitReason::exited_atmosphere);
            for (const Quantity& q : quantities()) {
                if (smooth && q.what == "max_radiative") continue;  // none
                const double truth = q.integral ? integral(ref.samples, q.field, 1, true)
                                                : peak(ref.samples, q.field, 1, true);
                const double on_instants = q.integral ? integral(ref.samples, q.field, per_instant, false)
                                                      : peak(ref.samples, q.field, per_instant, false);
                const double err_new = rel(r.summary.*q.summary, truth);
                const double err_old = rel(on_instants, truth);
                std::printf(
                    "%4.0f m/s %-9s %s %-17s %-22s now %.2e  on the 0.25 s instants %.2e\n", c.speed,
                    smooth ? "conv." : "conv.+rad.", method == IntegratorMethod::rkf45 ? "rkf45" : "rkf78",
                    mode == StepMode::free ? "free" : "guidance_instants", q.what.c_str(), err_new, err_old);
                SCOPED_TRACE(q.what + " at " + std::to_string(c.speed) + " m/s");
                // The former definition's error is that of a trapezoid (O(h^2)) or of a sampled
                // maximum (O(h^2) of the sampling interval): 1e-7 to 1e-5 of the value here,
                // which the bounds below fail. The reference is good to ~1e-11 (Simpson and the
                // parabola on 1/64 s) where the flux is smooth.
                EXPECT_GT(err_old, 1e-7);
                if (mode == StepMode::guidance_instants) {
                    // Steps on the instants keep the former definition (the guided passes' summary,
                    // at no cost per step): the trapezoid over the step ends and the maxima there,
                    // the 0.25 s instants among them, so the error is the instants' own.
                    EXPECT_LT(rel(r.summary.*q.summary, on_instants), err_old / 10.0);
                } else if (q.integral && !smooth) {
                    // The table's kinks bound both rules; the steps' is still the more accurate.
                    EXPECT_LT(err_new, err_old / 2.0);
                } else {
                    EXPECT_LT(err_new, 2e-9);
                    EXPECT_LT(err_new, err_old / 100.0);
                }
            }
        }
    }
}
