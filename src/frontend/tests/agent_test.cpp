#include "chorus/frontend/agent.h"

#include <gtest/gtest.h>

#include <iostream>
#include <map>

#include "test_world.h"

namespace chorus::frontend {
namespace {

using testing::Harness;
using testing::LinkModel;
using testing::SimKf;
using testing::TestWorld;

struct Mission {
  std::shared_ptr<const vision::Vocabulary> vocabulary;
  std::vector<std::vector<SimKf>> robots;
  std::map<GlobalPoseId, Pose3> truth;
};

// Robots visit places; shared places give inter-robot loop closures, revisits intra-robot ones.
Mission MakeMission(const std::vector<std::vector<int>>& routes, int per_place, uint64_t seed,
                    const std::vector<Pose3>& entries = {}) {
  int places = 0;
  for (const auto& r : routes)
    for (int p : r) places = std::max(places, p + 1);
  TestWorld world(places, 150, seed);
  Mission m;
  m.vocabulary = std::make_shared<const vision::Vocabulary>(world.TrainVocabulary());
  for (size_t r = 0; r < routes.size(); ++r) {
    m.robots.push_back(world.Route(RobotId(static_cast<uint32_t>(r)), routes[r], per_place,
                                   r < entries.size() ? entries[r] : Pose3::Identity()));
    for (const SimKf& k : m.robots.back()) m.truth[k.keyframe.id] = k.T_world_body;
  }
  return m;
}

std::vector<FrontendAgent> MakeAgents(const Mission& m, const FrontendOptions& o) {
  std::vector<FrontendAgent> agents;
  for (size_t r = 0; r < m.robots.size(); ++r) {
    Result<FrontendAgent> a =
        FrontendAgent::Create(RobotId(static_cast<uint32_t>(r)), m.vocabulary, o);
    EXPECT_TRUE(a.ok()) << a.status().ToString();
    agents.push_back(std::move(a).value());
  }
  return agents;
}

// Feeds one keyframe per robot every 0.5 s, then lets the team drain with every link up until
// every agent has been idle (and no BoW vector missing) for 15 s, or drain_s passed.
void RunMission(Harness& h, const Mission& m, double drain_s) {
  size_t longest = 0;
  for (const auto& r : m.robots) longest = std::max(longest, r.size());
  double t = 0;
  for (size_t k = 0; k < longest; ++k) {
    for (size_t r = 0; r < m.robots.size(); ++r) {
      if (k < m.robots[r].size()) h.AddKeyframe(r, m.robots[r][k], t);
    }
    for (int s = 0; s < 5; ++s) h.Step(t += 0.1);
  }
  h.SetDisconnections(false);
  double idle_since = t;
  for (double end = t + drain_s; t < end && t - idle_since < 15;) {
    h.Step(t += 0.1);
    bool idle = true;
    for (size_t r = 0; r < h.size(); ++r) {
      const FrontendStats s = h.agent(r).stats();
      idle = idle && s.Idle() && s.bow_missing == 0;
    }
    if (!idle) idle_since = t;
  }
}

// Every loop closure exactly once in each of its robots' graphs, accurate against the truth.
void CheckLoopClosures(Harness& h, const Mission& m, size_t* inter, size_t* intra) {
  *inter = *intra = 0;
  std::vector<std::map<LoopClosureId, LoopClosure>> got(h.size());
  for (size_t r = 0; r < h.size(); ++r) {
    for (const LoopClosure& lc : h.received(r)) {
      EXPECT_TRUE(got[r].emplace(lc.id, lc).second) << "robot " << r << " got a loop closure twice";
    }
    EXPECT_EQ(got[r].size(), h.agent(r).loop_closures().size());
    // One loop closure per keyframe pair (a restarted verifier does not verify a pair again).
    std::set<std::pair<GlobalPoseId, GlobalPoseId>> pairs;
    for (const auto& [id, lc] : got[r]) {
      EXPECT_TRUE(pairs.insert({lc.measurement.from, lc.measurement.to}).second)
          << "robot " << r << ": pair " << lc.measurement.from.ToString() << "-"
          << lc.measurement.to.ToString() << " twice";
    }
  }
  for (size_t r = 0; r < h.size(); ++r) {
    for (const auto& [id, lc] : got[r]) {
      const Measurement& meas = lc.measurement;
      const Pose3 T_true = m.truth.at(meas.from).Inverse() * m.truth.at(meas.to);
      EXPECT_LT(TranslationDistance(meas.T_from_to, T_true), 0.1) << meas.from.ToString();
      EXPECT_LT(RotationDistance(meas.T_from_to, T_true), 0.035) << meas.from.ToString();
      if (lc.intra_robot) {
        ++*intra;
        continue;
      }
      const size_t other =
          meas.from.robot.value() == r ? meas.to.robot.value() : meas.from.robot.value();
      auto it = got[other].find(id);
      ASSERT_NE(it, got[other].end()) << "loop closure missing at robot " << other;
      EXPECT_EQ(it->second.measurement.from, meas.from);
      EXPECT_EQ(it->second.measurement.to, meas.to);
      EXPECT_EQ(it->second.to_anchor, lc.to_anchor);
      EXPECT_EQ(it->second.from_anchor, lc.from_anchor);
      if (id.verifier.value() == r) ++*inter;
    }
  }
}

const std::vector<std::vector<int>> kRoutes = {
    {0, 1, 2, 3},     // robot 0
    {4, 1, 5, 3},     // robot 1: places 1 and 3 shared with robot 0
    {6, 5, 7, 6, 2},  // robot 2: 5 with robot 1, 2 with robot 0, revisits 6
};

TEST(FrontendAgent, FindsInterAndIntraRobotLoopClosuresOnAPerfectLink) {
  const Mission m = MakeMission(kRoutes, 6, 42);
  FrontendOptions o;
  Harness h(MakeAgents(m, o), LinkModel{}, 1);
  RunMission(h, m, 20);
  size_t inter = 0, intra = 0;
  CheckLoopClosures(h, m, &inter, &intra);
  EXPECT_GE(inter, 4u);  // places 1, 3 (0-1), 5 (1-2), 2 (0-2)
  EXPECT_GE(intra, 1u);  // robot 2 at place 6
  for (size_t r = 0; r < h.size(); ++r) {
    const FrontendStats s = h.agent(r).stats();
    std::cout << "robot " << r << ": " << s.BriefReport() << " rejected " << s.rejected
              << " abandoned " << s.candidates_abandoned << " repeated " << s.candidates_repeated
              << "\n";
    EXPECT_EQ(s.bow_missing, 0u) << s.BriefReport();
    EXPECT_EQ(s.unacked_loop_closures, 0u);
    EXPECT_EQ(s.messages_dropped, 0u) << s.last_drop_reason;
    EXPECT_GT(s.BytesSent(), 0u);
  }
  // Pairs are run by the smaller id: robot 2 verifies no inter-robot loop closure.
  EXPECT_EQ(h.agent(2).stats().loop_closures_sent, 0u);
  EXPECT_EQ(h.agent(2).stats().bow_received, 0u);
  EXPECT_GT(h.agent(0).stats().keyframe_requests_sent, 0u);
  EXPECT_EQ(h.handle_errors, 0u);
}

TEST(FrontendAgent, LossDisconnectionsAndReorderingLoseNoLoopClosureAndRecoverBow) {
  const Mission m = MakeMission(kRoutes, 6, 42);
  FrontendOptions o;
  LinkModel link;
  link.loss = 0.45;
  link.max_delay_s = 1.0;
  link.duplicate = 0.1;
  link.mean_up_s = 8;
  link.mean_down_s = 6;
  Harness h(MakeAgents(m, o), link, 7);
  RunMission(h, m, 200);
  EXPECT_GT(h.lost, 0u);
  size_t inter = 0, intra = 0;
  CheckLoopClosures(h, m, &inter, &intra);
  EXPECT_GE(inter, 3u);
  uint64_t recovered = 0;
  for (size_t r = 0; r < h.size(); ++r) {
    const FrontendStats s = h.agent(r).stats();
    EXPECT_EQ(s.bow_missing, 0u) << "robot " << r << ": " << s.BriefReport();
    EXPECT_EQ(s.unacked_loop_closures, 0u);
    recovered += s.bow_recovered;
  }
  EXPECT_GT(recovered, 0u);  // 45% of the live batches were lost and came back by resend
  EXPECT_GT(h.agent(0).stats().resend_requests_sent, 0u);
}

TEST(FrontendAgent, ExactlyOnceEvenWhenControlMessagesAreLostAndDuplicated) {
  const Mission m = MakeMission(kRoutes, 6, 43);
  FrontendOptions o;
  o.max_keyframe_attempts = 10;
  LinkModel link;
  link.loss = 0.45;
  link.duplicate = 0.3;
  link.max_delay_s = 2.0;
  link.lose_reliable = true;  // no transport guarantee at all
  link.mean_up_s = 10;
  link.mean_down_s = 5;
  Harness h(MakeAgents(m, o), link, 9);
  RunMission(h, m, 300);
  size_t inter = 0, intra = 0;
  CheckLoopClosures(h, m, &inter, &intra);
  EXPECT_GE(inter, 2u);
  uint64_t duplicates = 0, transmissions = 0, sent = 0;
  for (size_t r = 0; r < h.size(); ++r) {
    const FrontendStats s = h.agent(r).stats();
    EXPECT_EQ(s.unacked_loop_closures, 0u) << s.BriefReport();
    EXPECT_EQ(s.bow_missing, 0u) << s.BriefReport();
    duplicates += s.loop_closure_duplicates;
    transmissions += s.loop_closure_transmissions;
    sent += s.loop_closures_sent;
  }
  // Lost acks and duplicated messages made copies arrive; each was ignored.
  EXPECT_GT(transmissions, sent);
  EXPECT_GT(duplicates, 0u);
}

TEST(FrontendAgent, RestartFromStoredLoopClosuresNeitherLosesNorDuplicates) {
  const Mission m = MakeMission(kRoutes, 6, 44);
  FrontendOptions o;
  LinkModel link;
  link.loss = 0.45;
  link.duplicate = 0.2;
  link.max_delay_s = 1.5;
  link.lose_reliable = true;
  Harness h(MakeAgents(m, o), link, 13);
  std::vector<size_t> added(m.robots.size(), 0);
  // Kills robot r and restarts it from what it stored: the loop closures it took (persisted
  // before the envelopes of the same step were sent), the acks it had seen, its keyframes.
  auto restart = [&](size_t r, double t) {
    const std::set<LoopClosureId> acked = h.agent(r).AckedLoopClosures();
    Result<FrontendAgent> fresh =
        FrontendAgent::Create(RobotId(static_cast<uint32_t>(r)), m.vocabulary, o);
    ASSERT_TRUE(fresh.ok());
    for (const LoopClosure& lc : h.received(r)) {
      ASSERT_TRUE(fresh->RestoreLoopClosure(lc, acked.count(lc.id) > 0).ok());
    }
    for (size_t j = 0; j < added[r]; ++j) {
      ASSERT_TRUE(fresh->AddKeyframe(m.robots[r][j].keyframe, m.robots[r][j].T_world_body, t).ok());
    }
    if (!h.received(r).empty()) {  // restoring one twice is an error
      EXPECT_FALSE(fresh->RestoreLoopClosure(h.received(r)[0], true).ok());
    }
    EXPECT_FALSE(fresh->RestoreLoopClosure(LoopClosure{}, true).ok());  // a self-loop
    h.Restart(r, std::move(fresh).value());
  };
  bool verifier_restarted = false, receiver_restarted = false;
  size_t unacked_at_restart = 0;
  double t = 0;
  for (int step = 0; step < 3000; ++step) {
    if (step % 5 == 0) {
      for (size_t r = 0; r < m.robots.size(); ++r) {
        if (added[r] < m.robots[r].size()) h.AddKeyframe(r, m.robots[r][added[r]++], t);
      }
    }
    h.Step(t += 0.1);
    // The verifier dies with a loop closure not yet acknowledged; the receiver after it got one.
    if (!verifier_restarted && h.agent(0).stats().unacked_loop_closures > 0) {
      unacked_at_restart = h.agent(0).stats().unacked_loop_closures;
      restart(0, t);
      verifier_restarted = true;
    } else if (verifier_restarted && !receiver_restarted && h.received(1).size() >= 2) {
      restart(1, t);
      receiver_restarted = true;
    }
    if (step > 600) h.SetDisconnections(false);
  }
  EXPECT_TRUE(verifier_restarted);
  EXPECT_TRUE(receiver_restarted);
  EXPECT_GT(unacked_at_restart, 0u);
  size_t inter = 0, intra = 0;
  CheckLoopClosures(h, m, &inter, &intra);
  EXPECT_GE(inter, 3u);
  for (size_t r = 0; r < h.size(); ++r) EXPECT_TRUE(h.agent(r).stats().Idle());
}

TEST(FrontendAgent, HostileAndUnexpectedMessagesAreRejectedWithAReason) {
  const Mission m = MakeMission({{0, 1}, {1, 2}}, 5, 5);
  std::vector<FrontendAgent> agents = MakeAgents(m, {});
  FrontendAgent& a = agents[0];
  for (const SimKf& k : m.robots[0]) ASSERT_TRUE(a.AddKeyframe(k.keyframe, k.T_world_body, 0).ok());
  auto expect_drop = [&](const Envelope& e, const std::string& what) {
    const uint64_t before = a.stats().messages_dropped;
    Status st = a.Handle(e, 1.0);
    ASSERT_FALSE(st.ok()) << what;
    EXPECT_NE(st.message().find(what), std::string::npos) << st.message();
    EXPECT_EQ(a.stats().messages_dropped, before + 1);
    EXPECT_EQ(a.stats().last_drop_reason, st.message());
  };
  const RobotId me(0), peer(1);
  // BoW vectors claimed for another robot; word ids beyond the vocabulary.
  BowVectorsMsg bow;
  bow.owner = RobotId(2);
  expect_drop({peer, me, bow}, "vectors of another robot");
  bow.owner = peer;
  bow.num_published = 1;
  bow.vectors.push_back({0, PoseId(0), {}});
  bow.vectors[0].bow.entries = {{static_cast<vision::WordId>(m.vocabulary->num_words()), 1.f}};
  expect_drop({peer, me, bow}, "BoW");
  // A loop closure for a keyframe we never had; one forged by a third robot.
  LoopClosureMsg lc;
  lc.id = {peer, 0};
  lc.from = GlobalPoseId(1, 3);
  lc.to = GlobalPoseId(0, 999);
  lc.from_anchor.node = GlobalPoseId(1, 0);
  lc.to_anchor.node = GlobalPoseId(0, 0);
  expect_drop({peer, me, lc}, "unknown here");
  expect_drop({RobotId(2), me, lc}, "verifier is not the sender");
  // Keyframe request for another robot's keyframe; an envelope addressed elsewhere.
  expect_drop({peer, me, KeyframeRequestMsg{peer, 1, GlobalPoseId(2, 0)}},
              "not a keyframe of ours");
  expect_drop({peer, RobotId(5), LoopClosureAckMsg{peer, {me, 0}}}, "addressed to another robot");
  // Bytes: truncated and garbage.
  std::vector<uint8_t> bytes = Encode(Message(LoopClosureAckMsg{peer, {me, 0}}));
  bytes.pop_back();
  Status st = a.HandleBytes(peer, bytes, 1.0);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("robot 1"), std::string::npos) << st.message();
  // The agent still works: a valid request is answered with the keyframe.
  ASSERT_TRUE(a.Handle({peer, me, KeyframeRequestMsg{peer, 2, GlobalPoseId(0, 3)}}, 1.0).ok());
  std::vector<Envelope> out = a.TakeOutbox();
  ASSERT_FALSE(out.empty());
  const auto* kr = std::get_if<KeyframeResponseMsg>(&out.back().message);
  ASSERT_NE(kr, nullptr);
  EXPECT_TRUE(kr->available);
  Result<vision::Keyframe> kf = vision::DecodeKeyframe(kr->keyframe_bytes, "test");
  ASSERT_TRUE(kf.ok());
  EXPECT_EQ(kf->id, GlobalPoseId(0, 3));
  // Bad input to AddKeyframe: another robot's keyframe, a repeated id.
  EXPECT_FALSE(a.AddKeyframe(m.robots[1][0].keyframe, Pose3::Identity(), 2).ok());
  EXPECT_FALSE(a.AddKeyframe(m.robots[0][0].keyframe, Pose3::Identity(), 2).ok());
}

TEST(FrontendAgent, LoopClosureInformationDescribesTheActualErrorUnderLargeRotations) {
  // Robot 1 sees the places from 4 m to the side, turned by 0.45 rad: the depth directions of
  // the two cameras differ, so the verification covariance must be carried into the
  // measurement's frame correctly.
  const Mission m = MakeMission({{0, 1, 2}, {3, 1, 2}}, 6, 31,
                                {Pose3::Identity(), Pose3::FromXYYaw(0, -4, 0.45)});
  Harness h(MakeAgents(m, {}), LinkModel{}, 2);
  RunMission(h, m, 30);
  double chi2 = 0;
  size_t n = 0;
  for (const LoopClosure& lc : h.received(0)) {
    if (lc.intra_robot) continue;
    const Measurement& meas = lc.measurement;
    const Vector6d e =
        Between(meas.T_from_to, m.truth.at(meas.from).Inverse() * m.truth.at(meas.to));
    EXPECT_GT(RotationDistance(Pose3(), meas.T_from_to), 0.3);
    chi2 += e.dot(meas.information * e);
    ++n;
  }
  ASSERT_GE(n, 4u);
  // Expected about 6 (6 dof) or less (vision inflates the covariance by chi2/dof when > 1).
  EXPECT_LT(chi2 / n, 12.0) << n << " loop closures";
}

TEST(FrontendAgent, BowVectorsInReverseOrderGiveTheSameCandidates) {
  const Mission m = MakeMission({{0, 1, 2}, {3, 1, 2}}, 6, 21);
  FrontendOptions o;
  o.bow_every_n = 1;
  o.max_bow_per_message = 1;
  o.bow_flush_period_s = 0;
  o.intra_robot = false;
  std::vector<FrontendAgent> agents = MakeAgents(m, o);
  agents[1].SetReachable({RobotId(0)}, 0);
  agents[1].TakeOutbox();
  for (const SimKf& k : m.robots[1]) {
    ASSERT_TRUE(agents[1].AddKeyframe(k.keyframe, k.T_world_body, 0).ok());
  }
  std::vector<Envelope> bow = agents[1].TakeOutbox();
  ASSERT_EQ(bow.size(), m.robots[1].size());  // one vector per message
  auto candidates = [&](bool reverse) {
    FrontendAgent a = std::move(FrontendAgent::Create(RobotId(0), m.vocabulary, o)).value();
    for (const SimKf& k : m.robots[0])
      EXPECT_TRUE(a.AddKeyframe(k.keyframe, k.T_world_body, 0).ok());
    std::vector<Envelope> order = bow;
    if (reverse) std::reverse(order.begin(), order.end());
    for (const Envelope& e : order) EXPECT_TRUE(a.Handle(e, 1).ok());
    return a.stats().candidates_queued;
  };
  const uint64_t forward = candidates(false), backward = candidates(true);
  EXPECT_GT(forward, 0u);
  EXPECT_EQ(backward, forward);
}

TEST(FrontendAgent, OptionsAreValidatedAndQueuesBounded) {
  FrontendOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  EXPECT_EQ(o.bow_every_n, 3u);
  EXPECT_DOUBLE_EQ(o.place.alpha, 0.5);
  EXPECT_DOUBLE_EQ(o.coarsening.distance_m, 2.0);
  o.bow_every_n = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("bow_every_n"), std::string::npos);
  EXPECT_FALSE(FrontendAgent::Create(RobotId(0), 100, o).ok());
  o = {};
  o.verification.mode = vision::VerificationMode::kMonoOnly;
  EXPECT_FALSE(o.IsValid(&why));

  // A tiny candidate queue with the peer unreachable: candidates pile up and the least
  // promising are dropped, counted.
  const Mission m = MakeMission({{0, 1, 2, 3}, {0, 1, 2, 3}}, 6, 8);
  o = {};
  o.max_candidate_queue = 2;
  o.intra_robot = false;
  o.bow_every_n = 1;
  std::vector<FrontendAgent> agents = MakeAgents(m, o);
  for (const SimKf& k : m.robots[1])
    ASSERT_TRUE(agents[1].AddKeyframe(k.keyframe, k.T_world_body, 0).ok());
  agents[1].SetReachable({RobotId(0)}, 0);
  agents[1].Tick(0);
  agents[1].Tick(2);
  for (const Envelope& e : agents[1].TakeOutbox()) ASSERT_TRUE(agents[0].Handle(e, 2).ok());
  agents[0].SetReachable({}, 2);
  for (const SimKf& k : m.robots[0])
    ASSERT_TRUE(agents[0].AddKeyframe(k.keyframe, k.T_world_body, 2).ok());
  agents[0].Tick(3);
  const FrontendStats s = agents[0].stats();
  EXPECT_EQ(s.candidate_queue, 2u);
  EXPECT_GT(s.candidates_dropped, 0u) << s.BriefReport();
  EXPECT_EQ(s.keyframe_requests_sent, 0u);  // the peer is unreachable
}

}  // namespace
}  // namespace chorus::frontend
