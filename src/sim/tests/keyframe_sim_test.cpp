// Keyframe-level simulator: landmark world, keyframe contents, odometry, determinism.
#include <gtest/gtest.h>

#include <set>

#include "chorus/sim/keyframes.h"
#include "chorus/sim/landmarks.h"
#include "keyframe_test_util.h"

namespace chorus::sim {
namespace {

using testing::CorridorOptions;
using testing::Corridors;
using testing::MissionOn;

TEST(LandmarkWorldTest, OppositeDirectionsSeeDisjointLandmarks) {
  const StreetNetwork net = Corridors(1, 60.0);
  std::mt19937_64 rng(42);
  auto world = LandmarkWorld::Build(net, CorridorOptions(0.0).landmarks, rng);
  ASSERT_TRUE(world.ok()) << world.status().ToString();
  EXPECT_GT(world->summary().landmarks, 1000u);
  EXPECT_EQ(world->summary().aliased_landmarks, 0u);
  // Cameras at the middle of the corridor; the candidates facing each travel direction.
  std::vector<uint32_t> forward, backward;
  world->Candidates(Eigen::Vector3d(30.0, 0.0, 0.5), 0, 20.0, &forward);
  ASSERT_GT(forward.size(), 200u);
  // Candidates() keeps landmarks facing the camera from either side; split by travel direction.
  std::set<uint32_t> ahead, behind;
  for (uint32_t i : forward) {
    const Landmark& l = world->landmarks()[i];
    // Within ~1 m of the camera both families face it (head-on); a camera never sees them.
    if (std::abs(l.p_world.x() - 30.0) < 1.0) continue;
    (l.p_world.x() > 30.0 ? ahead : behind).insert(i);
  }
  // A landmark ahead (seen when driving +x) faces -x; one behind (seen driving -x) faces +x.
  for (uint32_t i : ahead) EXPECT_LT(world->landmarks()[i].view_direction.x(), 0.f);
  for (uint32_t i : behind) EXPECT_GT(world->landmarks()[i].view_direction.x(), 0.f);
  // From a camera further along, the landmarks behind the first camera (now seen from +x) are
  // not the ones the first camera saw ahead.
  world->Candidates(Eigen::Vector3d(45.0, 0.0, 0.5), 0, 20.0, &backward);
  size_t common_opposite = 0;
  for (uint32_t i : backward)
    if (world->landmarks()[i].p_world.x() < 44.0 && ahead.count(i)) ++common_opposite;
  EXPECT_EQ(common_opposite, 0u);
}

TEST(LandmarkWorldTest, AliasedCorridorsRepeatPrototypes) {
  const StreetNetwork net = Corridors(2, 60.0);
  std::mt19937_64 rng(42);
  auto world = LandmarkWorld::Build(net, CorridorOptions(1.0).landmarks, rng);
  ASSERT_TRUE(world.ok());
  EXPECT_TRUE(world->IsAliased(0));
  EXPECT_TRUE(world->IsAliased(1));
  EXPECT_EQ(world->summary().aliased_segments, 2u);
  // Most landmarks are copies (the rest replaced by fresh ones).
  EXPECT_GT(double(world->summary().aliased_landmarks), 0.8 * world->summary().landmarks);
  for (const Landmark& l : world->landmarks())
    if (l.prototype >= 0) {
      EXPECT_LT(l.prototype, world->options().prototypes);
    }
}

TEST(LandmarkWorldTest, RejectsBadOptions) {
  LandmarkWorldOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.upper.aliasing_fraction = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("aliasing_fraction"), std::string::npos);
  o = {};
  o.view_cone_half_angle_deg = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  std::mt19937_64 rng(1);
  EXPECT_FALSE(LandmarkWorld::Build(StreetNetwork{}, LandmarkWorldOptions{}, rng).ok());
}

class KeyframeSimTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SimulatorOptions o = SimulatorOptions::FromPreset(Preset::kTunnels);
    o.num_robots = 2;
    o.path_length_m = 120.0;
    o.seed = 5;
    auto m = Simulate(o);
    ASSERT_TRUE(m.ok());
    mission_ = new Mission(std::move(m).value());
    auto k = SimulateKeyframes(*mission_, KeyframeSimOptions::FromPreset(Preset::kTunnels));
    ASSERT_TRUE(k.ok()) << k.status().ToString();
    keyframes_ = new KeyframeMission(std::move(k).value());
  }
  static void TearDownTestSuite() {
    delete keyframes_;
    delete mission_;
  }
  static Mission* mission_;
  static KeyframeMission* keyframes_;
};
Mission* KeyframeSimTest::mission_ = nullptr;
KeyframeMission* KeyframeSimTest::keyframes_ = nullptr;

TEST_F(KeyframeSimTest, KeyframesCarryValidFeatures) {
  const KeyframeSimOptions o = KeyframeSimOptions::FromPreset(Preset::kTunnels);
  ASSERT_EQ(keyframes_->robots.size(), 2u);
  size_t with_features = 0, total = 0;
  for (const RobotKeyframes& r : keyframes_->robots) {
    for (size_t k = 0; k < r.keyframes.size(); ++k) {
      const vision::Keyframe& kf = r.keyframes[k].keyframe;
      ASSERT_TRUE(kf.Validate("test").ok()) << kf.Validate("test").ToString();
      EXPECT_EQ(kf.id, GlobalPoseId(r.robot, PoseId(k)));
      EXPECT_LE(kf.size(), size_t(o.max_features));
      EXPECT_EQ(kf.camera.width, 640);
      EXPECT_NEAR((kf.T_body_sensor.t - DefaultTBodySensor().t).norm(), 0.0, 1e-12);
      if (k > 0) {
        EXPECT_GT(kf.t_ns, r.keyframes[k - 1].keyframe.t_ns);
      }
      ++total;
      with_features += kf.size() >= 100;
      for (size_t i = 0; i < kf.size(); ++i) {
        // The bearing points at the keypoint's pixel.
        const Eigen::Vector2d px = kf.camera.Project(kf.bearings[i].cast<double>());
        EXPECT_NEAR(px.x(), kf.keypoints[i].x, 1e-2);
        EXPECT_NEAR(px.y(), kf.keypoints[i].y, 1e-2);
        if (kf.HasPoint(i)) {
          EXPECT_LT(kf.points_3d[i].z(), o.max_depth_m * 1.5);
          // The point lies along the bearing.
          EXPECT_GT(kf.points_3d[i].normalized().dot(kf.bearings[i]), 0.99999f);
        }
      }
    }
  }
  EXPECT_GT(double(with_features), 0.9 * double(total));
  EXPECT_EQ(keyframes_->summary.keyframes, total);
  EXPECT_GT(keyframes_->summary.capped_keyframes, 0u);  // the cap is active in corridors
}

TEST_F(KeyframeSimTest, SpacingGivesNinetyPercentCoarsening) {
  for (const RobotKeyframes& r : keyframes_->robots) {
    // Greedy aggregation of consecutive keyframes within 2 m (what the front-end coarsens).
    size_t coarse = 1;
    Eigen::Vector3d anchor = r.keyframes.front().T_world_body.t;
    for (const SimKeyframe& k : r.keyframes) {
      if ((k.T_world_body.t - anchor).norm() > 2.0) {
        ++coarse;
        anchor = k.T_world_body.t;
      }
    }
    const double removed = 1.0 - double(coarse) / double(r.keyframes.size());
    EXPECT_GT(removed, 0.85);
    EXPECT_LT(removed, 0.95);
  }
}

TEST_F(KeyframeSimTest, GroundTruthMatchesTheMissionAndOdometryDrifts) {
  for (const RobotKeyframes& r : keyframes_->robots) {
    const SimRobot& robot = mission_->robots[r.robot.value()];
    // Truth is the mission's track in the global frame.
    const SimKeyframe& last = r.keyframes.back();
    const Pose3 expected = mission_->PoseAt(r.robot, double(last.keyframe.t_ns) * 1e-9);
    EXPECT_LT(TranslationDistance(expected, last.T_world_body), 1e-6);
    // Odometry starts at identity in its own frame and drifts (a little).
    EXPECT_LT(r.keyframes.front().T_odom_body.t.norm(), 1e-12);
    const Pose3 T_start = r.keyframes.front().T_world_body;
    const Pose3 truth_own = T_start.Inverse() * last.T_world_body;
    const double err = TranslationDistance(truth_own, last.T_odom_body);
    EXPECT_GT(err, 1e-4);
    EXPECT_LT(err, 0.1 * robot.path_length_m);
    EXPECT_NEAR(last.distance_m, robot.path_length_m, 0.5);
  }
  // Positions at 1 Hz for every robot.
  EXPECT_EQ(keyframes_->positions.size() % 2, 0u);
  EXPECT_GE(keyframes_->positions.size(), 2 * size_t(mission_->Duration()));
}

TEST_F(KeyframeSimTest, DeterministicAndIndependentOfTheGraphSimulator) {
  auto again = SimulateKeyframes(*mission_, KeyframeSimOptions::FromPreset(Preset::kTunnels));
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again->summary.keyframes, keyframes_->summary.keyframes);
  for (size_t r = 0; r < 2; ++r)
    for (size_t k = 0; k < keyframes_->robots[r].keyframes.size(); k += 97)
      EXPECT_EQ(vision::EncodeKeyframe(again->robots[r].keyframes[k].keyframe),
                vision::EncodeKeyframe(keyframes_->robots[r].keyframes[k].keyframe));
  // Simulating keyframes leaves the pose-graph mission as it was (same seed, same graph).
  SimulatorOptions o = mission_->options;
  auto m2 = Simulate(o);
  ASSERT_TRUE(m2.ok());
  EXPECT_EQ(m2->graph.measurements.size(), mission_->graph.measurements.size());
}

TEST_F(KeyframeSimTest, VocabularyAndBow) {
  KeyframeMission copy = *keyframes_;
  SimVocabularyOptions vo;
  vo.image_stride = 20;
  vo.train.k = 8;
  vo.train.L = 3;
  vision::VocabularyTrainSummary summary;
  auto voc = TrainSimVocabulary(copy, vo, &summary);
  ASSERT_TRUE(voc.ok()) << voc.status().ToString();
  EXPECT_GT(voc->num_words(), 100u);
  AddBow(*voc, &copy);
  for (const RobotKeyframes& r : copy.robots)
    for (const SimKeyframe& k : r.keyframes) {
      EXPECT_EQ(k.keyframe.bow.empty(), k.keyframe.size() == 0);
      EXPECT_TRUE(k.keyframe.Validate("bow").ok());
    }
  // Consecutive keyframes look alike; far-apart ones do not.
  const auto& kfs = copy.robots[0].keyframes;
  const double near = voc->Score(kfs[100].keyframe.bow, kfs[101].keyframe.bow);
  const double far = voc->Score(kfs[100].keyframe.bow, kfs[400].keyframe.bow);
  EXPECT_GT(near, 0.3);
  EXPECT_GT(near, 2.0 * far);
  vo.image_stride = 0;
  EXPECT_FALSE(TrainSimVocabulary(copy, vo).ok());
}

TEST(KeyframeSimOptionsTest, Validation) {
  std::string why;
  for (Preset p : {Preset::kTunnels, Preset::kHybrid, Preset::kOutdoor})
    EXPECT_TRUE(KeyframeSimOptions::FromPreset(p).IsValid(&why)) << why;
  KeyframeSimOptions o;
  o.max_features = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_features"), std::string::npos);
  o = {};
  o.pixel_noise_px = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.min_depth_m = 30.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = {};
  o.max_flipped_bits = 300;
  EXPECT_FALSE(o.IsValid(&why));
  Mission empty;
  EXPECT_FALSE(SimulateKeyframes(empty, KeyframeSimOptions{}).ok());
}

}  // namespace
}  // namespace chorus::sim
