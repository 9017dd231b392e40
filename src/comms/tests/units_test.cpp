// Unit tests: frames and replay windows, the fault shaper, scenarios, roster and state files,
// and hostile bytes fed straight into a transport's receive path.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "chorus/comms/faults.h"
#include "chorus/comms/frame.h"
#include "chorus/comms/memory_transport.h"
#include "chorus/comms/roster.h"
#include "chorus/comms/scenario.h"
#include "chorus/testing/data.h"
#include "core.h"
#include "sim_helpers.h"
#include "state_store.h"

namespace chorus::comms {
namespace {

FrameHeader Header(uint32_t from, uint32_t to, uint64_t counter) {
  FrameHeader h;
  h.sender = RobotId(from);
  h.sender_incarnation = 100;
  h.receiver = RobotId(to);
  h.receiver_incarnation = 200;
  h.counter = counter;
  return h;
}

TEST(Frame, SealOpenRoundTripAndTamperIsRejected) {
  const TeamKey key = TeamKeyFromPassphrase("k");
  const std::vector<uint8_t> body = {1, 2, 3, 4, 5};
  std::vector<uint8_t> f = SealFrame(Header(1, 2, 7), body, key);
  ASSERT_EQ(f.size(), body.size() + kFrameOverheadBytes);
  FrameHeader h;
  std::span<const uint8_t> out;
  ASSERT_EQ(OpenFrame(f, key, 1024, &h, &out), FrameVerdict::kAccepted);
  EXPECT_EQ(h.counter, 7u);
  EXPECT_EQ(std::vector<uint8_t>(out.begin(), out.end()), body);
  EXPECT_EQ(OpenFrame(f, TeamKeyFromPassphrase("other"), 1024, &h, &out), FrameVerdict::kBadMac);
  for (size_t i = 0; i < f.size(); ++i) {
    auto g = f;
    g[i] ^= 0x40;
    EXPECT_NE(OpenFrame(g, key, 1024, &h, &out), FrameVerdict::kAccepted) << "byte " << i;
  }
  EXPECT_EQ(OpenFrame(f, key, 2, &h, &out), FrameVerdict::kOversized);
  EXPECT_EQ(OpenFrame(std::span<const uint8_t>(f).first(f.size() - 1), key, 1024, &h, &out),
            FrameVerdict::kMalformed);
}

TEST(Frame, GateRejectsReplaysOtherReceiversAndOldIncarnations) {
  const TeamKey key = TeamKeyFromPassphrase("k");
  FrameGate gate(RobotId(2), 200, key, 1024);
  FrameGate::Accepted a;
  const std::vector<uint8_t> body = {9};
  auto f1 = SealFrame(Header(1, 2, 1), body, key);
  EXPECT_EQ(gate.Check(f1, &a), FrameVerdict::kAccepted);
  EXPECT_TRUE(a.new_incarnation);
  EXPECT_EQ(gate.Check(f1, &a), FrameVerdict::kReplayed);
  EXPECT_EQ(gate.Check(SealFrame(Header(1, 3, 2), body, key), &a), FrameVerdict::kWrongReceiver);
  FrameHeader old_rx = Header(1, 2, 3);
  old_rx.receiver_incarnation = 199;
  EXPECT_EQ(gate.Check(SealFrame(old_rx, body, key), &a), FrameVerdict::kWrongReceiver);
  FrameHeader newer = Header(1, 2, 1);
  newer.sender_incarnation = 101;
  EXPECT_EQ(gate.Check(SealFrame(newer, body, key), &a), FrameVerdict::kAccepted);
  EXPECT_TRUE(a.new_incarnation);
  EXPECT_EQ(gate.Check(SealFrame(Header(1, 2, 50), body, key), &a), FrameVerdict::kStaleIncarnation);
  // Out-of-order counters inside the window are fine once; far behind is a replay.
  FrameGate g2(RobotId(2), 200, key, 1024);
  for (uint64_t c : {10ull, 5ull, 7ull, 70000ull, 10000ull})
    EXPECT_EQ(g2.Check(SealFrame(Header(1, 2, c), body, key), &a), FrameVerdict::kAccepted) << c;
  EXPECT_EQ(g2.Check(SealFrame(Header(1, 2, 10000), body, key), &a), FrameVerdict::kReplayed);
  EXPECT_EQ(g2.Check(SealFrame(Header(1, 2, 11), body, key), &a), FrameVerdict::kReplayed);  // behind
}

TEST(Faults, ShaperLossRateDelaysStallsAndCap) {
  FaultProfile p;
  p.loss = 0.45;
  p.delay_base_s = 0.01;
  p.delay_jitter_s = 0.05;
  p.delay_max_s = 8.0;
  p.stall_rate_per_min = 3.0;
  std::string why;
  ASSERT_TRUE(p.IsValid(&why)) << why;
  LinkShaper s(p, 1);
  std::vector<int64_t> rel;
  int64_t max_delay = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const int64_t t = static_cast<int64_t>(i) * 30 * kNsPerMs;  // 10 minutes
    rel.clear();
    s.Admit(t, 1000, true, &rel);
    for (int64_t r : rel) max_delay = std::max(max_delay, r - t);
  }
  EXPECT_NEAR(static_cast<double>(s.counters().lost) / n, 0.45, 0.02);
  EXPECT_GT(s.counters().stalls, 10u);
  EXPECT_LE(NsToSeconds(max_delay), 8.0 + 1e-6);
  EXPECT_GT(NsToSeconds(max_delay), 3.0);
  FaultProfile cap;
  cap.bandwidth_bytes_per_s = 1e5;
  LinkShaper c(cap, 1);
  int64_t last = 0;
  for (int i = 0; i < 100; ++i) {
    rel.clear();
    c.Admit(0, 1000, true, &rel);
    ASSERT_EQ(rel.size(), 1u);
    last = rel[0];
  }
  EXPECT_NEAR(NsToSeconds(last), 1.0, 1e-3);  // 100 kB at 100 kB/s
  FaultProfile bad;
  bad.loss = 1.5;
  EXPECT_FALSE(bad.IsValid(&why));
}

TEST(Scenario, RandomScheduleIsSeededNonOverlappingAndAppliesToLinks) {
  ScenarioOptions o;
  o.kind = ScenarioKind::kRandom;
  o.mission_duration_s = 1000;
  o.random_count = 3;
  o.random_duration_s = 90;
  o.seed = 5;
  ConnectivityScenario a(o), b(o);
  for (uint32_t r = 0; r < 8; ++r) {
    auto d = a.DisconnectionsOf(RobotId(r));
    ASSERT_EQ(d.size(), 3u);
    for (size_t i = 0; i < d.size(); ++i) {
      EXPECT_NEAR(d[i].end_s - d[i].start_s, 90.0, 1e-9);
      if (i > 0) {
        EXPECT_GE(d[i].start_s, d[i - 1].end_s);
      }
      EXPECT_LE(d[i].end_s, 1000.0);
    }
    EXPECT_EQ(d.front().start_s, b.DisconnectionsOf(RobotId(r)).front().start_s);
    const int64_t mid = SecondsToNs((d[1].start_s + d[1].end_s) / 2);
    EXPECT_TRUE(a.NodeDown(RobotId(r), mid));
    EXPECT_FALSE(a.LinkUp(RobotId(r), RobotId((r + 1) % 8), mid));
  }
  ScenarioOptions base;
  base.kind = ScenarioKind::kBase;
  base.base_stations = {RobotId(9)};
  ConnectivityScenario bs(base);
  bs.SetPosition(RobotId(0), 0, {10, 0, 0});
  bs.SetPosition(RobotId(0), SecondsToNs(10), {110, 0, 0});
  bs.SetPosition(RobotId(1), 0, {0, 50, 0});
  EXPECT_TRUE(bs.LinkUp(RobotId(0), RobotId(9), SecondsToNs(5)));   // at x = 60
  EXPECT_FALSE(bs.LinkUp(RobotId(0), RobotId(9), SecondsToNs(8)));  // at x = 90
  EXPECT_TRUE(bs.LinkUp(RobotId(0), RobotId(1), SecondsToNs(1)));
  EXPECT_FALSE(bs.LinkUp(RobotId(0), RobotId(2), SecondsToNs(1)));  // 2 has no position
}

TEST(Roster, LoadsAndReportsEveryProblem) {
  const auto dir = chorus::testing::MakeTempDir("comms-roster");
  const std::string good = (dir / "r.yaml").string();
  std::ofstream(good) << "team_key_file: team.key\nrobots:\n  - {id: 0, address: 127.0.0.1, port: 4000}\n"
                         "  - {id: 1, address: 127.0.0.1, port: 4001, base_station: true}\n";
  auto r = LoadRoster(good);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->robots.size(), 2u);
  EXPECT_TRUE(r->robots[1].base_station);
  EXPECT_EQ(r->team_key_file, (dir / "team.key").string());
  const std::string bad = (dir / "bad.yaml").string();
  std::ofstream(bad) << "robots:\n  - {id: 0, port: 99999}\n  - {id: 0, address: x, port: 1}\n  - {address: y}\n";
  auto b = LoadRoster(bad);
  ASSERT_FALSE(b.ok());
  const std::string m = b.status().message();
  EXPECT_NE(m.find("robots[0]: missing 'address'"), std::string::npos) << m;
  EXPECT_NE(m.find("99999"), std::string::npos) << m;
  EXPECT_NE(m.find("robots[2]: missing 'id'"), std::string::npos) << m;
  EXPECT_FALSE(LoadRoster((dir / "absent.yaml").string()).ok());
  EXPECT_FALSE(LoadTeamKey((dir / "absent.key").string()).ok());
  std::ofstream(dir / "short.key") << "abcd\n";
  EXPECT_FALSE(LoadTeamKey((dir / "short.key").string()).ok());
  ASSERT_TRUE(WriteNewTeamKey((dir / "team.key").string()).ok());
  EXPECT_TRUE(LoadTeamKey((dir / "team.key").string()).ok());
}

TEST(StateStore, TornTailIsTruncatedAndCorruptionIsAnError) {
  const auto dir = chorus::testing::MakeTempDir("comms-state");
  const std::string path = (dir / "s.state").string();
  internal::LoadedState st;
  {
    auto store = internal::StateStore::Open(path, RobotId(1), &st);
    ASSERT_TRUE(store.ok());
    wire::StateRecord r;
    r.mutable_meta()->set_robot(1);
    r.mutable_meta()->set_last_incarnation(77);
    r.mutable_meta()->set_stream_epoch(70);
    ASSERT_TRUE((*store)->Append(r).ok());
    wire::StateRecord m;
    m.mutable_message()->set_topic_id(5);
    m.mutable_message()->set_destination(2);
    m.mutable_message()->set_message_index(1);
    m.mutable_message()->set_payload("hello");
    ASSERT_TRUE((*store)->Append(m).ok());
  }
  {
    std::ofstream f(path, std::ios::app | std::ios::binary);
    f.write("\x20\x00", 2);  // a record cut short
  }
  auto again = internal::StateStore::Open(path, RobotId(1), &st);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(st.last_incarnation, 77u);
  EXPECT_EQ(st.torn_tail_bytes, 2u);
  EXPECT_EQ((st.messages[{5, 2}].size()), 1u);
  again->reset();
  EXPECT_FALSE(internal::StateStore::Open(path, RobotId(3), &st).ok());  // another robot's file
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(14);
    f.put('\x7f');
  }
  auto corrupt = internal::StateStore::Open(path, RobotId(1), &st);
  ASSERT_FALSE(corrupt.ok());
  EXPECT_NE(corrupt.status().message().find("byte 0"), std::string::npos) << corrupt.status().ToString();
}

TEST(ReceivePath, HostileBytesAreCountedDropsNeverCrashes) {
  ManualClock clock(kNsPerSecond);
  const Roster roster = testing::MakeRoster(2);
  TransportOptions o = testing::MakeOptions(roster, 0);
  auto core = internal::TransportCore::Create(o, &clock);
  ASSERT_TRUE(core.ok());
  auto& t = **core;
  std::mt19937_64 rng(42);
  for (int i = 0; i < 2000; ++i) {
    std::vector<uint8_t> junk(rng() % 300);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    if (i % 2 && junk.size() > 4) {
      junk[0] = 'C';
      junk[1] = 'H';
      junk[2] = kWireVersion;
      junk[3] = 0;
    }
    t.InjectFrameForTest(RobotId(1), junk);
  }
  // Authentic frames with garbage bodies: accepted by the gate, rejected by the decoder.
  for (uint64_t c = 1; c <= 50; ++c) {
    FrameHeader h;
    h.flags = kFrameFlagHandshake;
    h.sender = RobotId(1);
    h.sender_incarnation = 5;
    h.receiver = RobotId(0);
    h.counter = c;
    std::vector<uint8_t> body(c * 3);
    for (auto& b : body) b = static_cast<uint8_t>(rng());
    t.InjectFrameForTest(RobotId(1), SealFrame(h, body, o.key));
  }
  const StatsSnapshot s = t.Stats();
  EXPECT_EQ(s.drops.malformed_frame + s.drops.bad_mac + s.drops.oversized, 2000u);
  EXPECT_EQ(s.drops.undecodable, 50u);
  EXPECT_EQ(s.messages_accepted, 0u);
}

}  // namespace
}  // namespace chorus::comms
