// The short CI variant of `chorus comms-bench`: robot processes on loopback with loss, delays, a
// disconnection per robot and a SIGKILL + restart; every reliable message exactly once, in order,
// and (when an AF_PACKET capture is possible) statistics within 5% of what the sockets sent.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "chorus/testing/data.h"

namespace {

TEST(CommsBench, FourProcessesExactlyOnceInOrderAcrossDisconnectionAndRestart) {
  const auto chorus = chorus::testing::BinDir() / "chorus";
  if (!std::filesystem::exists(chorus)) GTEST_SKIP() << "chorus binary not built: " << chorus;
  const auto dir = chorus::testing::MakeTempDir("comms-bench-test");
  const std::string json = (dir / "out.json").string();
  const std::string cmd = chorus.string() +
                          " comms-bench --robots 4 --loss 0.2 --delay-max 1 --stall-rate 3 --duration 6"
                          " --scenario random --random-count 1 --random-duration 2 --restart 2:2:0.5"
                          " --keyframe-hz 0.5 --capture --drain-timeout 15 --seed 3 --workdir " +
                          (dir / "work").string() + " --json " + json + " > " + (dir / "out.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(json);
  nlohmann::json j;
  in >> j;
  EXPECT_TRUE(j["drained"].get<bool>());
  EXPECT_GT(j["reliable"]["messages_sent"].get<uint64_t>(), 300u);
  EXPECT_TRUE(j["reliable"]["exactly_once_in_order"].get<bool>()) << j["reliable"].dump();
  EXPECT_EQ(j["corrupt_payloads"].get<uint64_t>(), 0u);
  EXPECT_EQ(j["unreliable_went_back_in_time"].get<uint64_t>(), 0u);
  EXPECT_GT(j["table2"]["packet_drop_percent"].get<double>(), 15.0);
  for (const auto& c : j["socket_checks"])
    EXPECT_EQ(c["links_sum_bytes"].get<uint64_t>(), c["enet_total_sent_bytes"].get<uint64_t>());
  if (j.contains("stats_vs_capture_max_error")) {
    EXPECT_LT(j["stats_vs_capture_max_error"].get<double>(), 0.05);
  }
}

}  // namespace
