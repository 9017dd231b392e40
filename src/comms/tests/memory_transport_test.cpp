#include "chorus/comms/memory_transport.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "chorus/testing/data.h"
#include "sim_helpers.h"

namespace chorus::comms {
namespace {

using testing::CheckPayload;
using testing::DeliveryLog;
using testing::MakeOptions;
using testing::MakePayload;
using testing::MakeRoster;

constexpr int64_t kStepNs = 5 * kNsPerMs;

struct Team {
  ManualClock clock{kNsPerSecond};
  std::unique_ptr<MemoryNetwork> net;
  std::vector<std::unique_ptr<Transport>> robots;
  std::vector<DeliveryLog> logs;
  std::vector<TransportOptions> options;

  Team(int n, const std::function<void(TransportOptions&)>& tweak = nullptr) {
    net = std::make_unique<MemoryNetwork>(&clock);
    const Roster roster = MakeRoster(n);
    robots.resize(n);
    logs.resize(n);
    for (int i = 0; i < n; ++i) {
      options.push_back(MakeOptions(roster, i));
      if (tweak) tweak(options.back());
      Start(i);
    }
  }
  void Start(int i) {
    auto t = net->CreateEndpoint(options[i]);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    robots[i] = std::move(t).value();
    TopicOptions pose;
    pose.priority = 6;
    TopicOptions kf;
    kf.priority = 1;
    TopicOptions latest;
    latest.reliability = Reliability::kUnreliableLatest;
    latest.max_message_bytes = 4096;
    ASSERT_TRUE(robots[i]->RegisterTopic("pose", pose).ok());
    ASSERT_TRUE(robots[i]->RegisterTopic("keyframe", kf).ok());
    ASSERT_TRUE(robots[i]->RegisterTopic("latest", latest).ok());
    for (const char* topic : {"pose", "keyframe", "latest"}) {
      ASSERT_TRUE(robots[i]
                      ->Subscribe(topic, [this, i](const Message& m) {
                        logs[i].Add(static_cast<uint32_t>(i), m);
                      })
                      .ok());
    }
  }
  void Step(int64_t dt_ns = kStepNs) {
    clock.Advance(dt_ns);
    for (auto& r : robots) {
      if (r) {
        ASSERT_TRUE(r->Poll(0).ok());
      }
    }
  }
  void RunFor(double s) {
    const int64_t end = clock.NowNs() + SecondsToNs(s);
    while (clock.NowNs() < end) Step();
  }
  void Publish(int from, int to, const std::string& topic, size_t size) {
    const uint64_t idx = robots[from]->Published(topic, RobotId(to)) + 1;
    auto r = robots[from]->Publish(topic, RobotId(to), MakePayload(from, to, idx, size));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_EQ(r->index, idx);
  }
};

TEST(MemoryTransport, DeliversReliableAndUnreliableBetweenTwoRobots) {
  Team team(2);
  team.RunFor(1.0);
  EXPECT_EQ(team.robots[0]->Neighbors(), std::vector<RobotId>{RobotId(1)});
  for (int k = 0; k < 20; ++k) {
    team.Publish(0, 1, "pose", 200);
    team.Publish(0, 1, "keyframe", 50000);
    team.Step();
  }
  team.RunFor(2.0);
  const DeliveryLog& log = team.logs[1];
  EXPECT_EQ(log.count.at({0, "pose"}), 20u);
  EXPECT_EQ(log.count.at({0, "keyframe"}), 20u);
  EXPECT_EQ(log.duplicates + log.out_of_order + log.corrupt, 0u);
  EXPECT_EQ(team.robots[0]->PendingBytes(), 0u);
  const StatsSnapshot s = team.robots[1]->Stats();
  EXPECT_EQ(s.drops.Total(), 0u);
  EXPECT_EQ(s.messages_accepted, 40u);
}

TEST(MemoryTransport, ExactlyOnceInOrderUnderLossStallsDisconnectionAndRestart) {
  const auto dir = chorus::testing::MakeTempDir("comms-restart");
  Team team(4, [&](TransportOptions& o) {
    o.faults.loss = 0.45;
    o.faults.duplicate = 0.05;
    o.faults.reorder = 0.05;
    o.faults.delay_base_s = 0.005;
    o.faults.delay_jitter_s = 0.02;
    o.faults.delay_max_s = 3.0;
    o.faults.stall_rate_per_min = 2.0;
    o.faults.seed = 7;
    o.scenario.kind = ScenarioKind::kScripted;
    o.scenario.start_ns = kNsPerSecond;
    // Robot 3 loses every link for 20 s.
    for (int r = 0; r < 3; ++r) o.scenario.outages.push_back({RobotId(3), RobotId(r), 10.0, 30.0});
    o.state_file = (dir / ("robot" + std::to_string(o.self.value()) + ".state")).string();
  });
  std::mt19937_64 rng(42);
  for (int step = 0; step < 50 * 200; ++step) {  // 50 s
    const double t = step * 0.005;
    if (step % 20 == 0) {  // 10 Hz poses to everyone
      for (int from = 0; from < 4; ++from) {
        if (!team.robots[from]) continue;
        for (int to = 0; to < 4; ++to) {
          if (to != from) team.Publish(from, to, "pose", 200);
        }
      }
    }
    if (step % 200 == 0) {  // 1 Hz keyframes of 20..60 kB to one robot
      for (int from = 0; from < 4; ++from) {
        if (!team.robots[from]) continue;
        const int to = (from + 1 + static_cast<int>(rng() % 3)) % 4;
        team.Publish(from, to, "keyframe", 20000 + rng() % 40000);
      }
    }
    if (std::abs(t - 20.0) < 1e-9) team.robots[2].reset();  // robot 2 dies
    if (std::abs(t - 23.0) < 1e-9) team.Start(2);            // and restarts from its state
    team.Step();
  }
  // Drain: no new messages, everything queued must arrive.
  for (int k = 0; k < 200 && [&] {
         uint64_t p = 0;
         for (auto& r : team.robots) p += r->PendingBytes();
         return p > 0;
       }(); ++k) {
    team.RunFor(0.5);
  }
  for (int to = 0; to < 4; ++to) {
    const DeliveryLog& log = team.logs[to];
    EXPECT_EQ(log.out_of_order, 0u) << "receiver " << to;
    EXPECT_EQ(log.corrupt, 0u) << "receiver " << to;
    // Robot 2 restarted: a message delivered in the instant before it died may come again.
    if (to != 2) {
      EXPECT_EQ(log.duplicates, 0u) << "receiver " << to;
    }
    for (int from = 0; from < 4; ++from) {
      if (from == to) continue;
      for (const char* topic : {"pose", "keyframe"}) {
        const uint64_t published = team.robots[from]->Published(topic, RobotId(to));
        EXPECT_GT(published, 0u);
        auto it = log.last.find({static_cast<uint32_t>(from), topic});
        ASSERT_NE(it, log.last.end()) << from << "->" << to << " " << topic;
        EXPECT_EQ(it->second, published) << from << "->" << to << " " << topic;
      }
    }
  }
  const StatsSnapshot s = team.robots[0]->Stats();
  EXPECT_GT(s.restarts_seen, 0u);
  uint64_t lost = 0;
  for (const auto& l : s.links) lost += l.injected.lost;
  EXPECT_GT(lost, 100u);
}

// Four robots on a line 60 m apart with a 75 m range: only neighbours hear each other.
TEST(MemoryTransport, DistanceScenarioRelaysAlongALineAndStopsWhenTheMiddleLinkDrops) {
  Team team(4, [](TransportOptions& o) {
    o.scenario.kind = ScenarioKind::kDistance;
    o.scenario.range_m = 75.0;
  });
  auto place = [&](double x2) {
    for (auto& r : team.robots) {
      const int64_t t = team.clock.NowNs();
      r->SetPosition(RobotId(0), t, {0, 0, 0});
      r->SetPosition(RobotId(1), t, {60, 0, 0});
      r->SetPosition(RobotId(2), t, {x2, 0, 0});
      r->SetPosition(RobotId(3), t, {x2 + 60, 0, 0});
    }
  };
  place(120);
  team.RunFor(3.0);
  EXPECT_EQ(team.robots[0]->Neighbors(), std::vector<RobotId>{RobotId(1)});
  EXPECT_EQ(team.robots[0]->Reachable().size(), 3u);
  std::vector<uint32_t> hops;
  ASSERT_TRUE(team.robots[3]->Subscribe("pose", [&](const Message& m) {
    team.logs[3].Add(3, m);
    hops.push_back(m.hops);
  }).ok());
  for (int k = 0; k < 10; ++k) {
    team.Publish(0, 3, "pose", 300);
    team.Step();
  }
  team.RunFor(1.0);
  ASSERT_EQ((team.logs[3].count[{0, "pose"}]), 10u);
  EXPECT_EQ(hops.front(), 2u);  // relayed by robots 1 and 2
  // Robot 2 and 3 move away: link 1-2 (the middle one) breaks, 2-3 stays.
  place(200);
  team.RunFor(7.0);
  EXPECT_TRUE(team.robots[0]->Reachable() == std::vector<RobotId>{RobotId(1)});
  for (int k = 0; k < 10; ++k) {
    team.Publish(0, 3, "pose", 300);
    team.Step();
  }
  team.RunFor(3.0);
  EXPECT_EQ((team.logs[3].count[{0, "pose"}]), 10u);  // nothing crosses the gap
  // They come back: delivery resumes, with the queued messages first and in order.
  place(120);
  team.RunFor(5.0);
  EXPECT_EQ((team.logs[3].count[{0, "pose"}]), 20u);
  EXPECT_EQ(team.logs[3].duplicates + team.logs[3].out_of_order, 0u);
}

TEST(MemoryTransport, WrongKeyProcessGetsZeroMessagesAccepted) {
  ManualClock clock(kNsPerSecond);
  MemoryNetwork net(&clock);
  const Roster roster = MakeRoster(3);
  std::vector<std::unique_ptr<Transport>> robots;
  for (int i = 0; i < 3; ++i) {
    auto t = net.CreateEndpoint(MakeOptions(roster, i, i == 2 ? "not the team key" : "team"));
    ASSERT_TRUE(t.ok());
    robots.push_back(std::move(t).value());
    ASSERT_TRUE(robots.back()->RegisterTopic("pose", TopicOptions{}).ok());
  }
  for (int step = 0; step < 1000; ++step) {
    if (step % 10 == 0) {
      for (int i = 0; i < 3; ++i) {
        ASSERT_TRUE(robots[i]->Publish("pose", kAllRobots, MakePayload(i, 9, step, 100)).ok());
      }
    }
    clock.Advance(kStepNs);
    for (auto& r : robots) ASSERT_TRUE(r->Poll(0).ok());
  }
  const StatsSnapshot bad = robots[2]->Stats();
  EXPECT_EQ(bad.messages_accepted, 0u);
  EXPECT_TRUE(robots[2]->Neighbors().empty());
  EXPECT_GT(bad.drops.bad_mac, 0u);
  for (int i = 0; i < 2; ++i) {
    const StatsSnapshot good = robots[i]->Stats();
    EXPECT_GT(good.drops.bad_mac, 0u);
    EXPECT_GT(good.messages_accepted, 0u);  // the two good robots talk to each other
    for (const auto& [key, rs] : good.received) EXPECT_NE(key.first, RobotId(2));
  }
}

TEST(MemoryTransport, UnreliableLatestNeverGoesBackInTimeUnderDuplicationAndReordering) {
  Team team(2, [](TransportOptions& o) {
    o.faults.duplicate = 0.3;
    o.faults.reorder = 0.3;
    o.faults.reorder_delay_s = 0.05;
    o.faults.loss = 0.1;
    o.faults.delay_jitter_s = 0.01;
  });
  std::vector<uint64_t> seen;
  ASSERT_TRUE(team.robots[1]->Subscribe("latest", [&](const Message& m) { seen.push_back(m.index); }).ok());
  team.RunFor(1.0);
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(team.robots[0]->Publish("latest", RobotId(1), MakePayload(0, 1, k + 1, 64)).ok());
    team.Step();
  }
  team.RunFor(1.0);
  ASSERT_GT(seen.size(), 200u);
  for (size_t i = 1; i < seen.size(); ++i) ASSERT_LT(seen[i - 1], seen[i]);
  const StatsSnapshot s = team.robots[1]->Stats();
  EXPECT_GT(s.received.at({RobotId(0), "latest"}).stale, 0u);  // duplicates and late ones dropped
}

// On a capped link the high-priority topic is not delayed by bulk traffic when priorities
// differ, and is when they are equal (simulated time, deterministic).
double MeanPoseDelay(int keyframe_priority) {
  Team team(2, [](TransportOptions& o) { o.faults.bandwidth_bytes_per_s = 200e3; });
  TopicOptions kf;
  kf.priority = keyframe_priority;
  EXPECT_TRUE(team.robots[0]->RegisterTopic("keyframe", kf).ok());
  EXPECT_TRUE(team.robots[1]->RegisterTopic("keyframe", kf).ok());
  double sum = 0;
  int n = 0;
  EXPECT_TRUE(team.robots[1]->Subscribe("pose", [&](const Message& m) {
    sum += NsToSeconds(m.received_time_ns - m.sent_time_ns);
    ++n;
  }).ok());
  team.RunFor(1.0);
  for (int step = 0; step < 2000; ++step) {  // 10 s: 400 kB/s of keyframes offered on 200 kB/s
    if (step % 50 == 0) team.Publish(0, 1, "keyframe", 100000);
    if (step % 20 == 0) team.Publish(0, 1, "pose", 200);
    team.Step();
  }
  team.RunFor(30.0);  // drain
  EXPECT_EQ(n, 100);
  return sum / std::max(1, n);
}

TEST(MemoryTransport, PrioritiesKeepSmallMessagesFastOnACappedLink) {
  const double prioritized = MeanPoseDelay(1);
  const double equal = MeanPoseDelay(6);
  RecordProperty("prioritized_mean_delay_s", std::to_string(prioritized));
  RecordProperty("equal_mean_delay_s", std::to_string(equal));
  EXPECT_LT(prioritized, 0.5);
  EXPECT_GT(equal, 4 * prioritized);
}


// A capped link of unknown capacity with more unreliable traffic than it carries (plus bulk
// reliable traffic): without pacing the bottleneck queue grows without bound and delays the
// high-priority topic with it; adaptive pacing (link_rate.h) keeps the queue short and lets the
// priorities decide (simulated time, deterministic).
struct CappedRun {
  double mean_delay_s = 0, max_queue_delay_s = 0;
  int delivered = 0;
  uint64_t frame_bytes_sent = 0;
};
CappedRun RunCappedLink(bool adaptive) {
  Team team(2, [adaptive](TransportOptions& o) {
    o.faults.bandwidth_bytes_per_s = 14000;
    o.adaptive_pacing = adaptive;
  });
  CappedRun r;
  double sum = 0;
  EXPECT_TRUE(team.robots[0]->Subscribe("pose", [&](const Message& m) {
    sum += NsToSeconds(m.received_time_ns - m.sent_time_ns);
    ++r.delivered;
  }).ok());
  team.RunFor(1.0);
  for (int step = 0; step < 8000; ++step) {  // 40 s
    if (step % 25 == 0) team.Publish(1, 0, "keyframe", 6000);  // 48 kB/s reliable, priority 1
    if (step % 13 == 0) team.Publish(1, 0, "latest", 1200);    // 18 kB/s unreliable
    if (step % 40 == 0) team.Publish(1, 0, "pose", 200);       // priority 6
    team.Step();
    if (step >= 4000)  // the second half: after the start-up transient
      for (const LinkStats& l : team.robots[1]->Stats().links)
        r.max_queue_delay_s = std::max(r.max_queue_delay_s, l.link_queue_delay_s);
  }
  for (const LinkStats& l : team.robots[1]->Stats().links) r.frame_bytes_sent = l.frame_bytes_sent;
  r.mean_delay_s = sum / std::max(1, r.delivered);
  return r;
}

TEST(MemoryTransport, AdaptivePacingKeepsPrioritiesWorkingOnAnOverloadedLink) {
  const CappedRun off = RunCappedLink(false);
  const CappedRun on = RunCappedLink(true);
  RecordProperty("mean_delay_off_s", std::to_string(off.mean_delay_s));
  RecordProperty("mean_delay_on_s", std::to_string(on.mean_delay_s));
  EXPECT_GT(off.mean_delay_s, 5.0);  // the unbounded queue
  EXPECT_LT(on.mean_delay_s, 0.25 * off.mean_delay_s);
  EXPECT_GE(on.delivered, 195);
  // In the second half the queue stays short, and the link is still used (> 70% of the cap).
  EXPECT_LT(on.max_queue_delay_s, 1.0);
  EXPECT_GT(static_cast<double>(on.frame_bytes_sent) / 41.0, 0.7 * 14000);
}

}  // namespace
}  // namespace chorus::comms
