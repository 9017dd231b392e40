#include "chorus/eval/ate.h"

#include <gtest/gtest.h>

#include <random>

#include "chorus/eval/rpe.h"
#include "chorus/geometry/random.h"

namespace chorus::eval {
namespace {

// A wiggly 3D path of n poses for robot `robot`, timestamps 1 s apart.
std::vector<TrajectorySample> Path(size_t n, double phase, std::mt19937_64& rng) {
  std::vector<TrajectorySample> out;
  for (size_t i = 0; i < n; ++i) {
    const double s = double(i);
    const Eigen::Vector3d p(2.0 * s, 10.0 * std::sin(0.1 * s + phase), 0.3 * std::cos(0.05 * s));
    out.push_back({PoseId(i), int64_t(i) * 1'000'000'000LL, Pose3(RandomRotation(rng), p)});
  }
  return out;
}

TeamTrajectory Transformed(const TeamTrajectory& in, const Pose3& T, double scale) {
  TeamTrajectory out = in;
  for (auto& [robot, samples] : out.robots)
    for (TrajectorySample& s : samples) {
      s.T_world_body.t = T.q * (scale * s.T_world_body.t) + T.t;
      s.T_world_body.q = T.q * s.T_world_body.q;
    }
  return out;
}

TeamTrajectory Team(std::mt19937_64& rng, int robots, size_t n) {
  TeamTrajectory t;
  t.has_timestamps = true;
  t.source = "synthetic";
  for (int r = 0; r < robots; ++r) t.robots[RobotId(r)] = Path(n, 0.7 * r, rng);
  return t;
}

TEST(ErrorStats, KnownValues) {
  const ErrorStats s = ComputeErrorStats({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_NEAR(s.std_dev, std::sqrt(1.25), 1e-12);
  EXPECT_DOUBLE_EQ(ComputeErrorStats({1.0, 5.0, 2.0}).median, 2.0);
  EXPECT_EQ(ComputeErrorStats({}).count, 0u);
}

TEST(Ate, RigidTransformIsZeroAfterSE3) {
  std::mt19937_64 rng(42);
  const TeamTrajectory gt = Team(rng, 3, 60);
  const Pose3 T(RandomRotation(rng), Eigen::Vector3d(40, -12, 3));
  const TeamTrajectory est = Transformed(gt, T, 1.0);
  AteOptions o;
  o.alignment = AlignmentType::kSE3;
  auto ate = ComputeAte(est, gt, o);
  ASSERT_TRUE(ate.ok()) << ate.status().ToString();
  EXPECT_EQ(ate->association, AssociationType::kTime);
  EXPECT_EQ(ate->num_pairs, 180u);
  EXPECT_LT(ate->team.rmse, 1e-9);
  EXPECT_LT(ate->team_rotation_deg.max, 1e-6);
  ASSERT_EQ(ate->robots.size(), 3u);
  for (const RobotAte& r : ate->robots) EXPECT_LT(r.self_aligned.rmse, 1e-9);
  // The alignment found is the inverse of T.
  EXPECT_LT((ate->team_alignment.T_ref_est * T).Log().norm(), 1e-9);
  // Without alignment the error is large.
  o.alignment = AlignmentType::kNone;
  auto raw = ComputeAte(est, gt, o);
  ASSERT_TRUE(raw.ok());
  EXPECT_GT(raw->team.rmse, 10.0);
}

TEST(Ate, Sim3RecoversScale) {
  std::mt19937_64 rng(7);
  const TeamTrajectory gt = Team(rng, 2, 50);
  const TeamTrajectory est =
      Transformed(gt, Pose3(RandomRotation(rng), Eigen::Vector3d(1, 2, 3)), 0.8);
  AteOptions o;
  o.alignment = AlignmentType::kSim3;
  auto sim3 = ComputeAte(est, gt, o);
  ASSERT_TRUE(sim3.ok());
  EXPECT_LT(sim3->team.rmse, 1e-9);
  EXPECT_NEAR(sim3->team_alignment.scale, 1.0 / 0.8, 1e-9);
  o.alignment = AlignmentType::kSE3;
  auto se3 = ComputeAte(est, gt, o);
  ASSERT_TRUE(se3.ok());
  EXPECT_GT(se3->team.rmse, 1.0);  // a wrong scale cannot be explained by a rigid motion
  // RPE with scale correction sees no error; without, it sees the 20 % scale error.
  RpeOptions ro;
  ro.correct_scale = true;
  auto rpe = ComputeRpe(est, gt, ro);
  ASSERT_TRUE(rpe.ok());
  EXPECT_LT(rpe->translation_m.max, 1e-9);
  ro.correct_scale = false;
  auto rpe_raw = ComputeRpe(est, gt, ro);
  ASSERT_TRUE(rpe_raw.ok());
  EXPECT_GT(rpe_raw->translation_m.mean, 0.3);
}

TEST(Ate, KnownOffsetWithoutAlignment) {
  std::mt19937_64 rng(1);
  const TeamTrajectory gt = Team(rng, 1, 30);
  const TeamTrajectory est =
      Transformed(gt, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.06, 0.0, 0.08)), 1.0);
  AteOptions o;
  o.alignment = AlignmentType::kNone;
  auto ate = ComputeAte(est, gt, o);
  ASSERT_TRUE(ate.ok());
  EXPECT_NEAR(ate->team.rmse, 0.1, 1e-12);
  EXPECT_NEAR(ate->team.max, 0.1, 1e-12);
}

TEST(Ate, TeamAlignmentIsSharedButPerRobotIsNot) {
  std::mt19937_64 rng(3);
  const TeamTrajectory gt = Team(rng, 2, 40);
  TeamTrajectory est = gt;
  // Robot 1 is rigidly displaced 5 m: its own shape is perfect, but the team frame is wrong.
  TeamTrajectory one;
  one.robots[RobotId(1)] = gt.robots.at(RobotId(1));
  est.robots[RobotId(1)] =
      Transformed(one, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(5, 0, 0)), 1.0)
          .robots[RobotId(1)];
  AteOptions o;
  o.keep_errors = true;
  auto ate = ComputeAte(est, gt, o);
  ASSERT_TRUE(ate.ok());
  EXPECT_GT(ate->team.rmse, 1.0);
  ASSERT_EQ(ate->robots.size(), 2u);
  EXPECT_LT(ate->robots[1].self_aligned.rmse, 1e-9);
  EXPECT_GT(ate->robots[1].team_aligned.rmse, 1.0);
  EXPECT_EQ(ate->robots[1].errors_m.size(), 40u);
}

TEST(Ate, OverTimeSeries) {
  std::mt19937_64 rng(5);
  const TeamTrajectory gt = Team(rng, 2, 40);
  std::vector<EstimateSnapshot> snaps;
  for (int k = 1; k <= 3; ++k) {
    TeamTrajectory est = gt;
    for (auto& [robot, samples] : est.robots) {
      samples.resize(10 * k);  // the estimate grows over time
      for (size_t i = 0; i < samples.size(); ++i)
        samples[i].T_world_body.t.z() += (i % 2 ? 1.0 : -1.0) * 0.1 * k;  // and gets worse
    }
    snaps.push_back({int64_t(k) * 10'000'000'000LL, est});
  }
  AteOptions o;
  o.alignment = AlignmentType::kNone;
  auto series = AteOverTime(snaps, gt, o);
  ASSERT_TRUE(series.ok()) << series.status().ToString();
  ASSERT_EQ(series->size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ((*series)[k].num_pairs, size_t(20 * (k + 1)));
    EXPECT_NEAR((*series)[k].team.rmse, 0.1 * (k + 1), 1e-12);
  }
  std::swap(snaps[0], snaps[2]);
  EXPECT_FALSE(AteOverTime(snaps, gt, o).ok());  // times must not go backwards
}

TEST(Rpe, DetectsOneRotationGlitch) {
  std::mt19937_64 rng(11);
  const TeamTrajectory gt = Team(rng, 1, 30);
  TeamTrajectory est = gt;
  // From pose 15 on, the estimate is rotated by 5 degrees about z around pose 15.
  auto& s = est.robots[RobotId(0)];
  const Pose3 pivot = s[15].T_world_body;
  const Pose3 glitch =
      pivot *
      Pose3(Eigen::Quaterniond(Eigen::AngleAxisd(5.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ())),
            Eigen::Vector3d::Zero()) *
      pivot.Inverse();
  for (size_t i = 15; i < s.size(); ++i) s[i].T_world_body = glitch * s[i].T_world_body;
  RpeOptions o;
  o.index_delta = 1;
  auto rpe = ComputeRpe(est, gt, o);
  ASSERT_TRUE(rpe.ok());
  EXPECT_EQ(rpe->rotation_deg.count, 29u);
  EXPECT_NEAR(rpe->rotation_deg.max, 5.0, 1e-6);
  EXPECT_NEAR(rpe->rotation_deg.median, 0.0, 1e-6);  // only the pair (14, 15) is affected
  o.mode = RpeMode::kDistance;
  o.distance_m = 6.0;
  auto by_dist = ComputeRpe(est, gt, o);
  ASSERT_TRUE(by_dist.ok());
  EXPECT_GT(by_dist->rotation_deg.count, 0u);
  EXPECT_NEAR(by_dist->rotation_deg.max, 5.0, 1e-6);
  o.distance_m = -1.0;
  EXPECT_FALSE(ComputeRpe(est, gt, o).ok());
}

}  // namespace
}  // namespace chorus::eval
