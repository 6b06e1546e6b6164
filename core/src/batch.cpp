#include "aga/batch.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <variant>

#include "aga/constants.hpp"
#include "aga/executor.hpp"
#include "aga/heating.hpp"
#include "lanes/lane_kernel.hpp"
#include "lanes/lane_setup.hpp"
#include "lanes/stepped_pass.hpp"

namespace aga {

namespace lanes {

LaneSetup lane_setup(const SimulationSettings& s, const PassModels& models) {
    LaneSetup u;
    LaneModel& m = u.model;
    const BodyConstants& b = s.body;
    m.mu = b.mu_m3_s2;
    if (s.perturbations.j2 && b.j2 != 0.0) {
        const double rp = b.equatorial_radius_m;
        m.j2_factor = -1.5 * b.mu_m3_s2 * b.j2 * rp * rp;  // the scalar code's product, in its order
    }
    m.radius = b.radius_m;
    m.omega = b.rotation_rate_rad_s;
    const AtmosphereSettings& a = s.atmosphere;
    if (a.model == AtmosphereSettings::Model::tabulated) {
        m.tabulated = true;
        u.altitude = a.table.altitude_m;
        for (double r : a.table.density_kg_m3) u.log_rho.push_back(std::log(r));
        m.table_altitude = u.altitude.data();
        m.table_log_rho = u.log_rho.data();
        m.table_rows = u.altitude.size();
        m.table_scale = a.density_scale;
        m.log_table_scale = std::log(a.density_scale);
    } else {
        m.rho_factor = a.density_scale * a.exponential.rho0_kg_m3;
        m.h0 = a.exponential.h0_m;
        m.scale_height = a.exponential.scale_height_m;
        m.log_rho_factor = std::log(m.rho_factor);
    }
    m.reference_area = s.vehicle.reference_area_m2;
    m.mass = s.vehicle.mass_kg;
    const AeroCoefficients c = models.aerodynamics->coefficients(0.0, 0.0, FlowConditions{});
    m.cl = c.cl * s.vehicle.cl_scale;
    m.cd = c.cd * s.vehicle.cd_scale;
    m.cs = c.cs;
    m.k_c = s.heating.convective_coefficient;
    m.nose_radius = s.vehicle.nose_radius_m;
    m.leading_edge_radius = s.heating.leading_edge_radius_m;
    m.g0 = constants::g0;
    if (s.heating.radiative == RadiativeModel::mars) {
        // RadiativeHeatFlux's factors, the same expression.
        m.radiative_mars = true;
        m.radiative_factor_nose = 2.35e8 * std::pow(s.vehicle.nose_radius_m, 0.526);
        m.radiative_factor_leading_edge = 2.35e8 * std::pow(s.heating.leading_edge_radius_m, 0.526);
        m.velocity_function = [](double v, bool extrapolate) {
            return tauber_sutton_f(RadiativeModel::mars, v, extrapolate);
        };
        m.extrapolate_table = s.heating.extrapolate_radiative_table;
    }
    const ButcherTableau& t = butcher_tableau(IntegratorMethod::rkf45);
    for (int i = 0; i < LaneModel::stages; ++i) {
        const auto ii = static_cast<std::size_t>(i);
        for (int j = 0; j < LaneModel::stages; ++j) m.a[i][j] = t.a[ii][static_cast<std::size_t>(j)];
        m.b[i] = t.b[ii];
        m.db[i] = t.b[ii] - t.b_hat[ii];
    }
    m.atol = s.integrator.tolerance.absolute;
    m.rtol = s.integrator.tolerance.relative;
    const auto rule = summary_rule_fractions();
    m.rule_s[0] = rule[0];
    m.rule_s[1] = rule[1];
    return u;
}

}  // namespace lanes

namespace {

using lanes::lane_setup;
using lanes::LaneSetup;

// The built models are those of the settings, unwrapped: the density at a few altitudes is the
// lanes' scalar form's to the bit, and the coefficients do not depend on attitude or flow.
bool models_match(const SimulationSettings& s, const PassModels& models) {
    const LaneSetup u = lane_setup(s, models);
    for (double h : {-1e3, 0.0, 37e3, 81.5e3, 160e3, 400e3})
        if (lanes::lane_density(u.model, h) != models.atmosphere->density(h)) return false;
    const AeroCoefficients c0 = models.aerodynamics->coefficients(0.0, 0.0, FlowConditions{});
    const AeroCoefficients c1 = models.aerodynamics->coefficients(0.3, 0.1, FlowConditions{});
    return c0.cl == c1.cl && c0.cd == c1.cd && c0.cs == c1.cs;
}

lanes::StepKernel kernel_for(LaneIsa isa) {
    if (isa == LaneIsa::automatic) isa = lane_isa();
    return isa == LaneIsa::avx2 ? &lanes::avx2::step : &lanes::baseline::step;
}

AeroState aero_of(const lanes::LaneAeroBlock& b, int l, const lanes::LaneModel& m) {
    AeroState a;
    a.altitude_m = b.altitude[l];
    a.density_kg_m3 = b.density[l];
    a.airspeed_mps = b.airspeed[l];
    a.mach = std::numeric_limits<double>::quiet_NaN();  // as Dynamics::outputs leaves them
    a.knudsen_mean_free_path_m = b.density[l] > 0.0 ? std::numeric_limits<double>::quiet_NaN()
                                                    : std::numeric_limits<double>::infinity();
    if (b.density[l] > 0.0) {
        a.cl = m.cl;
        a.cd = m.cd;
        a.cs = m.cs;
    }
    a.lift_acc_mps2 = b.lift[l];
    a.drag_acc_mps2 = b.drag[l];
    a.g_load = b.g_load[l];
    a.convective_w_m2 = b.convective[l];
    a.radiative_w_m2 = b.radiative[l];
    a.leading_edge_w_m2 = b.leading_edge[l];
    return a;
}

// One lane: the case it flies and where its current step stands (Pass::step's variables).
struct Lane {
    std::size_t case_index = 0;
    SimulationSettings settings;
    std::optional<lanes::SteppedPass> pass;
    double cos_bank = 1.0, sin_bank = 0.0;
    bool fresh = true;  // the next attempt starts a step
    double remaining = 0.0, h_try = 0.0, t_end = 0.0;
    bool clipped = false, rejected = false;
};

// The cases [first, last) in one set of lanes, refilled in case order.
void run_block(const LaneSetup& u, const SimulationSettings& settings, const PassModels& models,
               std::span<const BatchCase> cases, std::size_t first, std::size_t last,
               lanes::StepKernel kernel, std::vector<SimulationResult>& results) {
    constexpr int w = lanes::width;
    const ButcherTableau& tab = butcher_tableau(IntegratorMethod::rkf45);
    const double t_limit = settings.integrator.max_time_s;
    std::array<Lane, w> lane;
    std::array<bool, w> active{};
    std::size_t next = first;
    auto refill = [&](int l) {
        Lane& ln = lane[static_cast<std::size_t>(l)];
        active[static_cast<std::size_t>(l)] = false;
        ln.pass.reset();
        if (next == last) return;
        ln.case_index = next++;
        ln.settings = settings;
        ln.settings.initial_state = cases[ln.case_index].initial_state;
        const ControlCommand& c = cases[ln.case_index].command;
        ln.pass.emplace(ln.settings, models, c);
        // lane_support admitted the model, so every case flies free steps with the summary on them.
        if (!ln.pass->free_constant())
            throw std::logic_error("simulate_batch: a case is not a free constant-law pass");
        const HeldCommand held(c);
        ln.cos_bank = held.cos_bank;
        ln.sin_bank = held.sin_bank;
        ln.fresh = true;
        active[static_cast<std::size_t>(l)] = true;
    };
    for (int l = 0; l < w; ++l) refill(l);
    lanes::LaneBlock b;
    while (std::any_of(active.begin(), active.end(), [](bool a) { return a; })) {
        int any = 0;
        for (int l = 0; l < w; ++l) {
            const auto li = static_cast<std::size_t>(l);
            if (!active[li]) continue;
            any = l;
            Lane& ln = lane[li];
            lanes::SteppedPass& p = *ln.pass;
            if (ln.fresh) {
                ln.remaining = t_limit - p.t();
                ln.h_try = std::min(p.h(), ln.remaining);
                ln.clipped = ln.h_try < p.h();
                ln.rejected = false;
                ln.fresh = false;
            }
            ln.t_end = (ln.h_try == ln.remaining) ? t_limit : p.t() + ln.h_try;
            for (int i = 0; i < 6; ++i) {
                b.y[i][l] = p.y()[i];
                b.k1[i][l] = p.k1()[i];
            }
            b.h[l] = ln.h_try;
            b.h_dense[l] = ln.t_end - p.t();
            b.cos_bank[l] = ln.cos_bank;
            b.sin_bank[l] = ln.sin_bank;
        }
        // An idle lane computes a copy of a working one (its results unread): no stale values
        // that could be slow (subnormal) or trap.
        for (int l = 0; l < w; ++l) {
            if (active[static_cast<std::size_t>(l)]) continue;
            for (int i = 0; i < 6; ++i) {
                b.y[i][l] = b.y[i][any];
                b.k1[i][l] = b.k1[i][any];
            }
            b.h[l] = b.h[any];
            b.h_dense[l] = b.h_dense[any];
            b.cos_bank[l] = b.cos_bank[any];
            b.sin_bank[l] = b.sin_bank[any];
        }
        kernel(u.model, b);
        for (int l = 0; l < w; ++l) {
            const auto li = static_cast<std::size_t>(l);
            if (!active[li]) continue;
            Lane& ln = lane[li];
            lanes::SteppedPass& p = *ln.pass;
            auto end_lane = [&] {
                results[ln.case_index] = p.finish();
                refill(l);
            };
            // Pass::step and Pass::accepted_step, for this lane.
            double err = b.err[l];
            State y_new, k_end;
            for (int i = 0; i < 6; ++i) {
                y_new[i] = b.y_new[i][l];
                k_end[i] = b.k_end[i][l];
            }
            if (!(err <= 1.0 && y_new.allFinite())) {
                p.add_evaluations(lanes::LaneModel::stages - 1);
                ln.rejected = true;
                p.count_rejected();
                ln.h_try *= std::isfinite(err) ? step_factor(tab, err) : 0.2;
                if (p.collapsed(ln.h_try)) end_lane();
                continue;
            }
            p.add_evaluations(lanes::LaneModel::stages);  // the stages and the end's derivative
            if (p.next_instant() < ln.t_end) {
                // The interpolant is used inside this step (an instant passed over, or visited
                // when the step stops): its defect is held to the tolerance too.
                p.add_evaluations(1);
                const double est = b.defect[l];
                if (est <= 1.0) {
                    err = std::max(err, std::pow(est, 8.0 / 6.0));
                } else {
                    ln.rejected = true;
                    p.count_rejected();
                    ln.h_try *= std::clamp(0.9 * std::pow(est, -1.0 / 6.0), 0.2, 0.9);
                    ln.clipped = false;
                    if (p.collapsed(ln.h_try)) end_lane();
                    continue;
                }
            }
            const double h_next = ln.h_try * step_factor(tab, err);
            p.set_h((ln.clipped && !ln.rejected) ? std::max(p.h(), h_next) : h_next);
            lanes::LaneStepOutputs out;
            out.end = aero_of(b.end, l, u.model);
            out.interior[0] = aero_of(b.interior[0], l, u.model);
            out.interior[1] = aero_of(b.interior[1], l, u.model);
            if (p.advance(ln.t_end, y_new, k_end, out))
                end_lane();
            else
                ln.fresh = true;
        }
    }
}

void run_scalar(const SimulationSettings& settings, const PassModels& models,
                std::span<const BatchCase> cases, std::size_t first, std::size_t last,
                std::vector<SimulationResult>& results) {
    for (std::size_t i = first; i < last; ++i) {
        SimulationSettings s = settings;
        s.initial_state = cases[i].initial_state;
        ConstantController c(cases[i].command);
        results[i] = simulate(s, models, c);
    }
}

}  // namespace

std::string lane_support(const SimulationSettings& s, const PassModels& models) {
    if (s.integrator.method != IntegratorMethod::rkf45) return "the integrator is not rkf45";
    if (s.integrator.steps != StepMode::free) return "the steps are not free";
    if (s.record_trajectory) return "the trajectory is recorded";
    if (s.atmosphere.model == AtmosphereSettings::Model::none) return "there is no atmosphere";
    if (!std::holds_alternative<ConstantAerodynamicsSettings>(s.vehicle.aerodynamics))
        return "the aerodynamic coefficients are not constant";
    if (!s.perturbations.third_bodies.empty()) return "there are third bodies";
    if (s.body.geodetic_altitude) return "the altitude is geodetic";
    if (s.heating.radiative != RadiativeModel::none && s.heating.radiative != RadiativeModel::mars)
        return "the radiative heating is not Mars's";
    if (!models.atmosphere || !models.aerodynamics) return "the models are not built";
    if (models.aerodynamics->reads_flow_conditions()) return "the aerodynamics read the flow";
    if (!models_match(s, models)) return "the models are not those of the settings";
    return {};
}

LaneIsa lane_isa() {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") ? LaneIsa::avx2 : LaneIsa::baseline;
}

std::vector<SimulationResult> simulate_batch(const SimulationSettings& settings, const PassModels& models,
                                             std::span<const BatchCase> cases, const BatchOptions& options) {
    std::vector<SimulationResult> results(cases.size());
    const bool in_lanes = lane_support(settings, models).empty();
    const std::size_t block = std::max<std::size_t>(options.block_cases, 1);
    const std::size_t n_blocks = (cases.size() + block - 1) / block;
    std::optional<LaneSetup> setup;
    if (in_lanes) setup = lane_setup(settings, models);
    const lanes::StepKernel kernel = kernel_for(options.isa);
    parallel_for(
        n_blocks,
        [&](std::size_t k) {
            const std::size_t first = k * block, last = std::min(cases.size(), first + block);
            if (in_lanes)
                run_block(*setup, settings, models, cases, first, last, kernel, results);
            else
                run_scalar(settings, models, cases, first, last, results);
        },
        with_threads(options.threads));
    return results;
}

}  // namespace aga
