// The predictor-corrector law (aga/guidance/predictor_corrector.hpp): its prediction against the
// flown pass (the invariant), and the cases of Table 9.1 of Hess, "Aerogravity assists" (MSc
// thesis, TU Delft, Chapter 9) flown by it and by the drag-tracking law side by side.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <vector>

#include "aga/api/job.hpp"
#include "aga/api/simulate_spec.hpp"
#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/flight_parameters.hpp"
#include "aga/guidance/control_settings.hpp"
#include "aga/guidance/predictor_corrector.hpp"
#include "sampled_peak.hpp"

using aga::api::json;
namespace g = aga::guidance;

namespace {

constexpr double deg = aga::constants::deg;

// The Mars 9 km/s pass of Table 9.1 as the project lays it out (docs/guidance.md): entry at
// -11.5 deg, the reference a node profile of |sigma| = 110 deg with 1 deg inclination reversals.
aga::api::SimulateSpec mars_spec(bool j2 = true, bool sun = false) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    json j = json::parse(in);
    json spec = j["spec"];
    spec["initial_state"]["flight_path_angle_deg"] = -11.5;
    spec["perturbations"] = {{"j2", j2}, {"sun", sun}};
    spec["control"] = {{"type", "drag_tracking"},
                       {"reference",
                        {{"type", "nodes"},
                         {"bank_deg", {110, 110, 110, 110, 110, 110}},
                         {"reversal", {{"mode", "inclination"}, {"threshold_deg", 1.0}}}}},
                       {"bank_rate_deg_s", 20},
                       {"exit_guidance", "lateral"}};
    return aga::api::read_simulate_spec(spec, {});
}

aga::State with_flight_path_angle(const aga::SimulationSettings& s, double fpa_rad) {
    const double w = s.body.rotation_rate_rad_s, R = s.body.radius_m;
    aga::FlightParameters fp = aga::flight_parameters(s.initial_state, 0.0, w, R);
    fp.flight_path_angle_rad = fpa_rad;
    return aga::inertial_state(fp, 0.0, w, R);
}

// A density profile unlike the exponential one the onboard model assumes, in place of the
// seed's GRAM row: 15 % denser, with +-10 % waves of 6 km and 17 km wavelength over altitude.
class PerturbedAtmosphere final : public aga::Atmosphere {
public:
    explicit PerturbedAtmosphere(aga::AtmospherePtr inner) : m_inner(std::move(inner)) {}
    double factor(double h) const {
        return 1.15 * (1.0 + 0.06 * std::sin(2.0 * std::numbers::pi * h / 6e3) +
                       0.04 * std::sin(2.0 * std::numbers::pi * h / 17e3 + 1.0));
    }
    aga::AtmosphereProperties properties(double h) const override {
        aga::AtmosphereProperties p = m_inner->properties(h);
        p.density_kg_m3 *= factor(h);
        p.mean_free_path_m /= factor(h);
        return p;
    }
    double density(double h) const override { return factor(h) * m_inner->density(h); }
    const aga::GasProperties& gas() const override { return m_inner->gas(); }
    std::string name() const override { return "perturbed " + m_inner->name(); }

private:
    aga::AtmospherePtr m_inner;
};

struct Outcome {
    aga::PassSummary summary;
    double cpu_s = 0.0;
};

Outcome fly(const aga::SimulationSettings& s, const aga::PassModels& m, aga::Controller& c) {
    const auto t0 = std::chrono::steady_clock::now();
    Outcome o;
    aga::SimulationSettings rs = s;
    rs.record_trajectory = false;
    o.summary = aga::simulate(rs, m, c).summary;
    o.cpu_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return o;
}

Outcome fly(const aga::SimulationSettings& s, aga::Controller& c) { return fly(s, aga::build_models(s), c); }

// The law's settings aimed at a 28 deg bending and a 44 deg inclination, the rest its defaults.
g::PredictorCorrectorSettings mars_targets() {
    g::PredictorCorrectorSettings pc;
    pc.target_bending_rad = 28.0 * deg;
    pc.target_inclination_rad = 44.0 * deg;
    return pc;
}

}  // namespace

// With the onboard model equal to the truth and the command held, the prediction is the pass the
// truth flies: the same simulator from the same state, so the exit agrees to the integrator's
// accuracy (the truth steps on every guidance instant, the prediction takes free steps).
TEST(PredictorCorrector, PredictionEqualsTheFlownPassWithTheModelEqualToTheTruth) {
    const aga::api::SimulateSpec spec = mars_spec();
    g::PredictorCorrectorSettings pc;
    pc.target_bending_rad = 30.0 * deg;
    const g::PredictorCorrectorController law(pc, spec.settings, aga::build_models(spec.settings));
    for (double bank_deg : {100.0, -120.0}) {
        const g::Prediction p = law.predict(0.0, spec.settings.initial_state, bank_deg * deg);
        aga::SimulationSettings truth = spec.settings;
        truth.integrator.steps = aga::StepMode::guidance_instants;
        // Samples on the instants: the truth's step ends.
        truth.integrator.output_interval_s = truth.integrator.guidance_interval_s;
        truth.record_trajectory = true;
        aga::ConstantController c({bank_deg * deg, 0.0, 0.0});
        const aga::SimulationResult flown = aga::simulate(truth, aga::build_models(truth), c);
        const aga::PassSummary& s = flown.summary;
        ASSERT_TRUE(p.ok);
        EXPECT_NEAR(p.bending_rad, s.velocity_bending_rad, 1e-9);
        EXPECT_NEAR(p.inclination_rad, s.conic_out.inclination_rad, 1e-9);
        EXPECT_NEAR(p.v_inf_mps, s.conic_out.v_inf_mps, 1e-5);
        // The truth's maximum is the largest of its step ends (steps on the instants), the
        // prediction's located on its free steps: at or above it by no more than a sampled
        // maximum can miss the true one (sampled_peak.hpp).
        std::vector<double> g_samples;
        for (const aga::Sample& x : flown.samples) g_samples.push_back(x.aero.g_load);
        const aga::test::SampledPeak peak = aga::test::sampled_peak(g_samples);
        EXPECT_EQ(peak.value, s.max_g_load);  // the samples are the step ends the maximum is taken over
        // A bound in (0, 2e-5 of the peak): the steps' 0.25 s (O(dt^2), docs/performance.md).
        EXPECT_GT(peak.miss_bound, 0.0);
        EXPECT_LT(peak.miss_bound, 2e-5 * s.max_g_load);
        std::printf("bank %g: g %.17g truth %.17g: above by %.3e, bound %.3e\n", bank_deg, p.max_g_load,
                    s.max_g_load, (p.max_g_load - s.max_g_load) / s.max_g_load,
                    peak.miss_bound / s.max_g_load);
        EXPECT_GE(p.max_g_load, s.max_g_load * (1.0 - 1e-9));
        // Beyond the bound, the 1e-9 the two passes agree to.
        EXPECT_LE(p.max_g_load, s.max_g_load + peak.miss_bound + 1e-9 * s.max_g_load);
    }
    // Deeper (more lift down) bends more: the corrector's secant assumes this sign.
    const double b100 = law.predict(0.0, spec.settings.initial_state, 100.0 * deg).bending_rad;
    const double b120 = law.predict(0.0, spec.settings.initial_state, 120.0 * deg).bending_rad;
    EXPECT_GT(b120, b100);
}

// The heat-load limit's search lowers the magnitude as the g-load and heat-flux limits' do, which
// needs the predicted heat load to grow with it: from the start of the Mars pass, every magnitude
// that leaves the atmosphere takes more heat than any less deep one (lift down holds the pass
// deeper and longer). And the law's flown heat load (its trapezoid over the guidance instants) is
// the truth's to the quadratures' difference.
TEST(PredictorCorrector, HeatLoadGrowsWithTheMagnitudeAndTheFlownLoadIsTheTruths) {
    const aga::api::SimulateSpec spec = mars_spec();
    const g::PredictorCorrectorSettings pc = mars_targets();
    const aga::PassModels models = aga::build_models(spec.settings);
    g::PredictorCorrectorController law(pc, spec.settings, models);
    double last = 0.0;
    int exits = 0;
    for (double bank_deg = 0.0; bank_deg <= 180.0; bank_deg += 10.0) {
        const g::Prediction p = law.predict(0.0, spec.settings.initial_state, bank_deg * deg);
        if (!p.ok) break;  // deeper still is captured: beyond every limit for the search
        EXPECT_GT(p.heat_load_j_m2, last) << bank_deg;
        last = p.heat_load_j_m2;
        ++exits;
    }
    EXPECT_GE(exits, 10);
    const aga::PassSummary s = fly(spec.settings, law).summary;
    ASSERT_EQ(s.exit_reason, aga::ExitReason::exited_atmosphere);
    std::printf("flown heat load %.9g J/cm^2, truth %.9g: %.3e\n", law.flown_heat_load_j_m2() * 1e-4,
                s.heat_load_j_m2 * 1e-4, law.flown_heat_load_j_m2() / s.heat_load_j_m2 - 1.0);
    EXPECT_NEAR(law.flown_heat_load_j_m2(), s.heat_load_j_m2, 1e-4 * s.heat_load_j_m2);
}

// The onboard integrator the job layer picks by default (RKF4(5) at 1e-6, loads sampled every
// second) against the run's own (RKF7(8) at 1e-10, every guidance instant) from the same state:
// its error must be far below the guidance's miss (0.1 deg) and the limit search's resolution
// (a thousandth of the limit).
TEST(PredictorCorrector, TheOnboardIntegratorsErrorIsFarBelowTheMiss) {
    const aga::api::SimulateSpec spec = mars_spec();
    const aga::PassModels models = aga::build_models(spec.settings);
    g::PredictorCorrectorSettings exact;
    exact.target_bending_rad = 30.0 * deg;
    g::PredictorCorrectorSettings fast = exact;
    fast.onboard.method = aga::IntegratorMethod::rkf45;
    fast.onboard.tolerance = aga::StepTolerance{1e-6, 1e-6};
    fast.onboard.sample_interval_s = 1.0;
    const g::PredictorCorrectorController a(exact, spec.settings, models), b(fast, spec.settings, models);
    for (double bank_deg : {60.0, 100.0, -120.0}) {
        const g::Prediction pa = a.predict(0.0, spec.settings.initial_state, bank_deg * deg);
        const g::Prediction pb = b.predict(0.0, spec.settings.initial_state, bank_deg * deg);
        ASSERT_TRUE(pa.ok && pb.ok) << bank_deg;
        EXPECT_NEAR(pb.bending_rad, pa.bending_rad, 1e-3 * deg) << bank_deg;
        EXPECT_NEAR(pb.inclination_rad, pa.inclination_rad, 1e-3 * deg) << bank_deg;
        EXPECT_NEAR(pb.max_heat_flux_w_m2, pa.max_heat_flux_w_m2, 1e-4 * pa.max_heat_flux_w_m2) << bank_deg;
        EXPECT_NEAR(pb.max_g_load, pa.max_g_load, 1e-3 * pa.max_g_load) << bank_deg;
        std::printf("bank %g: heat load %.9g J/cm^2, exact %.9g: %.3e\n", bank_deg, pb.heat_load_j_m2 * 1e-4,
                    pa.heat_load_j_m2 * 1e-4, pb.heat_load_j_m2 / pa.heat_load_j_m2 - 1.0);
        EXPECT_NEAR(pb.heat_load_j_m2, pa.heat_load_j_m2, 1e-4 * pa.heat_load_j_m2) << bank_deg;
    }
}

// Predicting less often once the corrections settle: the same targets within the same
// tolerances as a correction every cycle, with fewer predictions; max_cycle_s = cycle_s is the
// fixed cycle.
TEST(PredictorCorrector, SettledCorrectionsLengthenTheCycleAndKeepTheTargets) {
    const aga::api::SimulateSpec spec = mars_spec();
    const aga::PassModels models = aga::build_models(spec.settings);
    g::PredictorCorrectorSettings fixed;
    fixed.target_bending_rad = 28.0 * deg;
    fixed.target_inclination_rad = 44.0 * deg;
    fixed.max_cycle_s = fixed.cycle_s;
    g::PredictorCorrectorSettings adaptive = fixed;
    adaptive.max_cycle_s = 8.0;
    g::PredictorCorrectorController a(fixed, spec.settings, models), b(adaptive, spec.settings, models);
    const aga::PassSummary sa = fly(spec.settings, a).summary, sb = fly(spec.settings, b).summary;
    for (const aga::PassSummary* s : {&sa, &sb}) {
        ASSERT_EQ(s->exit_reason, aga::ExitReason::exited_atmosphere);
        EXPECT_NEAR(s->velocity_bending_rad, fixed.target_bending_rad, 0.01 * deg);
        EXPECT_NEAR(s->conic_out.inclination_rad, *fixed.target_inclination_rad, 0.05 * deg);
    }
    EXPECT_LT(b.predictions(), a.predictions() / 2) << a.predictions() << " " << b.predictions();
}

// The closed loop without dispersions: the law's last prediction is the exit it flies, and that
// exit is on the target.
TEST(PredictorCorrector, HitsTheTargetWithoutDispersionsAndIsReproducible) {
    const aga::api::SimulateSpec spec = mars_spec();
    const g::PredictorCorrectorSettings pc = mars_targets();
    const aga::PassModels models = aga::build_models(spec.settings);
    g::PredictorCorrectorController a(pc, spec.settings, models), b(pc, spec.settings, models);
    const aga::PassSummary sa = fly(spec.settings, a).summary, sb = fly(spec.settings, b).summary;
    ASSERT_EQ(sa.exit_reason, aga::ExitReason::exited_atmosphere);
    EXPECT_NEAR(sa.velocity_bending_rad, pc.target_bending_rad, 0.01 * deg);
    EXPECT_NEAR(sa.conic_out.inclination_rad, *pc.target_inclination_rad, 0.05 * deg);
    // The last prediction (made a cycle before the exit) is the exit flown.
    ASSERT_TRUE(a.last_prediction().ok);
    EXPECT_NEAR(a.last_prediction().bending_rad, sa.velocity_bending_rad, 1e-6);
    // Bit-reproducible.
    EXPECT_EQ(sa.velocity_bending_rad, sb.velocity_bending_rad);
    EXPECT_EQ(sa.conic_out.inclination_rad, sb.conic_out.inclination_rad);
    EXPECT_EQ(a.predictions(), b.predictions());
}

TEST(PredictorCorrector, BadSettingsThrow) {
    const aga::api::SimulateSpec spec = mars_spec();
    g::PredictorCorrectorSettings pc;
    pc.target_bending_rad = 28.0 * deg;
    auto bad = [&](auto edit) {
        g::PredictorCorrectorSettings s = pc;
        edit(s);
        EXPECT_THROW(g::PredictorCorrectorController(s, spec.settings, aga::build_models(spec.settings)),
                     std::invalid_argument);
    };
    bad([](auto& s) { s.cycle_s = -1.0; });
    bad([](auto& s) { s.cycle_s = NAN; });
    bad([](auto& s) { s.target_bending_rad = NAN; });
    bad([](auto& s) { s.max_iterations = 0; });
    bad([](auto& s) { s.density_filter_gain = 1.5; });
    bad([](auto& s) { s.bank_min_rad = 2.0, s.bank_max_rad = 1.0; });
    bad([](auto& s) { s.limit_margin = -0.01; });
    bad([](auto& s) { s.limit_margin = 1.0; });
    bad([](auto& s) { s.limit_margin = NAN; });
}

// Table 9.1's cases flown by both laws. Targets: the reference pass's bending angle and exit
// inclination (the reference the drag tracker follows). The onboard model of the
// predictor-corrector is the nominal one throughout (exponential density, nominal coefficients).
TEST(PredictorCorrector, Table91CasesWithinATenthOfADegreeBesideDragTracking) {
    const aga::api::SimulateSpec nominal = mars_spec();
    const aga::api::SimulateSpec no_j2 = mars_spec(false, false);
    const aga::api::SimulateSpec j2_sun = mars_spec(true, true);
    struct Case {
        const char* name;
        aga::SimulationSettings truth;
        const aga::api::SimulateSpec* reference;  // the spec the reference pass is flown with
        aga::PassModels truth_models;             // empty: those of `truth`
    };
    const aga::PassModels nominal_models = aga::build_models(nominal.settings);
    std::vector<Case> cases;
    cases.push_back({"nominal", nominal.settings, &nominal, {}});
    Case steep{"steep entry (-0.5 deg)", nominal.settings, &nominal, {}};
    steep.truth.initial_state = with_flight_path_angle(nominal.settings, -12.0 * deg);
    cases.push_back(steep);
    Case shallow{"shallow entry (+0.1 deg)", nominal.settings, &nominal, {}};
    shallow.truth.initial_state = with_flight_path_angle(nominal.settings, -11.4 * deg);
    cases.push_back(shallow);
    Case dens{"perturbed density", nominal.settings, &nominal, {}};
    dens.truth_models = nominal_models;
    dens.truth_models.atmosphere = std::make_shared<PerturbedAtmosphere>(nominal_models.atmosphere);
    cases.push_back(dens);
    Case cd{"C_D +5 %", nominal.settings, &nominal, {}};
    cd.truth.vehicle.cd_scale = 1.05;
    cases.push_back(cd);
    cases.push_back({"J2 off in the reference; J2 + Sun here", j2_sun.settings, &no_j2, {}});

    std::printf("%-40s %-18s %10s %10s %10s %8s %6s\n", "case", "law", "d_bend", "d_incl", "v_inf+", "cpu_s",
                "pred");
    for (const Case& c : cases) {
        // The reference pass and its targets.
        const auto& ref_law = std::get<g::DragTrackingLawSettings>(c.reference->control);
        const aga::PassModels ref_models = aga::build_models(c.reference->settings);
        const aga::PassModels truth_models =
            c.truth_models.atmosphere ? c.truth_models : aga::build_models(c.truth);
        const auto ref_controller =
            g::make_controller(*ref_law.reference_control, c.reference->settings, ref_models);
        const aga::PassSummary ref = fly(c.reference->settings, *ref_controller).summary;
        ASSERT_EQ(ref.exit_reason, aga::ExitReason::exited_atmosphere);

        // Drag tracking with the reference recorded on the reference pass.
        g::DragTrackingLawSettings dt = ref_law;
        dt.drag_reference = g::resolve_drag_reference(dt, c.reference->settings, ref_models);
        const auto tracker = g::make_controller(g::ControlSettings{dt}, c.truth, truth_models);
        const Outcome o_dt = fly(c.truth, truth_models, *tracker);

        g::PredictorCorrectorSettings pc;
        pc.target_bending_rad = ref.velocity_bending_rad;
        pc.target_inclination_rad = ref.conic_out.inclination_rad;
        pc.onboard.atmosphere = nominal_models.atmosphere;
        pc.onboard.cl_scale = nominal.settings.vehicle.cl_scale;
        pc.onboard.cd_scale = nominal.settings.vehicle.cd_scale;
        g::PredictorCorrectorController law(pc, c.truth, truth_models);
        const Outcome o_pc = fly(c.truth, truth_models, law);

        for (const auto& [name, o, n] : {std::tuple{"drag_tracking", &o_dt, 0},
                                         std::tuple{"predictor_corrector", &o_pc, law.predictions()}}) {
            std::printf("%-40s %-18s %10.4f %10.4f %10.2f %8.3f %6d\n", c.name, name,
                        (o->summary.velocity_bending_rad - ref.velocity_bending_rad) / deg,
                        (o->summary.conic_out.inclination_rad - ref.conic_out.inclination_rad) / deg,
                        o->summary.conic_out.v_inf_mps, o->cpu_s, n);
        }
        ASSERT_EQ(o_pc.summary.exit_reason, aga::ExitReason::exited_atmosphere) << c.name;
        EXPECT_LE(std::abs(o_pc.summary.velocity_bending_rad - ref.velocity_bending_rad), 0.1 * deg)
            << c.name;
        EXPECT_LE(std::abs(o_pc.summary.conic_out.inclination_rad - ref.conic_out.inclination_rad), 0.1 * deg)
            << c.name;
    }
}

namespace {

json pc_job(const json& control) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/mars_9kms.json");
    json j = json::parse(in);
    j["type"] = "simulate";
    j["spec"]["initial_state"]["flight_path_angle_deg"] = -11.5;
    json c = {
        {"type", "predictor_corrector"}, {"target_bending_deg", 28.25}, {"target_inclination_deg", 44.0}};
    for (auto it = control.begin(); it != control.end(); ++it) c[it.key()] = it.value();
    j["spec"]["control"] = c;
    return j;
}

std::string field_of(const json& job) {
    try {
        aga::api::validate_job(job);
    } catch (const aga::api::ValidationError& e) {
        return e.field() + ": " + e.what();
    }
    return "(accepted)";
}

// The field a run refuses (the target's reach needs the built models: checked when the job runs,
// as a ValidationError naming the field, after the spec validated).
std::string run_field_of(const json& job) {
    const json validated = aga::api::validate_job(job);
    try {
        aga::api::run_job(validated);
    } catch (const aga::api::ValidationError& e) {
        return e.field() + ": " + e.what();
    }
    return "(flown)";
}

}  // namespace

TEST(PredictorCorrectorSpec, SimulateJobHitsTheTargetsGivenInTheSpec) {
    const auto r = aga::api::run_job(pc_job(json::object()));
    const json& s = r.result["summary"];
    ASSERT_EQ(s["exit_reason"], "exited_atmosphere");
    EXPECT_NEAR(s["velocity_bending_deg"].get<double>(), 28.25, 0.01);
    EXPECT_NEAR(s["inclination_out_deg"].get<double>(), 44.0, 0.05);
    // The normalised spec reads again to the same run.
    const auto r2 = aga::api::run_job(aga::api::validate_job(pc_job(json::object())));
    EXPECT_EQ(r2.result["summary"]["velocity_bending_deg"], s["velocity_bending_deg"]);
}

TEST(PredictorCorrectorSpec, BadSettingsNameTheField) {
    auto field = [](const json& c) {
        const std::string f = field_of(pc_job(c));
        return f.substr(0, f.find(':'));
    };
    EXPECT_EQ(field({{"cycle_s", -2.0}}), "spec.control.cycle_s");
    EXPECT_EQ(field({{"cycle_s", 0.1}}), "spec.control.cycle_s");  // below the guidance interval
    EXPECT_EQ(field({{"max_iterations", 0}}), "spec.control.max_iterations");
    EXPECT_EQ(field({{"max_iterations", 2.5}}), "spec.control.max_iterations");
    EXPECT_EQ(field({{"density_filter_gain", 1.5}}), "spec.control.density_filter_gain");
    EXPECT_EQ(field({{"inclination_deadband_deg", -0.1}}), "spec.control.inclination_deadband_deg");
    EXPECT_EQ(field({{"bank_limits_deg", {120, 90}}}), "spec.control.bank_limits_deg");
    EXPECT_EQ(field({{"initial_sign", 0}}), "spec.control.initial_sign");
    EXPECT_EQ(field({{"first_reversal_margin_deg", 11}}), "spec.control.first_reversal_margin_deg");
    EXPECT_EQ(field({{"target_bending_deg", 200}}), "spec.control.target_bending_deg");
    EXPECT_EQ(field({{"target_inclination_deg", -1}}), "spec.control.target_inclination_deg");
    EXPECT_EQ(field({{"onboard", {{"density_scale", 0}}}}), "spec.control.onboard.density_scale");
    EXPECT_EQ(field({{"onboard", {{"gram", 1}}}}), "spec.control.onboard.gram");
    EXPECT_EQ(field({{"onboard", {{"method", "euler"}}}}), "spec.control.onboard.method");
    EXPECT_EQ(field({{"onboard", {{"tolerance", 0.0}}}}), "spec.control.onboard.tolerance");
    EXPECT_EQ(field({{"onboard", {{"sample_interval_s", -1.0}}}}), "spec.control.onboard.sample_interval_s");
    EXPECT_EQ(field({{"onboard", {{"sample_interval_s", 61.0}}}}), "spec.control.onboard.sample_interval_s");
    EXPECT_EQ(field({{"max_cycle_s", -1.0}}), "spec.control.max_cycle_s");
    EXPECT_EQ(field({{"max_cycle_s", 1.0}}), "spec.control.max_cycle_s");  // below cycle_s (2)
    EXPECT_EQ(field({{"max_cycle_s", 601.0}}), "spec.control.max_cycle_s");
    EXPECT_EQ(field({{"settled_bank_deg", -0.5}}), "spec.control.settled_bank_deg");
    EXPECT_EQ(field({{"settled_bank_deg", 181}}), "spec.control.settled_bank_deg");
    EXPECT_EQ(field({{"cycle_s", 10.0}}), "(accepted)");  // max_cycle_s then defaults to it
    EXPECT_EQ(field({{"gain", 1}}), "spec.control.gain");
    EXPECT_EQ(field({{"limit_margin", -0.05}}), "spec.control.limit_margin");
    EXPECT_EQ(field({{"limit_margin", 0.6}}), "spec.control.limit_margin");
    EXPECT_EQ(field({{"limit_margin", "0.1"}}), "spec.control.limit_margin");
    EXPECT_EQ(field({{"limit_margin", 0.5}}), "(accepted)");
    // Out of reach from this entry: the least lift down already bends more than 1 deg, and
    // 90 deg is more than any pass that leaves the atmosphere bends here. Found when the job
    // runs (the predictions fly the built models), not when it is validated.
    EXPECT_EQ(field_of(pc_job({{"target_bending_deg", 1.0}})), "(accepted)");
    const std::string low = run_field_of(pc_job({{"target_bending_deg", 1.0}}));
    EXPECT_EQ(low.substr(0, low.find(':')), "spec.control.target_bending_deg");
    EXPECT_NE(low.find("out of reach"), std::string::npos) << low;
    const std::string high =
        run_field_of(pc_job({{"target_bending_deg", 90.0}, {"bank_limits_deg", {0, 120}}}));
    EXPECT_EQ(high.substr(0, high.find(':')), "spec.control.target_bending_deg");
    EXPECT_NE(high.find("out of reach"), std::string::npos) << high;
    EXPECT_EQ(field_of(pc_job(json::object())), "(accepted)");
}

// The g-load limit bounds the command: the pass that hits the bending target peaks near 2.7 g;
// limited to 2.3 g the law flies less lift down and stays under it (trading the bending angle).
TEST(PredictorCorrectorSpec, TheGLoadLimitBoundsTheCommand) {
    const json free = aga::api::run_job(pc_job(json::object())).result["summary"];
    const json limited = aga::api::run_job(pc_job({{"max_g_load", 2.3}})).result["summary"];
    ASSERT_GT(free["max_g_load"].get<double>(), 2.5);
    ASSERT_EQ(limited["exit_reason"], "exited_atmosphere");
    EXPECT_LE(limited["max_g_load"].get<double>(), 2.3 * 1.001);
    EXPECT_LT(limited["velocity_bending_deg"].get<double>(), free["velocity_bending_deg"].get<double>());

    // With a margin the command keeps (1 - margin) x the limit: 10 % below 2.3 g is 2.07 g, which
    // the flown pass keeps to the limit search's thousandth, trading more of the bending angle;
    // the margin is echoed only when given (a control without it normalises as before).
    const json margin_job = pc_job({{"max_g_load", 2.3}, {"limit_margin", 0.1}});
    const json kept = aga::api::run_job(margin_job).result["summary"];
    ASSERT_EQ(kept["exit_reason"], "exited_atmosphere");
    EXPECT_LE(kept["max_g_load"].get<double>(), 0.9 * 2.3 * 1.001);
    EXPECT_GT(kept["max_g_load"].get<double>(), 0.9 * 2.3 * 0.98);  // bounded by it, not far below
    EXPECT_LT(kept["velocity_bending_deg"].get<double>(), limited["velocity_bending_deg"].get<double>());
    EXPECT_EQ(aga::api::validate_job(margin_job)["spec"]["control"]["limit_margin"], 0.1);
    EXPECT_FALSE(
        aga::api::validate_job(pc_job({{"max_g_load", 2.3}}))["spec"]["control"].contains("limit_margin"));
    // A margin of 0 is the control without one, bit for bit.
    const json zero =
        aga::api::run_job(pc_job({{"max_g_load", 2.3}, {"limit_margin", 0.0}})).result["summary"];
    EXPECT_EQ(zero["velocity_bending_deg"], limited["velocity_bending_deg"]);
    EXPECT_EQ(zero["max_g_load"], limited["max_g_load"]);
}

// The heat-load limit bounds the command: the pass that hits the bending target takes L0; with a
// limit below it the law flies less lift down and keeps (1 - margin) x the limit at exit, within
// the prediction's error (the flown part's trapezoid, 2e-5 of the load, and the onboard RKF4(5)'s,
// 2e-6: the tests above; 1e-4 of it);
// a limit the pass never reaches flies bit for bit as none.
TEST(PredictorCorrectorSpec, TheHeatLoadLimitBoundsTheCommand) {
    const json free = aga::api::run_job(pc_job(json::object())).result["summary"];
    const double l0 = free["heat_load_j_cm2"].get<double>();
    ASSERT_GT(l0, 0.0);
    const double limit = 0.97 * l0;
    for (double margin : {0.0, 0.05}) {
        json c = {{"max_heat_load_j_cm2", limit}};
        if (margin > 0.0) c["limit_margin"] = margin;
        const json kept = aga::api::run_job(pc_job(c)).result["summary"];
        ASSERT_EQ(kept["exit_reason"], "exited_atmosphere");
        const double load = kept["heat_load_j_cm2"].get<double>();
        std::printf(
            "margin %g: heat load %.9g J/cm^2 against %.9g (free %.9g), bending %.6g deg (free %.6g)\n",
            margin, load, (1.0 - margin) * limit, l0, kept["velocity_bending_deg"].get<double>(),
            free["velocity_bending_deg"].get<double>());
        EXPECT_LE(load, (1.0 - margin) * limit * (1.0 + 1e-4)) << margin;
        EXPECT_GT(load, (1.0 - margin) * limit * 0.98) << margin;  // bounded by it, not far below
        EXPECT_LT(kept["velocity_bending_deg"].get<double>(), free["velocity_bending_deg"].get<double>());
    }
    const json validated = aga::api::validate_job(pc_job({{"max_heat_load_j_cm2", limit}}));
    EXPECT_EQ(validated["spec"]["control"]["max_heat_load_j_cm2"], limit);
    EXPECT_FALSE(
        aga::api::validate_job(pc_job(json::object()))["spec"]["control"].contains("max_heat_load_j_cm2"));
    const json never = aga::api::run_job(pc_job({{"max_heat_load_j_cm2", 1e6 * l0}})).result["summary"];
    EXPECT_EQ(never, free);
    // Bad values name the field.
    for (const json& bad :
         {json(0.0), json(-1.0), json("100"), json(std::numeric_limits<double>::quiet_NaN()),
          json(std::numeric_limits<double>::infinity())}) {
        const std::string f = field_of(pc_job({{"max_heat_load_j_cm2", bad}}));
        EXPECT_EQ(f.substr(0, f.find(':')), "spec.control.max_heat_load_j_cm2") << bad.dump();
    }
    // A Monte Carlo's success takes the law's limit when it gives none of its own.
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_predictor_corrector.json");
    json mc = json::parse(in);
    mc["spec"]["control"]["max_heat_load_j_cm2"] = limit;
    EXPECT_EQ(aga::api::validate_job(mc)["spec"]["success"]["max_heat_load_j_cm2"], limit);
}

// A Monte Carlo run with the law: every sample on its targets, the same samples for any number
// of threads (each sample's draws are fixed by the seed, the law is deterministic).
TEST(PredictorCorrectorSpec, MonteCarloIsReproducibleAndOnTarget) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_predictor_corrector.json");
    json job = json::parse(in);
    job["spec"]["samples"] = 6;
    job["spec"]["threads"] = 1;
    const json a = aga::api::run_job(job).result;
    job["spec"]["threads"] = 2;
    const json b = aga::api::run_job(job).result;
    ASSERT_EQ(a["samples"].size(), 6u);
    for (std::size_t i = 0; i < 6; ++i) {
        EXPECT_EQ(a["samples"][i], b["samples"][i]) << i;
        EXPECT_NEAR(a["samples"][i]["velocity_bending_deg"].get<double>(), 28.25, 0.01) << i;
        EXPECT_NEAR(a["samples"][i]["inclination_out_deg"].get<double>(), 44.0, 0.1) << i;
    }
}

// Density perturbations correlated in altitude in a Monte Carlo: each sample its own profile
// (reported by its rms), the same for any number of threads; a grid too fine is a 400 naming it.
TEST(PredictorCorrectorSpec, MonteCarloWithGaussMarkovDensityPerturbations) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/montecarlo_mars_predictor_corrector.json");
    json job = json::parse(in);
    job["spec"]["samples"] = 4;
    job["spec"]["threads"] = 1;
    job["spec"]["dispersions"] = {
        {"density_perturbation", {{"sigma", 0.1}, {"correlation_length_m", 8000.0}}}};
    const json a = aga::api::run_job(job).result;
    job["spec"]["threads"] = 2;
    const json b = aga::api::run_job(job).result;
    ASSERT_EQ(a["samples"].size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(a["samples"][i], b["samples"][i]) << i;
        const double rms = a["samples"][i]["dispersed"]["density_perturbation_rms"].get<double>();
        EXPECT_GT(rms, 0.0);
        EXPECT_LT(rms, 0.3);
        EXPECT_NEAR(a["samples"][i]["velocity_bending_deg"].get<double>(), 28.25, 0.01) << i;
        EXPECT_NEAR(a["samples"][i]["inclination_out_deg"].get<double>(), 44.0, 0.1) << i;
    }
    EXPECT_NE(a["samples"][0]["dispersed"]["density_perturbation_rms"],
              a["samples"][1]["dispersed"]["density_perturbation_rms"]);
    job["spec"]["dispersions"]["density_perturbation"]["step_m"] = 0.001;
    const std::string f = field_of(job);
    EXPECT_EQ(f.substr(0, f.find(':')), "spec.dispersions.density_perturbation.step_m");
}

// A cycle whose predictions all fail (here the onboard density is 10^4 times the truth's, so
// every predicted pass is trapped) keeps the last command: at the start, the initial bank.
TEST(PredictorCorrector, FailedPredictionsKeepTheLastCommand) {
    const aga::api::SimulateSpec spec = mars_spec();
    g::PredictorCorrectorSettings pc;
    pc.target_bending_rad = 28.0 * deg;
    pc.initial_bank_rad = 100.0 * deg;
    pc.initial_sign = -1;
    const aga::PassModels models = aga::build_models(spec.settings);
    pc.onboard.atmosphere = g::scaled_atmosphere(models.atmosphere, 1e4);
    g::PredictorCorrectorController law(pc, spec.settings, models);
    aga::GuidanceInput in;
    in.state = spec.settings.initial_state;
    const aga::ControlCommand c = law.command(in);
    EXPECT_EQ(law.failed_cycles(), 1);
    EXPECT_GT(law.predictions(), 0);
    EXPECT_EQ(c.bank_rad, -100.0 * deg);
    EXPECT_FALSE(law.last_prediction().ok);
}

// With a bank-rate limit the flown bank moves at most rate x interval between guidance instants
// (the turns take several seconds: some intervals move at the full rate), and the law still hits
// the bending target; the spec key names its field when out of range and is normalised only when
// given.
TEST(PredictorCorrector, BankRateLimitsTheReversals) {
    const aga::api::SimulateSpec spec = mars_spec();
    g::PredictorCorrectorSettings pc;
    pc.target_bending_rad = 28.25 * deg;
    pc.target_inclination_rad = 44.0 * deg;
    pc.bank_rate_rad_s = 10.0 * deg;
    const aga::PassModels models = aga::build_models(spec.settings);
    g::PredictorCorrectorController c(pc, spec.settings, models);
    aga::SimulationSettings s = spec.settings;
    s.record_trajectory = true;
    const aga::SimulationResult r = aga::simulate(s, models, c);
    ASSERT_EQ(r.summary.exit_reason, aga::ExitReason::exited_atmosphere);
    ASSERT_GT(c.reversals(), 0);
    int at_full_rate = 0;
    for (std::size_t k = 1; k < r.samples.size(); ++k) {
        const double a = r.samples[k - 1].control.bank_rad, b = r.samples[k].control.bank_rad;
        const double dt = r.samples[k].time_s - r.samples[k - 1].time_s;
        const double d = std::abs(std::remainder(b - a, 2.0 * std::numbers::pi));
        EXPECT_LE(d, pc.bank_rate_rad_s * (dt + s.integrator.guidance_interval_s) + 1e-12) << k;
        if (d > 0.9 * pc.bank_rate_rad_s * dt) ++at_full_rate;
    }
    EXPECT_GE(at_full_rate, 2);
    EXPECT_NEAR(r.summary.velocity_bending_rad, pc.target_bending_rad, 0.1 * deg);
    pc.bank_rate_rad_s = -1.0;
    EXPECT_THROW(g::PredictorCorrectorController(pc, spec.settings, models), std::invalid_argument);
    const std::string f = field_of(pc_job({{"bank_rate_deg_s", 0}}));
    EXPECT_EQ(f.substr(0, f.find(':')), "spec.control.bank_rate_deg_s");
    EXPECT_EQ(aga::api::validate_job(pc_job({{"bank_rate_deg_s", 15}}))["spec"]["control"]["bank_rate_deg_s"],
              15);
    EXPECT_FALSE(
        aga::api::validate_job(pc_job(json::object()))["spec"]["control"].contains("bank_rate_deg_s"));
}
