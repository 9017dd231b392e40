#include "chorus/sim/simulator.h"

#include <gtest/gtest.h>

#include <set>

#include "chorus/eval/loop_closures.h"
#include "chorus/eval/rpe.h"

namespace chorus::sim {
namespace {

SimulatorOptions Small(Preset preset = Preset::kTunnels, uint64_t seed = 1) {
  SimulatorOptions o = SimulatorOptions::FromPreset(preset);
  o.num_robots = 4;
  o.path_length_m = 300.0;
  o.seed = seed;
  return o;
}

eval::TeamTrajectory Team(const Mission& m, bool odometry) {
  eval::TeamTrajectory t;
  t.has_timestamps = true;
  t.source = odometry ? "odometry" : "ground truth";
  for (const SimRobot& r : m.robots) {
    const Trajectory& tr = odometry ? r.odometry : r.ground_truth;
    for (size_t k = 0; k < tr.size(); ++k)
      t.robots[r.robot].push_back({PoseId(k), tr[k].t_ns, tr[k].T_world_body});
  }
  return t;
}

TEST(Simulator, DeterministicForASeed) {
  auto a = Simulate(Small());
  auto b = Simulate(Small());
  auto c = Simulate(Small(Preset::kTunnels, 2));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok()) << a.status().ToString();
  ASSERT_EQ(a->graph.poses.size(), b->graph.poses.size());
  ASSERT_EQ(a->graph.measurements.size(), b->graph.measurements.size());
  for (const auto& [id, node] : a->graph.poses) {
    const PoseNode& other = b->graph.poses.at(id);
    EXPECT_EQ(node.t_ns, other.t_ns);
    EXPECT_EQ(node.T_world_body.t, other.T_world_body.t);
    EXPECT_EQ(node.T_world_body.q.coeffs(), other.T_world_body.q.coeffs());
  }
  for (size_t k = 0; k < a->graph.measurements.size(); ++k) {
    EXPECT_EQ(a->graph.measurements[k].from, b->graph.measurements[k].from);
    EXPECT_EQ(a->graph.measurements[k].to, b->graph.measurements[k].to);
    EXPECT_EQ(a->graph.measurements[k].T_from_to.t, b->graph.measurements[k].T_from_to.t);
  }
  // Another seed gives another mission.
  EXPECT_NE(a->graph.measurements.size(), c->graph.measurements.size());
}

TEST(Simulator, GlobalFrameIsRobotZerosFirstPose) {
  auto m = Simulate(Small());
  ASSERT_TRUE(m.ok());
  const Pose3& first = m->ground_truth.pose({0, 0});
  EXPECT_LT(first.t.norm(), 1e-9);
  EXPECT_LT(first.q.angularDistance(Eigen::Quaterniond::Identity()), 1e-9);
  EXPECT_EQ(m->graph.fixed.count(GlobalPoseId(0, 0)), 1u);
  EXPECT_EQ(m->graph.key_format, KeyFormat::kSymbol);
  EXPECT_TRUE(m->graph.Validate().ok());
  // Own-frame initial guess: every robot's odometry starts at identity.
  for (const SimRobot& r : m->robots)
    EXPECT_LT(m->graph.pose({r.robot, PoseId(0)}).t.norm(), 1e-12);
}

TEST(Simulator, MotionIsRealistic) {
  auto m = Simulate(Small(Preset::kHybrid));
  ASSERT_TRUE(m.ok());
  for (const SimRobot& r : m->robots) {
    // ~1 m/s on average (turns and in-place rotations slow it down a little).
    const double mean_speed = r.path_length_m / r.end_time_s;
    EXPECT_GT(mean_speed, 0.5);
    EXPECT_LT(mean_speed, 1.5);
    EXPECT_NEAR(r.path_length_m, 300.0, 1e-6);
    EXPECT_EQ(r.stop_reason, RobotStopReason::kPathLength);
    // Continuous motion: never faster than the robot's speed, no jumps.
    for (double t = 0.0; t + 0.5 <= r.end_time_s; t += 0.5) {
      const double step = (m->PositionAt(r.robot, t + 0.5) - m->PositionAt(r.robot, t)).norm();
      EXPECT_LE(step, r.speed_mps * 0.5 + 1e-6) << "robot " << r.robot.value() << " t " << t;
    }
    // Keyframes every ~2 m (or after a 45 degree turn).
    for (size_t k = 1; k < r.ground_truth.size(); ++k) {
      const Pose3& a = r.ground_truth[k - 1].T_world_body;
      const Pose3& b = r.ground_truth[k].T_world_body;
      EXPECT_LE(TranslationDistance(a, b), 2.1);
      if (RotationDistance(a, b) < 40.0 * M_PI / 180.0) {
        EXPECT_GE((r.track.DistanceAt(r.ground_truth[k].t_ns * 1e-9) -
                   r.track.DistanceAt(r.ground_truth[k - 1].t_ns * 1e-9)),
                  1.95);
      }
    }
    // The positions API agrees with the ground-truth keyframes.
    const StampedPose& kf = r.ground_truth[r.ground_truth.size() / 2];
    EXPECT_LT((m->PositionAt(r.robot, kf.t_ns * 1e-9) - kf.T_world_body.t).norm(), 1e-6);
  }
  // Parked after stopping; sampled positions cover every robot at every tick.
  const SimRobot& r0 = m->robots[0];
  EXPECT_LT((m->PositionAt(r0.robot, r0.end_time_s + 100.0) - r0.ground_truth.back().T_world_body.t)
                .norm(),
            2.1);
  const auto samples = m->SamplePositions(1.0);
  EXPECT_EQ(samples.size(), (size_t(std::floor(m->Duration())) + 1) * m->robots.size());
}

TEST(Simulator, OdometryDriftsLikeAVio) {
  SimulatorOptions o = Small();
  o.num_robots = 6;
  o.path_length_m = 600.0;
  auto m = Simulate(o);
  ASSERT_TRUE(m.ok());
  eval::RpeOptions ro;
  ro.mode = eval::RpeMode::kDistance;
  ro.distance_m = 100.0;
  auto rpe = eval::ComputeRpe(Team(*m, true), Team(*m, false), ro);
  ASSERT_TRUE(rpe.ok()) << rpe.status().ToString();
  // ~1-2 % of the distance travelled, like a VIO.
  EXPECT_GT(rpe->translation_pct.mean, 0.5);
  EXPECT_LT(rpe->translation_pct.mean, 2.5);
  double sum = 0.0;
  for (const RobotSummary& r : m->summary.robots) {
    EXPECT_LT(r.odometry_drift_pct, 6.0);
    sum += r.odometry_drift_pct;
  }
  EXPECT_GT(sum / m->summary.robots.size(), 0.2);
  // Without noise the odometry is exact.
  o.odometry.translation_noise_fraction = 0.0;
  o.odometry.min_translation_sigma_m = 1e-12;
  o.odometry.yaw_noise_rad_per_sqrt_m = 0.0;
  o.odometry.yaw_noise_per_rad = 0.0;
  o.odometry.roll_pitch_noise_rad_per_sqrt_m = 0.0;
  o.odometry.min_rotation_sigma_rad = 1e-12;
  o.odometry.scale_bias_std = 0.0;
  o.odometry.yaw_bias_std_rad_per_m = 0.0;
  auto exact = Simulate(o);
  ASSERT_TRUE(exact.ok());
  for (const RobotSummary& r : exact->summary.robots) EXPECT_LT(r.odometry_final_error_m, 1e-6);
}

TEST(Simulator, InlierFractionAsRequestedAndMatchesThePaperRule) {
  for (double fraction : {0.2, 0.5, 1.0}) {
    SimulatorOptions o = Small();
    o.loop_closures.inlier_fraction = fraction;
    auto m = Simulate(o);
    ASSERT_TRUE(m.ok());
    const SimSummary& s = m->summary;
    ASSERT_GT(s.inliers, 50u);
    EXPECT_NEAR(s.inlier_fraction, fraction, 0.01) << fraction;
    EXPECT_EQ(s.loop_closures,
              s.inliers + s.random_outliers + s.aliasing_outliers + s.local_outliers);
    EXPECT_TRUE(s.message.empty()) << s.message;
    // The eval's 10 cm / 10 deg rule agrees with the simulator's ground truth, one by one.
    auto c = eval::ClassifyLoopClosures(m->graph, eval::FromPoseGraph(m->ground_truth));
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    ASSERT_EQ(c->verdicts.size(), m->loop_closures.size());
    for (size_t k = 0; k < c->verdicts.size(); ++k) {
      EXPECT_EQ(c->verdicts[k].measurement_index, m->loop_closures[k].measurement_index);
      EXPECT_EQ(c->verdicts[k].inlier, !m->loop_closures[k].IsOutlier());
    }
    if (fraction < 1.0) {
      EXPECT_GT(s.random_outliers, 0u);
      EXPECT_GT(s.aliasing_outliers, 0u);
      EXPECT_GT(s.local_outliers, 0u);  // the presets' dominant kind
    }
  }
}

TEST(Simulator, LoopClosuresAreTrueRevisits) {
  SimulatorOptions o = Small(Preset::kTunnels, 3);
  o.path_length_m = 700.0;  // long enough for every robot to come back to its own places
  auto m = Simulate(o);
  ASSERT_TRUE(m.ok());
  const LoopClosureOptions& lo = o.loop_closures;
  size_t inter = 0, intra = 0;
  std::set<std::pair<GlobalPoseId, GlobalPoseId>> pairs;
  for (const SimLoopClosure& l : m->loop_closures) {
    const Measurement& meas = m->graph.measurements[l.measurement_index];
    EXPECT_EQ(meas.from, l.measurement.from);
    EXPECT_FALSE(meas.known_inlier);
    EXPECT_TRUE(meas.IsLoopClosure());
    EXPECT_TRUE(pairs.insert({std::min(meas.from, meas.to), std::max(meas.from, meas.to)}).second)
        << "duplicate loop closure " << meas.from.ToString() << " " << meas.to.ToString();
    const Pose3& a = m->ground_truth.pose(meas.from);
    const Pose3& b = m->ground_truth.pose(meas.to);
    if (l.kind == LoopClosureKind::kLocalOutlier) {
      // A real revisit with a wrong relative pose: near in truth, off by at least 0.5 m.
      EXPECT_LT(TranslationDistance(a, b), lo.local_radius_m);
      const Pose3 error = (a.Inverse() * b).Inverse() * meas.T_from_to;
      EXPECT_GT(error.t.norm(), lo.local_error_min_m - 0.1);
      continue;
    }
    if (l.IsOutlier()) {
      EXPECT_GE(TranslationDistance(a, b), lo.outlier_min_distance_m);
      continue;
    }
    EXPECT_LT(TranslationDistance(a, b), lo.radius_m);
    EXPECT_LT(RotationDistance(a, b), lo.heading_window_deg * M_PI / 180.0);  // same direction
    if (meas.IsInterRobot()) {
      ++inter;
    } else {
      ++intra;
      const SimRobot& r = m->robots[meas.from.robot.value()];
      const double sa = r.track.DistanceAt(m->ground_truth.poses.at(meas.from).t_ns * 1e-9);
      const double sb = r.track.DistanceAt(m->ground_truth.poses.at(meas.to).t_ns * 1e-9);
      EXPECT_GE(std::abs(sa - sb), lo.min_path_separation_m - 1e-6);
    }
  }
  EXPECT_GT(inter, 0u);
  EXPECT_GT(intra, 0u);
  // Aliasing groups join consecutive keyframes to consecutive keyframes.
  std::map<int, std::vector<const SimLoopClosure*>> groups;
  for (const SimLoopClosure& l : m->loop_closures)
    if (l.kind == LoopClosureKind::kAliasingOutlier) groups[l.group].push_back(&l);
  ASSERT_FALSE(groups.empty());
  for (auto& [g, members] : groups) {
    std::sort(members.begin(), members.end(),
              [](auto* x, auto* y) { return x->measurement.from < y->measurement.from; });
    for (size_t k = 1; k < members.size(); ++k) {
      EXPECT_EQ(members[k]->measurement.from.pose.value(),
                members[k - 1]->measurement.from.pose.value() + 1);
      EXPECT_EQ(members[k]->measurement.to.pose.value(),
                members[k - 1]->measurement.to.pose.value() + 1);
    }
  }
  // Loop closures are listed in detection order, outliers mixed in.
  for (size_t k = 1; k < m->loop_closures.size(); ++k)
    EXPECT_LE(m->loop_closures[k - 1].detection_t_ns, m->loop_closures[k].detection_t_ns);
}

TEST(Simulator, StartsNearOrScattered) {
  auto spread = [](const Mission& m) {
    double max_d = 0.0, min_d = 1e9;
    for (size_t i = 0; i < m.robots.size(); ++i)
      for (size_t j = i + 1; j < m.robots.size(); ++j) {
        const double d = (m.PositionAt(RobotId(i), 0.0) - m.PositionAt(RobotId(j), 0.0)).norm();
        max_d = std::max(max_d, d);
        min_d = std::min(min_d, d);
      }
    return std::make_pair(min_d, max_d);
  };
  SimulatorOptions o = Small(Preset::kOutdoor);
  o.starts = StartPlacement::kNear;
  auto near = Simulate(o);
  o.starts = StartPlacement::kScattered;
  auto scattered = Simulate(o);
  ASSERT_TRUE(near.ok() && scattered.ok());
  EXPECT_LT(spread(*near).second, 2.5 * o.world.block_m);
  EXPECT_GT(spread(*scattered).first, o.scattered_min_separation_m * 0.99);
}

TEST(Simulator, DurationLimitedMission) {
  SimulatorOptions o = Small();
  o.path_length_m = 0.0;
  o.duration_s = 90.0;
  auto m = Simulate(o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  for (const SimRobot& r : m->robots) {
    EXPECT_EQ(r.stop_reason, RobotStopReason::kDuration);
    EXPECT_NEAR(r.end_time_s, 90.0, 1e-9);
    EXPECT_LE(r.ground_truth.back().t_ns, int64_t(90e9));
  }
  o.path_length_m = 50.0;  // whichever comes first
  auto both = Simulate(o);
  ASSERT_TRUE(both.ok());
  for (const SimRobot& r : both->robots) EXPECT_EQ(r.stop_reason, RobotStopReason::kPathLength);
}

TEST(Simulator, InvalidOptionsAreNamed) {
  std::string why;
  SimulatorOptions o;
  o.num_robots = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("num_robots"), std::string::npos);
  o = SimulatorOptions();
  o.loop_closures.inlier_fraction = 0.0;
  auto m = Simulate(o);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("inlier_fraction"), std::string::npos);
  o = SimulatorOptions();
  o.path_length_m = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = SimulatorOptions();
  o.world.jitter_m = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("world"), std::string::npos);
  o = SimulatorOptions();
  o.motion.speed_mps = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = SimulatorOptions();
  o.loop_closures.outlier_min_distance_m = o.loop_closures.radius_m;
  EXPECT_FALSE(o.IsValid(&why));
  Preset p;
  EXPECT_TRUE(FromString("outdoor", &p));
  EXPECT_EQ(p, Preset::kOutdoor);
  EXPECT_FALSE(FromString("moon", &p));
}

}  // namespace
}  // namespace chorus::sim
