// The trajectory codec, the error boundary and the flags (the store itself: test_store_conformance.cpp).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "aga/api/job.hpp"
#include "aga/server/service.hpp"
#include "aga/server/trajectory_codec.hpp"
#include "daemon_process.hpp"

using namespace aga::server;
using json = nlohmann::json;

namespace {

TEST(ServerTrajectoryCodec, RoundTripsExactlyAndRejectsGarbage) {
    aga::api::TrajectoryTable t;
    t.columns = {"t_s", "altitude_m", "speed_mps"};
    for (int i = 0; i < 1000; ++i) t.rows.push_back({i * 0.1, 1e5 - i * 3.3, 9000.0 + 1.0 / (i + 1)});
    t.rows[5][1] = std::numeric_limits<double>::quiet_NaN();
    const std::string blob = encode_trajectory(t);
    EXPECT_LT(blob.size(), 1000 * 3 * 8u);  // compressed
    const auto back = decode_trajectory(blob);
    EXPECT_EQ(back.columns, t.columns);
    ASSERT_EQ(back.rows.size(), t.rows.size());
    EXPECT_EQ(back.rows[999][2], t.rows[999][2]);
    EXPECT_TRUE(std::isnan(back.rows[5][1]));
    EXPECT_THROW(decode_trajectory("nonsense"), std::runtime_error);
    EXPECT_THROW(decode_trajectory(blob.substr(0, blob.size() / 2)), std::runtime_error);
}

TEST(ServerTrajectoryCodec, DecimationKeepsEndsAndTheLimit) {
    aga::api::TrajectoryTable t{{"i"}, {}};
    for (int i = 0; i < 1001; ++i) t.rows.push_back({double(i)});
    decimate(t, 11);
    ASSERT_EQ(t.rows.size(), 11u);
    EXPECT_EQ(t.rows.front()[0], 0.0);
    EXPECT_EQ(t.rows[1][0], 100.0);
    EXPECT_EQ(t.rows.back()[0], 1000.0);
    decimate(t, 100);  // under the limit: unchanged
    EXPECT_EQ(t.rows.size(), 11u);
}

TEST(ServerBoundary, InternalErrorsNeverLeakExceptionText) {
    const HttpError e = error_for(std::make_exception_ptr(std::runtime_error("secret /etc/passwd detail")));
    EXPECT_EQ(e.status, 500);
    EXPECT_EQ(e.code, "internal_error");
    EXPECT_EQ(error_document(e.code, e.message).dump().find("secret"), std::string::npos);
    const HttpError bad = error_for(std::make_exception_ptr(std::logic_error("vector::at")));
    EXPECT_EQ(bad.message.find("vector"), std::string::npos);
    const HttpError v = error_for(std::make_exception_ptr(aga::api::ValidationError("spec.x", "x is wrong")));
    EXPECT_EQ(v.status, 400);
    EXPECT_EQ(v.field, "spec.x");
    EXPECT_EQ(error_document(v.code, v.message, v.field)["error"]["field"], "spec.x");
}

TEST(ServerBoundary, FindsNonFiniteNumbersByPath) {
    json j = {{"spec", {{"a", 1.0}, {"list", {1.0, std::numeric_limits<double>::infinity()}}}}};
    EXPECT_EQ(find_non_finite(j), "spec.list[1]");
    EXPECT_FALSE(find_non_finite(json{{"x", 1}}));
}

TEST(ServerConfig, ParsesFlagsAndRejectsBadOnes) {
    const auto c = parse_args({"--listen", "0.0.0.0:0", "--db", "x.db", "--workers", "3", "--kernels", "k.tm",
                               "--token=t", "--max-queue", "7", "--max-attempts", "2"});
    ASSERT_TRUE(c);
    EXPECT_EQ(c->host, "0.0.0.0");
    EXPECT_EQ(c->port, 0);
    EXPECT_EQ(c->workers, 3u);
    EXPECT_EQ(c->kernels_path, "k.tm");
    EXPECT_EQ(c->token, "t");
    EXPECT_EQ(c->max_queue, 7u);
    EXPECT_EQ(parse_args({})->port, 8470);
    EXPECT_THROW(parse_args({"--listen", "nohost"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--listen", "h:99999"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--workers", "0"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--workers"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--frobnicate"}), std::invalid_argument);
    // Hosts sharing a store: an id of their own, a lease renewed at least three times a period.
    const auto h = parse_args({"--host-id", "node-a", "--lease-ms", "3000", "--heartbeat-ms", "500"});
    EXPECT_EQ(h->host_id, "node-a");
    EXPECT_EQ(h->lease_ms, 3000);
    EXPECT_FALSE(parse_args({})->host_id.empty());  // hostname-pid
    EXPECT_THROW(parse_args({"--lease-ms", "3000", "--heartbeat-ms", "1001"}), std::invalid_argument);
    EXPECT_THROW(parse_args({"--host-id", ""}), std::invalid_argument);
}

}  // namespace
