// A result's headline (docs/api.md, "Headline"): the few numbers a job answers, with units, taken
// from the result itself, so that it can never disagree with the document below it.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "aga/api/job.hpp"
#include "example_job.hpp"

namespace {

using aga::api::json;
using aga::api::testing::example_job;

std::map<std::string, json> headline_of(const json& result) {
    std::map<std::string, json> out;
    for (const auto& h : result.at("headline")) {
        EXPECT_FALSE(h.at("label").get<std::string>().empty());
        EXPECT_TRUE(h.contains("unit"));
        out[h.at("name").get<std::string>()] = h;
    }
    return out;
}

double norm_of_difference(const json& a, const json& b) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) s += std::pow(a[i].get<double>() - b[i].get<double>(), 2);
    return std::sqrt(s);
}

}  // namespace

// The user's question at Rosetta: how much more heliocentric speed change the AGA gives than the
// GA, and the length of each velocity change.
TEST(Headline, PatchAnswersTheAgaBenefit) {
    const json r = aga::api::run_job(example_job("patch_rosetta_mars.json")).result;
    const auto h = headline_of(r);
    const json& helio = r.at("summary").at("heliocentric");
    EXPECT_EQ(h.at("outcome_aga").at("value"), r.at("aga").at("outcome"));
    const double ga = helio.at("delta_speed_ga_mps").get<double>(),
                 aga = helio.at("delta_speed_aga_mps").get<double>();
    EXPECT_EQ(h.at("delta_speed_ga_mps").at("value").get<double>(), ga);
    EXPECT_EQ(h.at("aga_benefit_mps").at("value").get<double>(), aga - ga);
    EXPECT_EQ(h.at("aga_benefit_mps").at("unit"), "m/s");
    for (const char* pass : {"ga", "aga"}) {
        const double dv = h.at(std::string("delta_v_") + pass + "_mps").at("value").get<double>();
        const json& after = helio.at(std::string("after_") + pass).at("velocity_mps");
        EXPECT_NEAR(dv, norm_of_difference(after, helio.at("before").at("velocity_mps")), 1e-9 * dv);
        // | |v1| - |v0| | <= |v1 - v0|: the speed change is never longer than the velocity change.
        EXPECT_LE(std::abs(helio.at(std::string("delta_speed_") + pass + "_mps").get<double>()),
                  dv * (1 + 1e-12));
    }
    EXPECT_FALSE(h.at("max_g_load").contains("limit"));  // no optimisation: the spec sets no limit
}

TEST(Headline, CompareShowsBothPasses) {
    const json r = aga::api::run_job(example_job("rosetta_mars_compare.json")).result;
    const auto h = headline_of(r);
    EXPECT_EQ(h.at("velocity_bending_ga_deg").at("value"), r.at("ga").at("velocity_bending_deg"));
    EXPECT_EQ(h.at("velocity_bending_aga_deg").at("value"), r.at("aga").at("velocity_bending_deg"));
    EXPECT_EQ(h.at("max_heat_flux_w_cm2").at("unit"), "W/cm^2");
}

// The studies' headlines read their own summaries: the fraction of samples that left, the
// corridor's band, the sweep's counts.
TEST(Headline, StudiesSayWhatTheySummarise) {
    json mc = example_job("montecarlo_mars_drag_tracking.json");
    mc["spec"]["samples"] = 20;
    const json m = aga::api::run_job(mc).result;
    const auto hm = headline_of(m);
    const double exited = m.at("summary").at("exit_reasons").value("exited_atmosphere", 0);
    EXPECT_DOUBLE_EQ(hm.at("exited_fraction").at("value").get<double>(), exited / 20.0);
    EXPECT_EQ(hm.at("max_g_load_max").at("value"), m.at("summary").at("max_g_load").at("max"));

    const json c = aga::api::run_job(example_job("corridor_rosetta_mars.json")).result;
    const auto hc = headline_of(c);
    EXPECT_EQ(hc.at("feasible_steep_deg").at("value"), c.at("summary").at("feasible_deg")[0]);
    EXPECT_EQ(hc.at("width_deg").at("value"), c.at("summary").at("width_deg"));
    EXPECT_EQ(hc.at("width_deg").at("unit"), "deg");

    const json s = aga::api::run_job(example_job("sweep_window_earth_mars.json")).result;
    const auto hs = headline_of(s);
    EXPECT_EQ(hs.at("cases").at("value"), s.at("summary").at("cases"));
    EXPECT_EQ(hs.at("failed").at("value"), s.at("summary").at("failed"));
}
