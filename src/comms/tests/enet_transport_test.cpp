// ENet transports of several robots in one process, on loopback with real time (a few seconds).
#include <gtest/gtest.h>

#include <iostream>
#include <thread>

#include "chorus/comms/net_util.h"
#include "chorus/comms/transport.h"
#include "sim_helpers.h"

namespace chorus::comms {
namespace {

using testing::DeliveryLog;
using testing::MakeOptions;
using testing::MakePayload;

struct EnetTeam {
  SteadyClock clock;
  std::vector<std::unique_ptr<Transport>> robots;
  std::vector<DeliveryLog> logs;

  explicit EnetTeam(int n, const std::function<void(TransportOptions&)>& tweak = nullptr) {
    auto ports = PickFreeUdpPorts(n);
    EXPECT_TRUE(ports.ok());
    Roster roster;
    for (int i = 0; i < n; ++i)
      roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", (*ports)[i], false});
    robots.resize(n);
    logs.resize(n);
    for (int i = 0; i < n; ++i) {
      TransportOptions o = MakeOptions(roster, i);
      if (tweak) tweak(o);
      auto t = CreateEnetTransport(o, &clock);
      EXPECT_TRUE(t.ok()) << t.status().ToString();
      robots[i] = std::move(t).value();
      EXPECT_TRUE(robots[i]->RegisterTopic("pose", TopicOptions{}).ok());
      EXPECT_TRUE(robots[i]->Subscribe("pose", [this, i](const Message& m) { logs[i].Add(i, m); }).ok());
    }
  }
  void RunFor(double s) {
    const int64_t end = clock.NowNs() + SecondsToNs(s);
    while (clock.NowNs() < end)
      for (auto& r : robots) ASSERT_TRUE(r->Poll(0.001).ok());
  }
  bool Drained() const {
    for (const auto& r : robots)
      if (r->PendingBytes() > 0) return false;
    return true;
  }
};

TEST(EnetTransport, ReliableDeliveryUnderSocketLevelLossAndStatisticsMatchTheSockets) {
  EnetTeam team(3, [](TransportOptions& o) {
    o.faults.loss = 0.2;
    o.faults.delay_jitter_s = 0.005;
    o.faults.delay_max_s = 0.1;
    o.faults.seed = 3;
  });
  team.RunFor(1.0);
  for (int k = 0; k < 60; ++k) {
    for (int from = 0; from < 3; ++from)
      for (int to = 0; to < 3; ++to)
        if (from != to) {
          const uint64_t idx = team.robots[from]->Published("pose", RobotId(to)) + 1;
          ASSERT_TRUE(team.robots[from]->Publish("pose", RobotId(to), MakePayload(from, to, idx, k % 10 == 0 ? 40000 : 300)).ok());
        }
    team.RunFor(0.02);
  }
  // ENet doubles its retransmission timeout on every loss of the same fragment, so a few
  // unlucky fragments can hold a link for seconds: allow up to 40 s.
  for (int k = 0; k < 400 && !team.Drained(); ++k) team.RunFor(0.1);
  if (!team.Drained()) {
    for (auto& r : team.robots) {
      const StatsSnapshot st = r->Stats();
      std::cerr << "robot " << r->self().value() << " pending " << r->PendingBytes() << " neighbors "
                << r->Neighbors().size() << " drops " << st.drops.Total() << "\n";
      for (const auto& l : st.links)
        std::cerr << "  link " << l.peer.value() << " up " << l.up << " ups " << l.ups << " downs "
                  << l.downs << " sent " << l.frames_sent << " rx " << l.frames_received
                  << " driver " << l.driver_queued_bytes << " queue " << l.queue_bytes << "\n";
      for (const auto& [k, ss] : st.sent)
        std::cerr << "  to " << k.first.value() << " " << k.second << " msgs " << ss.messages
                  << " acked " << ss.acked_messages << " chunks " << ss.chunks_sent << " rtx "
                  << ss.chunks_retransmitted << " outbox " << ss.outbox_messages << "\n";
    }
  }
  ASSERT_TRUE(team.Drained());
  for (int to = 0; to < 3; ++to) {
    EXPECT_EQ(team.logs[to].duplicates + team.logs[to].out_of_order + team.logs[to].corrupt, 0u);
    for (int from = 0; from < 3; ++from) {
      if (from != to) {
        EXPECT_EQ((team.logs[to].last[{static_cast<uint32_t>(from), "pose"}]), 60u);
      }
    }
  }
  std::vector<StatsSnapshot> s;
  for (auto& r : team.robots) s.push_back(r->Stats());
  for (int a = 0; a < 3; ++a) {
    uint64_t per_link = 0, frames = 0, lost = 0, chunks = 0, retransmitted = 0;
    for (const auto& [key, ss] : s[a].sent) {
      chunks += ss.chunks_sent;
      retransmitted += ss.chunks_retransmitted;
    }
    for (const LinkStats& l : s[a].links) {
      per_link += l.socket_bytes_sent;
      frames += l.frame_bytes_sent;
      lost += l.injected.lost;
    }
    // Our per-link socket counters add up to ENet's host total exactly.
    EXPECT_EQ(per_link + s[a].host_unattributed_bytes_sent, s[a].host_bytes_sent);
    // Every frame went out in a datagram (plus ENet's headers and its connection traffic).
    EXPECT_GT(per_link, frames);
    // The injected loss (20 % of datagrams, data and acks) made us send chunks again.
    EXPECT_GT(static_cast<double>(retransmitted), 0.1 * static_cast<double>(chunks));
    EXPECT_GT(lost, 0u);
    EXPECT_EQ(s[a].drops.Total(), 0u);
  }
  // What a's socket sent to b is what b's socket received from a (loopback: within 5%).
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      if (a == b) continue;
      const LinkStats* ab = nullptr;
      const LinkStats* ba = nullptr;
      for (const auto& l : s[a].links)
        if (l.peer == RobotId(b)) ab = &l;
      for (const auto& l : s[b].links)
        if (l.peer == RobotId(a)) ba = &l;
      ASSERT_TRUE(ab && ba);
      EXPECT_NEAR(static_cast<double>(ab->socket_bytes_sent), static_cast<double>(ba->socket_bytes_received),
                  0.05 * static_cast<double>(ab->socket_bytes_sent));
    }
}

TEST(EnetTransport, WrongKeyProcessGetsZeroMessagesAccepted) {
  EnetTeam team(3, [](TransportOptions& o) {
    if (o.self == RobotId(2)) o.key = TeamKeyFromPassphrase("wrong");
  });
  for (int k = 0; k < 40; ++k) {
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(team.robots[i]->Publish("pose", kAllRobots, MakePayload(i, 0, k, 100)).ok());
    team.RunFor(0.05);
  }
  const StatsSnapshot bad = team.robots[2]->Stats();
  RecordProperty("wrong_key_messages_accepted", std::to_string(bad.messages_accepted));
  RecordProperty("wrong_key_bad_mac_drops", std::to_string(bad.drops.bad_mac));
  RecordProperty("team_robot0_bad_mac_drops", std::to_string(team.robots[0]->Stats().drops.bad_mac));
  RecordProperty("team_robot0_messages_accepted", std::to_string(team.robots[0]->Stats().messages_accepted));
  EXPECT_EQ(bad.messages_accepted, 0u);
  EXPECT_GT(bad.drops.bad_mac, 0u);
  EXPECT_TRUE(team.robots[2]->Neighbors().empty());
  const StatsSnapshot good = team.robots[0]->Stats();
  EXPECT_GT(good.drops.bad_mac, 0u);
  EXPECT_GT(good.messages_accepted, 0u);
  for (const auto& [key, rs] : good.received) EXPECT_NE(key.first, RobotId(2));
}

}  // namespace
}  // namespace chorus::comms
