// The front-end on the keyframe-level simulator (tunnels: aliased corridors) over a lossy,
// disconnecting link: protocol invariants, inlier statistics, coarsening of the keyframe graphs.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>

#include "chorus/frontend/coarsening.h"
#include "chorus/sim/keyframes.h"
#include "test_world.h"

namespace chorus::frontend {
namespace {

TEST(FrontendSimMission, TunnelsOverALossyLink) {
  sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
  so.num_robots = 3;
  so.path_length_m = 60.0;
  so.seed = 3;
  Result<sim::Mission> mission = sim::Simulate(so);
  ASSERT_TRUE(mission.ok()) << mission.status().ToString();
  Result<sim::KeyframeMission> kfs =
      sim::SimulateKeyframes(*mission, sim::KeyframeSimOptions::FromPreset(sim::Preset::kTunnels));
  ASSERT_TRUE(kfs.ok()) << kfs.status().ToString();
  Result<vision::Vocabulary> voc = sim::TrainSimVocabulary(*kfs, {});
  ASSERT_TRUE(voc.ok()) << voc.status().ToString();
  sim::AddBow(*voc, &*kfs);
  auto vocabulary = std::make_shared<const vision::Vocabulary>(std::move(voc).value());

  FrontendOptions o;
  // Simulated keyframes are 0.2 m apart: keep 10 m of own recent keyframes out of intra-robot
  // candidates (they overlap the query as odometry neighbours, not as revisits).
  o.place.recent_keyframes_excluded = 50;
  std::vector<FrontendAgent> agents;
  std::map<GlobalPoseId, Pose3> truth;
  for (const sim::RobotKeyframes& r : kfs->robots) {
    agents.push_back(std::move(FrontendAgent::Create(r.robot, vocabulary, o)).value());
    for (const sim::SimKeyframe& k : r.keyframes) truth[k.keyframe.id] = k.T_world_body;
  }
  testing::LinkModel link;
  link.loss = 0.45;
  link.max_delay_s = 1.0;
  link.mean_up_s = 20;
  link.mean_down_s = 10;
  testing::Harness h(std::move(agents), link, 5);

  // Keyframes in time order, 0.1 s steps; then a drain with every link up.
  std::vector<size_t> next(kfs->robots.size(), 0);
  double t = 0;
  bool more = true;
  while (more) {
    more = false;
    for (size_t r = 0; r < kfs->robots.size(); ++r) {
      const auto& list = kfs->robots[r].keyframes;
      while (next[r] < list.size() && list[next[r]].keyframe.t_ns * 1e-9 <= t) {
        Status st = h.agent(r).AddKeyframe(list[next[r]].keyframe, list[next[r]].T_odom_body, t);
        ASSERT_TRUE(st.ok()) << st.ToString();
        ++next[r];
      }
      more = more || next[r] < list.size();
    }
    h.Step(t += 0.1);
  }
  h.SetDisconnections(false);
  for (double end = t + 120; t < end;) {
    h.Step(t += 0.1);
    bool idle = true;
    for (size_t r = 0; r < h.size(); ++r) {
      const FrontendStats s = h.agent(r).stats();
      idle = idle && s.Idle() && s.bow_missing == 0;
    }
    if (idle) break;
  }

  // Exactly once in both graphs; BoW gaps recovered.
  size_t inter = 0, inliers = 0, total = 0;
  double chi2_sum = 0;
  for (size_t r = 0; r < h.size(); ++r) {
    const FrontendStats s = h.agent(r).stats();
    std::printf("robot %zu: %s\n  %s\n", r, s.BriefReport().c_str(), s.TrafficReport().c_str());
    EXPECT_EQ(s.bow_missing, 0u);
    EXPECT_TRUE(s.Idle());
    std::set<LoopClosureId> ids;
    for (const LoopClosure& lc : h.received(r)) {
      EXPECT_TRUE(ids.insert(lc.id).second);
      if (lc.id.verifier.value() != r) continue;
      ++total;
      const Measurement& m = lc.measurement;
      const Pose3 T_true = truth.at(m.from).Inverse() * truth.at(m.to);
      const bool inlier = TranslationDistance(m.T_from_to, T_true) < 0.1 &&
                          RotationDistance(m.T_from_to, T_true) < 10.0 * M_PI / 180;
      inliers += inlier;
      if (inlier) {  // the information should describe the actual error (chi2, 6 dof)
        const Vector6d e = Between(m.T_from_to, T_true);
        chi2_sum += e.dot(m.information * e);
      }
      if (lc.intra_robot) continue;
      ++inter;
      const size_t other = m.to.robot.value();
      const auto& theirs = h.agent(other).loop_closures();
      EXPECT_EQ(theirs.count(lc.id), 1u) << "loop closure lost at robot " << other;
    }
  }
  std::printf("loop closures: %zu (%zu inter-robot), inliers (10 cm / 10 deg) %zu\n", total, inter,
              inliers);
  EXPECT_GT(total, 0u);
  ASSERT_GT(inliers, 0u);
  std::printf("mean chi2 of the inliers' errors under their information: %.2f (6 dof)\n",
              chi2_sum / inliers);
  EXPECT_LT(chi2_sum / inliers, 12.0);

  // Coarsening robot 0's keyframe graph (odometry poses and edges) at d = 2 m.
  PoseGraph g;
  const auto& list = kfs->robots[0].keyframes;
  for (size_t i = 0; i < list.size(); ++i) {
    g.poses[list[i].keyframe.id].T_world_body = list[i].T_odom_body;
    if (i == 0) continue;
    Measurement m;
    m.from = list[i - 1].keyframe.id;
    m.to = list[i].keyframe.id;
    m.T_from_to = list[i - 1].T_odom_body.Inverse() * list[i].T_odom_body;
    m.known_inlier = true;
    g.measurements.push_back(m);
  }
  for (const LoopClosure& lc : h.received(0)) g.measurements.push_back(lc.measurement);
  const std::map<GlobalPoseId, CoarseAnchor> external = h.agent(0).PeerAnchors();
  EXPECT_FALSE(external.empty());
  Result<CoarseGraph> c = CoarsenGraph(g, o.coarsening, external);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  std::printf("coarsening: %s\n", c->summary.BriefReport().c_str());
  EXPECT_GE(c->summary.reduction(), 0.85);
  EXPECT_EQ(c->summary.measurements_pending, 0u);
  // The agent's incremental anchors are the batch coarsening's.
  for (const auto& [id, a] : c->anchors) {
    const CoarseAnchor* inc = h.agent(0).coarsener().Find(id.pose);
    ASSERT_NE(inc, nullptr);
    EXPECT_EQ(*inc, a);
  }
}

}  // namespace
}  // namespace chorus::frontend
