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

TEST(KeyframePrTest, SmallTunnelsAndOutdoorMissions) {
  // Tunnels: aliasing produces verified outliers beside the true loop closures.
  SimulatorOptions t = SimulatorOptions::FromPreset(Preset::kTunnels);
  t.num_robots = 2;
  t.path_length_m = 200.0;
  t.seed = 3;
  auto tm = Simulate(t);
  ASSERT_TRUE(tm.ok());
  const SimPlaceRecognitionReport tunnels =
      Check(WithBow(*tm, KeyframeSimOptions::FromPreset(Preset::kTunnels)), 0, 1);
  EXPECT_GT(tunnels.queries_with_revisit, 20u);
  EXPECT_GT(tunnels.inliers, 10u);
  EXPECT_GT(tunnels.outliers, 10u);
  EXPECT_GT(tunnels.verified_aliased_outliers, tunnels.outliers / 2);
  EXPECT_EQ(tunnels.verified_opposite, 0u);
  // Outdoor (robots starting near each other so that two of them meet): repeated facades match
  // in BoW but mostly fail verification; nothing matches across opposite traversals.
  SimulatorOptions o = SimulatorOptions::FromPreset(Preset::kOutdoor);
  o.num_robots = 4;
  o.path_length_m = 300.0;
  o.starts = StartPlacement::kNear;
  o.seed = 1;
  auto om = Simulate(o);
  ASSERT_TRUE(om.ok());
  const SimPlaceRecognitionReport outdoor =
      Check(WithBow(*om, KeyframeSimOptions::FromPreset(Preset::kOutdoor)), 1, 3);
  EXPECT_GT(outdoor.inliers, 50u);
  EXPECT_EQ(outdoor.verified_opposite, 0u);
  EXPECT_EQ(outdoor.bow_matches_opposite, 0u);
  auto wrong_pass = [](const SimPlaceRecognitionReport& r) {
    const size_t wrong = r.bow_matches - r.bow_matches_true_place;
    return wrong ? double(r.verified - r.verified_true_place) / double(wrong) : 0.0;
  };
  EXPECT_GT(wrong_pass(tunnels), 0.5);
  EXPECT_LT(wrong_pass(outdoor), wrong_pass(tunnels));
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
