// The `sweep` job in-process (docs/studies.md, "Sweep"): its table equals the cases run one by one,
// axes expand as documented (grid, zip, count, step, epochs), and bad axes are errors naming the
// field.
#include <gtest/gtest.h>

#include <fstream>

#include "aga/api/job.hpp"

using aga::api::json;
using aga::api::ValidationError;

namespace {

json example(const std::string& name) {
    std::ifstream in(std::string(AGA_SOURCE_DIR) + "/examples/" + name);
    EXPECT_TRUE(in.good()) << name;
    return json::parse(in);
}

// The Table 7.1 Mars pass as a `simulate` job, shortened so that a dozen cases stay quick.
json mars_simulate() {
    json job = example("mars_9kms.json");
    job["type"] = "simulate";
    job.erase("name");
    job["spec"]["integrator"]["tolerance"] = 1e-8;
    job["spec"]["integrator"]["output_interval_s"] = 10.0;
    return job;
}

const std::vector<std::string> k_outputs = {"summary.exit_reason", "summary.velocity_bending_deg",
                                            "summary.max_g_load", "summary.v_inf_out_mps"};

json sweep_of(const json& base, json axes, const std::string& combine) {
    return {
        {"type", "sweep"},
        {"spec", {{"base", base}, {"axes", std::move(axes)}, {"combine", combine}, {"outputs", k_outputs}}}};
}

// A case's row computed independently of the sweep: run the job, read the outputs.
json row_of(const json& job) {
    const auto out = aga::api::run_job(job);
    json row = json::array();
    const json& s = out.result["summary"];
    for (const char* k : {"exit_reason", "velocity_bending_deg", "max_g_load", "v_inf_out_mps"})
        row.push_back(s[k]);
    return row;
}

std::string field_of(const json& job) {
    try {
        aga::api::validate_job(job);
    } catch (const ValidationError& e) {
        return e.field() + " | " + e.what();
    }
    return "<valid>";
}

}  // namespace

TEST(Sweep, GridOf3By4EqualsTheTwelveJobsRunOneByOne) {
    const json base = mars_simulate();
    const std::vector<double> speeds = {8000.0, 9000.0, 10000.0};
    const std::vector<double> fpas = {-9.5, -10.0, -10.5, -11.0};
    const json job = sweep_of(
        base,
        {{{"path", "initial_state.velocity_mps"}, {"values", speeds}},
         {{"path", "initial_state.flight_path_angle_deg"}, {"from", -9.5}, {"to", -11.0}, {"count", 4}}},
        "grid");
    aga::api::JobContext ctx;
    ctx.threads = 2;
    const auto out = aga::api::run_job(job, ctx);
    const json& table = out.result["table"];
    const json columns = {"initial_state.velocity_mps",
                          "initial_state.flight_path_angle_deg",
                          "summary.exit_reason",
                          "summary.velocity_bending_deg",
                          "summary.max_g_load",
                          "summary.v_inf_out_mps",
                          "status",
                          "error"};
    EXPECT_EQ(table["columns"], columns);
    ASSERT_EQ(table["rows"].size(), 12u);
    EXPECT_EQ(out.result["summary"]["cases"], 12);
    EXPECT_EQ(out.result["summary"]["failed"], 0);
    for (std::size_t i = 0; i < 3; ++i)
        for (std::size_t j = 0; j < 4; ++j) {
            const json& row = table["rows"][i * 4 + j];  // the first axis varies slowest
            EXPECT_EQ(row[0], speeds[i]);
            EXPECT_DOUBLE_EQ(row[1].get<double>(), fpas[j]);
            json single = base;
            single["spec"]["initial_state"]["velocity_mps"] = speeds[i];
            single["spec"]["initial_state"]["flight_path_angle_deg"] = fpas[j];
            const json expected = row_of(single);
            for (std::size_t c = 0; c < expected.size(); ++c)
                EXPECT_EQ(row[2 + c], expected[c]) << i << "," << j;
            EXPECT_EQ(row[6], "succeeded");
            EXPECT_TRUE(row[7].is_null());
        }
}

TEST(Sweep, ZipPairsTheAxesAndEqualsTheFourJobs) {
    const json base = mars_simulate();
    const std::vector<double> speeds = {8000.0, 8500.0, 9000.0, 9500.0};
    const std::vector<double> banks = {0.0, 60.0, 120.0, 180.0};
    const json job =
        sweep_of(base,
                 {{{"path", "initial_state.velocity_mps"}, {"from", 8000.0}, {"to", 9500.0}, {"step", 500.0}},
                  {{"path", "control.bank_deg"}, {"values", banks}}},
                 "zip");
    const auto out = aga::api::run_job(job);
    const json& rows = out.result["table"]["rows"];
    ASSERT_EQ(rows.size(), 4u);
    for (std::size_t k = 0; k < 4; ++k) {
        json single = base;
        single["spec"]["initial_state"]["velocity_mps"] = speeds[k];
        single["spec"]["control"]["bank_deg"] = banks[k];
        const json expected = row_of(single);
        EXPECT_EQ(rows[k][0], speeds[k]);
        EXPECT_EQ(rows[k][1], banks[k]);
        for (std::size_t c = 0; c < expected.size(); ++c) EXPECT_EQ(rows[k][2 + c], expected[c]) << k;
    }
}

TEST(Sweep, AFailingCaseIsARowNotAFailedSweep) {
    const json job = {{"type", "sweep"},
                      {"spec",
                       {{"base", {{"type", "sleep"}, {"spec", {{"seconds", 0.0}}}}},
                        {"axes", {{{"path", "fail"}, {"values", {false, true, false}}}}},
                        {"outputs", {"summary.slept_s"}}}}};
    const auto out = aga::api::run_job(job);
    const json& rows = out.result["table"]["rows"];
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_EQ(rows[0], json({false, 0.0, "succeeded", nullptr}));
    EXPECT_EQ(rows[1], json({true, nullptr, "failed", "sleep job asked to fail"}));
    EXPECT_EQ(rows[2][2], "succeeded");
    EXPECT_EQ(out.result["summary"]["failed"], 1);
}

TEST(Sweep, EpochAxesAreCalendarStringsStepInDays) {
    json base = example("patch_rosetta_mars.json");
    base.erase("name");
    json axis = {{"path", "arrival.epoch"},
                 {"from", "2007-02-20T00:00:00 TDB"},
                 {"to", "2007-03-02T00:00:00 TDB"},
                 {"step", 5}};
    json job = {{"type", "sweep"}, {"spec", {{"base", base}, {"axes", json::array({axis})}}}};
    const json v = aga::api::validate_job(job);
    // 2007 is not a leap year: 20 Feb + 5 d = 25 Feb, + 5 d = 2 Mar.
    EXPECT_EQ(
        v["spec"]["axes"][0]["values"],
        json({"2007-02-20T00:00:00.000 TDB", "2007-02-25T00:00:00.000 TDB", "2007-03-02T00:00:00.000 TDB"}));
    json leap = job;
    leap["spec"]["axes"][0] = {{"path", "arrival.epoch"},
                               {"from", "2004-02-28T12:00:00 TDB"},
                               {"to", "2004-03-01T12:00:00 TDB"},
                               {"count", 3}};
    EXPECT_EQ(aga::api::validate_job(leap)["spec"]["axes"][0]["values"][1], "2004-02-29T12:00:00.000 TDB");
}

TEST(Sweep, InvalidAxesAreErrorsNamingTheField) {
    const json base = mars_simulate();
    const auto with_axis = [&](json axis) { return sweep_of(base, json::array({std::move(axis)}), "grid"); };
    EXPECT_EQ(field_of(with_axis({{"path", "initial_state.speed"}, {"values", {1.0}}})).substr(0, 17),
              "spec.axes[0].path");
    EXPECT_EQ(field_of(with_axis({{"path", "initial_state.velocity_mps"}, {"values", json::array()}}))
                  .substr(0, 19),
              "spec.axes[0].values");
    EXPECT_EQ(
        field_of(with_axis({{"path", "initial_state.velocity_mps"}, {"from", 1}, {"to", 2}, {"count", 0}}))
            .substr(0, 18),
        "spec.axes[0].count");
    EXPECT_EQ(
        field_of(with_axis({{"path", "initial_state.velocity_mps"}, {"from", 1}, {"to", 2}, {"step", -1}}))
            .substr(0, 17),
        "spec.axes[0].step");
    // One case out of range: the error names the field in the base spec and the case.
    const std::string bad =
        field_of(with_axis({{"path", "initial_state.velocity_mps"}, {"values", {9000.0, 9500.0, -5.0}}}));
    EXPECT_EQ(bad.substr(0, bad.find(" | ")), "spec.base.spec.initial_state.velocity_mps") << bad;
    EXPECT_NE(bad.find("case 2 of 3"), std::string::npos) << bad;
    // zip needs equal lengths
    const std::string zip =
        field_of(sweep_of(base,
                          {{{"path", "initial_state.velocity_mps"}, {"values", {9000.0, 9500.0}}},
                           {{"path", "control.bank_deg"}, {"values", {0.0}}}},
                          "zip"));
    EXPECT_EQ(zip.substr(0, 9), "spec.axes") << zip;
    EXPECT_EQ(
        field_of(with_axis({{"path", "initial_state.velocity_mps"}, {"values", {9000.0}}, {"count", 2}}))
            .substr(0, 12),
        "spec.axes[0]");
}

TEST(Sweep, TheCaseLimitIsAClearError) {
    aga::api::JobLimits five;
    five.max_sweep_cases = 5;
    const json job =
        sweep_of(mars_simulate(),
                 {{{"path", "initial_state.velocity_mps"}, {"values", {8000.0, 9000.0, 10000.0}}},
                  {{"path", "control.bank_deg"}, {"values", {0.0, 180.0}}}},
                 "grid");
    std::string f = "<valid>";
    try {
        aga::api::validate_job(job, aga::api::FilePolicy::refuse(), five);
    } catch (const ValidationError& e) {
        f = e.field() + " | " + e.what();
    }
    EXPECT_EQ(f.substr(0, f.find(" | ")), "spec.axes") << f;
    EXPECT_NE(f.find("6 cases"), std::string::npos) << f;
    EXPECT_NE(f.find("at most 5"), std::string::npos) << f;
}

// The work is bounded as a product: cases x passes per case against --max-evaluations. Six
// compare cases (two passes each) are 12 passes; an optimize case is population x (generations
// + 1) x islands + 1 passes.
TEST(Sweep, CasesTimesPassesIsBounded) {
    const json compare_base = mars_simulate();
    json job = sweep_of(compare_base,
                        {{{"path", "initial_state.velocity_mps"}, {"values", {8000.0, 9000.0, 10000.0}}},
                         {{"path", "control.bank_deg"}, {"values", {0.0, 180.0}}}},
                        "grid");
    job["spec"]["base"]["type"] = "compare";
    aga::api::JobLimits twelve;
    twelve.max_evaluations = 12;
    EXPECT_NO_THROW(aga::api::validate_job(job, aga::api::FilePolicy::refuse(), twelve));
    aga::api::JobLimits eleven;
    eleven.max_evaluations = 11;
    std::string f = "<valid>";
    try {
        aga::api::validate_job(job, aga::api::FilePolicy::refuse(), eleven);
    } catch (const ValidationError& e) {
        f = e.field() + " | " + e.what();
    }
    EXPECT_EQ(f.substr(0, f.find(" | ")), "spec.axes") << f;
    EXPECT_NE(f.find("12 passes in all (cases x 2 passes per compare case)"), std::string::npos) << f;
    EXPECT_NE(f.find("(11; agad --max-evaluations"), std::string::npos) << f;

    // Optimize cases: each within the limit on its own (population 8 x 11 generations x 1 island
    // + 1 = 89 passes), three of them together not within 200.
    json opt = {{"type", "sweep"},
                {"spec",
                 {{"base",
                   {{"type", "optimize"},
                    {"spec",
                     {{"body", "Mars"},
                      {"population", 8},
                      {"generations", 10},
                      {"nodes", 3},
                      {"initial_state",
                       {{"altitude_m", 162545.0},
                        {"velocity_mps", 9000.0},
                        {"flight_path_angle_deg", -11.0},
                        {"heading_deg", 45.0},
                        {"latitude_deg", 0.0},
                        {"longitude_deg", 0.0}}},
                      {"vehicle",
                       {{"mass_kg", 800.0},
                        {"reference_area_m2", 66.67},
                        {"nose_radius_m", 1.0},
                        {"aerodynamics", {{"model", "constant"}, {"cl", 0.2215}, {"cd", 0.63}}}}}}}}},
                  {"axes", {{{"path", "population"}, {"values", {8, 8, 8}}}}}}}};
    aga::api::JobLimits two_hundred;
    two_hundred.max_evaluations = 200;
    f = "<valid>";
    try {
        aga::api::validate_job(opt, aga::api::FilePolicy::refuse(), two_hundred);
    } catch (const ValidationError& e) {
        f = e.field() + " | " + e.what();
    }
    EXPECT_NE(f.find("267 passes in all (cases x 89 passes per optimize case)"), std::string::npos) << f;
    opt["spec"]["axes"][0]["values"] = {8, 8};
    EXPECT_NO_THROW(aga::api::validate_job(opt, aga::api::FilePolicy::refuse(), two_hundred));
}

TEST(Sweep, TableCsvQuotesWhatNeedsIt) {
    const json table = {{"columns", {"a", "b,c", "d"}},
                        {"rows", {{1.5, "x \"y\"", nullptr}, {2, true, "ok"}}}};
    EXPECT_EQ(aga::api::table_to_csv(table), "a,\"b,c\",d\n1.5,\"x \"\"y\"\"\",\n2,true,ok\n");
}
