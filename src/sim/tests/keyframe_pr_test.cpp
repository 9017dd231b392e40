// Place recognition with the real vision code (BoW database, normalized score, RANSAC
// verification) on simulated keyframes, scored against ground truth.
#include "chorus/sim/keyframe_pr.h"

#include <gtest/gtest.h>

#include "chorus/sim/keyframes.h"
#include "keyframe_test_util.h"

namespace chorus::sim {
namespace {

using testing::CorridorOptions;
using testing::Corridors;
using testing::MissionOn;

KeyframeMission WithBow(const Mission& mission, const KeyframeSimOptions& options) {
  auto k = SimulateKeyframes(mission, options);
  EXPECT_TRUE(k.ok()) << k.status().ToString();
  SimVocabularyOptions vo;
  vo.image_stride = 15;
  auto voc = TrainSimVocabulary(*k, vo);
  EXPECT_TRUE(voc.ok()) << voc.status().ToString();
  AddBow(*voc, &*k);
  return std::move(k).value();
}

SimPlaceRecognitionReport Check(const KeyframeMission& k, uint32_t a, uint32_t b) {
  auto rep = CheckPlaceRecognition(k, RobotId(a), RobotId(b), SimPlaceRecognitionOptions{});
  EXPECT_TRUE(rep.ok()) << rep.status().ToString();
  return rep.ok() ? *rep : SimPlaceRecognitionReport{};
}

TEST(KeyframePrTest, OppositeDirectionRevisitsDoNotMatch) {
  // One corridor without aliasing: robot 1 drives it like robot 0 (slower, so keyframes fall
  // elsewhere), robot 2 in the opposite direction.
  const Mission m = MissionOn(Corridors(1, 60.0), {{0, 1}, {0, 1}, {1, 0}}, {1.0, 0.93, 1.0}, 11);
  const KeyframeMission k = WithBow(m, CorridorOptions(0.0));
  const SimPlaceRecognitionReport same = Check(k, 0, 1);
  EXPECT_GT(same.queries_with_revisit, 50u);
  EXPECT_GT(same.bow_matches_true_place, same.queries_with_revisit / 2);
  EXPECT_GT(same.inliers, same.queries_with_revisit / 2);
  EXPECT_GT(same.inlier_fraction, 0.9);
  const SimPlaceRecognitionReport opposite = Check(k, 0, 2);
  EXPECT_GT(opposite.queries_with_opposite_revisit, 50u);
  EXPECT_EQ(opposite.queries_with_revisit, 0u);
  EXPECT_EQ(opposite.bow_matches_opposite, 0u);
  EXPECT_EQ(opposite.verified, 0u);
}

TEST(KeyframePrTest, AliasedCorridorsGiveVerifiedOutliers) {
  // Two corridors 100 m apart built from the same prototype tiles; the robots never meet.
  const Mission m = MissionOn(Corridors(2, 60.0), {{0, 1}, {2, 3}}, {1.0, 1.0}, 4);
  const SimPlaceRecognitionReport aliased = Check(WithBow(m, CorridorOptions(1.0)), 0, 1);
  EXPECT_EQ(aliased.queries_with_revisit, 0u);
  EXPECT_GT(aliased.bow_matches, 10u);
  // Most BoW matches between the two places pass verification, all with a wrong pose.
  EXPECT_GT(aliased.verified, aliased.bow_matches / 2);
  EXPECT_EQ(aliased.inliers, 0u);
  EXPECT_EQ(aliased.verified_aliased_outliers, aliased.outliers);
  // Without aliasing the same corridors do not match.
  const SimPlaceRecognitionReport unique = Check(WithBow(m, CorridorOptions(0.0)), 0, 1);
  EXPECT_EQ(unique.verified, 0u);
}

// Share of the BoW matches at wrong places that pass verification.
double WrongPlacesVerified(const SimPlaceRecognitionReport& r) {
  const size_t wrong = r.bow_matches - r.bow_matches_true_place;
  return wrong ? double(r.verified - r.verified_true_place) / double(wrong) : 0.0;
}

SimPlaceRecognitionReport CheckMission(Preset preset, int robots, double path_m, uint64_t seed,
                                       uint32_t a, uint32_t b,
                                       StartPlacement starts = StartPlacement::kNear) {
  SimulatorOptions o = SimulatorOptions::FromPreset(preset);
  o.num_robots = robots;
  o.path_length_m = path_m;
  o.starts = starts;
  o.seed = seed;
  auto m = Simulate(o);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return Check(WithBow(*m, KeyframeSimOptions::FromPreset(preset)), a, b);
}

TEST(KeyframePrTest, SmallTunnelsMissions) {
  // Robots that revisit each other's corridors: true loop closures, and aliasing produces
  // verified outliers beside them; most BoW matches at wrong places pass verification.
  const SimPlaceRecognitionReport meet = CheckMission(Preset::kTunnels, 2, 200.0, 3, 0, 1);
  EXPECT_GT(meet.queries_with_revisit, 20u);
  EXPECT_GT(meet.inliers, 10u);
  EXPECT_GT(meet.outliers, 10u);
  EXPECT_GT(meet.verified_aliased_outliers, meet.outliers / 2);
  EXPECT_GT(WrongPlacesVerified(meet), 0.5);
  EXPECT_LT(meet.empty_keyframes, meet.queries / 10);
  // Robots that only cross each other's paths in the opposite direction: those revisits never
  // match; every verified loop closure comes from aliasing and is an outlier.
  const SimPlaceRecognitionReport cross = CheckMission(Preset::kTunnels, 2, 200.0, 7, 0, 1);
  EXPECT_EQ(cross.queries_with_revisit, 0u);
  EXPECT_GT(cross.queries_with_opposite_revisit, 20u);
  EXPECT_EQ(cross.bow_matches_opposite, 0u);
  EXPECT_EQ(cross.verified_opposite, 0u);
  EXPECT_EQ(cross.inliers, 0u);
  EXPECT_GT(cross.outliers, 10u);
}

TEST(KeyframePrTest, SmallOutdoorMission) {
  SimulatorOptions o = SimulatorOptions::FromPreset(Preset::kOutdoor);
  o.num_robots = 4;
  o.path_length_m = 300.0;
  o.starts = StartPlacement::kNear;
  o.seed = 1;
  auto m = Simulate(o);
  ASSERT_TRUE(m.ok());
  const KeyframeMission k = WithBow(*m, KeyframeSimOptions::FromPreset(Preset::kOutdoor));
  // Robots 1 and 3 share streets in the same direction: the true revisits are verified within
  // 10 cm / 10 degrees.
  const SimPlaceRecognitionReport meet = Check(k, 1, 3);
  EXPECT_GT(meet.queries_with_revisit, 50u);
  EXPECT_GT(meet.inliers, 50u);
  EXPECT_GT(meet.inlier_fraction, 0.5);
  EXPECT_EQ(meet.bow_matches_opposite, 0u);
  // Robots 0 and 2 never share a street: repeated facades match in BoW but mostly fail
  // verification.
  const SimPlaceRecognitionReport apart = Check(k, 0, 2);
  EXPECT_EQ(apart.queries_with_revisit, 0u);
  EXPECT_GT(apart.bow_matches, 50u);
  EXPECT_EQ(apart.inliers, 0u);
  EXPECT_LT(WrongPlacesVerified(apart), 0.5);
  // Robots 2 and 3 cross each other's paths in the opposite direction: no match there.
  const SimPlaceRecognitionReport cross = Check(k, 2, 3);
  EXPECT_GT(cross.queries_with_opposite_revisit, 50u);
  EXPECT_EQ(cross.bow_matches_opposite, 0u);
  EXPECT_EQ(cross.verified_opposite, 0u);
}

TEST(KeyframePrTest, RejectsBadInput) {
  KeyframeMission empty;
  EXPECT_FALSE(CheckPlaceRecognition(empty, RobotId(0), RobotId(1), {}).ok());
  SimPlaceRecognitionOptions o;
  o.query_stride = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  // Keyframes without BoW vectors.
  const Mission m = MissionOn(Corridors(1, 10.0), {{0, 1}, {1, 0}}, {1.0, 1.0}, 2);
  auto k = SimulateKeyframes(m, CorridorOptions(0.0));
  ASSERT_TRUE(k.ok());
  auto rep = CheckPlaceRecognition(*k, RobotId(0), RobotId(1), {});
  ASSERT_FALSE(rep.ok());
  EXPECT_EQ(rep.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_FALSE(CheckPlaceRecognition(*k, RobotId(0), RobotId(0), {}).ok());
}

}  // namespace
}  // namespace chorus::sim
