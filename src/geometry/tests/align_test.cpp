#include <gtest/gtest.h>

#include "chorus/geometry/align.h"
#include "chorus/geometry/random.h"

namespace chorus {
namespace {

TEST(Umeyama, RecoversSE3AndSim3) {
  std::mt19937_64 rng(42);
  const Pose3 T = RandomPose(rng, 20.0);
  std::vector<Eigen::Vector3d> est, ref_se3, ref_sim3;
  std::normal_distribution<double> n(0.0, 5.0);
  for (int i = 0; i < 100; ++i) {
    Eigen::Vector3d p(n(rng), n(rng), n(rng));
    est.push_back(p);
    ref_se3.push_back(T * p);
    ref_sim3.push_back(T.q * (2.5 * p) + T.t);
  }
  const Alignment a = Umeyama(est, ref_se3, AlignmentType::kSE3);
  EXPECT_NEAR(a.scale, 1.0, 1e-12);
  EXPECT_LT(TranslationDistance(a.T_ref_est, T), 1e-8);
  EXPECT_LT(RotationDistance(a.T_ref_est, T), 1e-9);
  const Alignment s = Umeyama(est, ref_sim3, AlignmentType::kSim3);
  EXPECT_NEAR(s.scale, 2.5, 1e-9);
  EXPECT_TRUE(s.Apply(est[3]).isApprox(ref_sim3[3], 1e-9));
}

TEST(Umeyama, NoneAndDegenerate) {
  std::vector<Eigen::Vector3d> est{{0, 0, 0}}, ref{{1, 2, 3}};
  EXPECT_TRUE(Umeyama(est, ref, AlignmentType::kNone).T_ref_est.t.isZero());
  EXPECT_TRUE(Umeyama(est, ref, AlignmentType::kSE3).T_ref_est.t.isApprox(Eigen::Vector3d(1, 2, 3)));
  AlignmentType t;
  EXPECT_TRUE(FromString("sim3", &t));
  EXPECT_EQ(t, AlignmentType::kSim3);
  EXPECT_FALSE(FromString("affine", &t));
}

}  // namespace
}  // namespace chorus
