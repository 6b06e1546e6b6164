// Plausibility warnings (docs/api.md, "Warnings"): inputs that are valid but almost surely not
// meant, and outcomes a result must not be read without, as values in the result; and the
// quantities a pass that did not leave has not (V-infinity out) as null.
#include <gtest/gtest.h>

#include <string>

#include "aga/api/job.hpp"
#include "example_job.hpp"

namespace {

using aga::api::json;
using aga::api::testing::example_job;

// The codes and fields of a result's warnings, "code@field".
std::vector<std::string> warnings_of(const json& result) {
    std::vector<std::string> out;
    for (const auto& w : result.at("warnings")) {
        EXPECT_FALSE(w.at("message").get<std::string>().empty());
        out.push_back(w.at("code").get<std::string>() + "@" + w.at("field").get<std::string>());
    }
    return out;
}

bool has(const std::vector<std::string>& v, const std::string& x) {
    return std::find(v.begin(), v.end(), x) != v.end();
}

json compare_with(const char* key, double value) {
    json job = example_job("rosetta_mars_compare.json");
    job["spec"]["initial_state"][key] = value;
    return job;
}

}  // namespace

// The seed's own Mars pass at 9 km/s (Table 7.2): nothing to warn of.
TEST(Warnings, ANominalPassHasNone) {
    const json r = aga::api::run_job(example_job("mars_9kms.json")).result;
    ASSERT_TRUE(r.at("warnings").is_array());
    EXPECT_TRUE(r.at("warnings").empty()) << r.at("warnings").dump();
}

// Kilometres typed as metres: the pass "starts" 162.5 m above Mars and hits the ground.
TEST(Warnings, AltitudeInKilometresIsNamed) {
    const json job = compare_with("altitude_m", 162.545);
    const auto w = warnings_of(aga::api::run_job(job).result);
    EXPECT_TRUE(has(w, "entry_in_lower_atmosphere@spec.initial_state.altitude_m"));
    // Known before the run: validation gives the same warning (the POST's 202, aga validate).
    const aga::api::ParsedJob parsed = aga::api::parse_job(job, {});
    ASSERT_EQ(parsed.spec.warnings().size(), 1u);
    EXPECT_EQ(parsed.spec.warnings().front().code, "entry_in_lower_atmosphere");
}

TEST(Warnings, SpeedInKilometresPerSecondIsNamed) {
    const auto w = warnings_of(aga::api::run_job(compare_with("velocity_mps", 9.0)).result);
    EXPECT_TRUE(has(w, "speed_below_circular@spec.initial_state.velocity_mps"));
}

// A positive flight-path angle never enters: both passes run to the time limit.
TEST(Warnings, ClimbingEntryAndTheTimeLimitAreNamed) {
    json job = compare_with("flight_path_angle_deg", 11.0);
    job["spec"]["integrator"]["max_time_s"] = 2000.0;
    const json r = aga::api::run_job(job).result;
    const auto w = warnings_of(r);
    EXPECT_TRUE(has(w, "flight_path_angle_positive@spec.initial_state.flight_path_angle_deg"));
    EXPECT_TRUE(has(w, "time_limit@spec.integrator.max_time_s"));
    EXPECT_EQ(r.at("aga").at("outcome"), "time_limit");
}

// A compare job is a flyby: a speed between circular and escape has no hyperbola to assist.
TEST(Warnings, BoundEntryOfAFlybyIsNamed) {
    const auto w = warnings_of(aga::api::run_job(compare_with("velocity_mps", 4000.0)).result);
    EXPECT_TRUE(has(w, "speed_below_escape@spec.initial_state.velocity_mps"));
}

// An impacted pass has no outgoing asymptote: V-infinity out and what is made of it are null.
TEST(Warnings, AnImpactHasNoVInfinityOut) {
    const json r = aga::api::run_job(compare_with("altitude_m", 162.545)).result;
    const json& s = r.at("summary");
    ASSERT_EQ(s.at("outcome").at("aga"), "impact");
    for (const char* k : {"v_inf_out_aga_mps", "v_inf_out_aga_at_infinity_mps", "v_inf_out_change_pct",
                          "velocity_bending_aga_deg", "velocity_bending_change_pct"})
        EXPECT_TRUE(s.at(k).is_null()) << k << " = " << s.at(k);
    EXPECT_TRUE(r.at("aga").at("v_inf_out_mps").is_null());
    EXPECT_TRUE(r.at("aga").at("v_inf_in_mps").is_number());  // the arrival exists
}

// The Rosetta patch with no kernels loaded: planet states from the built-in ephemeris.
TEST(Warnings, BuiltinEphemerisUnderAutoIsNamed) {
    const auto w = warnings_of(aga::api::run_job(example_job("patch_rosetta_mars.json")).result);
    EXPECT_TRUE(has(w, "builtin_ephemeris@spec.ephemeris"));
    json builtin = example_job("patch_rosetta_mars.json");
    builtin["spec"]["ephemeris"] = "builtin";  // asked for: nothing to warn of
    EXPECT_FALSE(has(warnings_of(aga::api::run_job(builtin).result), "builtin_ephemeris@spec.ephemeris"));
}
