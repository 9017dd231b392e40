#include "chorus/vision/keyframe.h"

#include <gtest/gtest.h>

#include <random>

#include "synthetic.h"

namespace chorus::vision {
namespace {

Keyframe SampleKeyframe(std::mt19937_64& rng) {
  auto pair =
      testing::MakePair(rng, Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.2, 0, 0)));
  Keyframe kf = pair.a;
  kf.id = GlobalPoseId(3, 1234567890123ull);
  kf.t_ns = 1403715273262142976;
  kf.T_body_sensor =
      Pose3(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(0.1, -0.2, 0.3));
  for (size_t i = 0; i < kf.size(); i += 3) kf.points_3d[i] = Eigen::Vector3f::Constant(NAN);
  kf.bow.entries = {{3, 0.25f}, {17, 0.5f}, {900, 0.25f}};
  kf.direct_index.nodes = {1, 4};
  kf.direct_index.offsets = {0, 2, 3};
  kf.direct_index.features = {0, 5, 2};
  return kf;
}

void ExpectSame(const Keyframe& a, const Keyframe& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.t_ns, b.t_ns);
  EXPECT_TRUE(a.T_body_sensor.t.isApprox(b.T_body_sensor.t));
  EXPECT_NEAR(a.T_body_sensor.q.angularDistance(b.T_body_sensor.q), 0.0, 1e-12);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.width, b.camera.width);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].x, b.keypoints[i].x);
    EXPECT_EQ(a.keypoints[i].octave, b.keypoints[i].octave);
    EXPECT_EQ(a.descriptors[i], b.descriptors[i]);
    EXPECT_EQ(a.bearings[i], b.bearings[i]);
    EXPECT_EQ(a.HasPoint(i), b.HasPoint(i));
    if (a.HasPoint(i)) {
      EXPECT_EQ(a.points_3d[i], b.points_3d[i]);
    }
  }
  EXPECT_EQ(a.bow, b.bow);
  EXPECT_EQ(a.direct_index, b.direct_index);
}

TEST(KeyframeCodec, RoundTrip) {
  std::mt19937_64 rng(42);
  const Keyframe kf = SampleKeyframe(rng);
  ASSERT_TRUE(kf.Validate("test").ok());
  const auto bytes = EncodeKeyframe(kf);
  auto back = DecodeKeyframe(bytes, "test");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ExpectSame(kf, *back);
  // Compact: about 65 bytes per feature plus BoW and direct index.
  EXPECT_LT(bytes.size(), kf.size() * 70 + 200);
  // Optional parts absent: no points, no BoW, no direct index.
  Keyframe bare = kf;
  bare.points_3d.clear();
  bare.bow = {};
  bare.direct_index = {};
  auto bare_back = DecodeKeyframe(EncodeKeyframe(bare), "bare");
  ASSERT_TRUE(bare_back.ok()) << bare_back.status().ToString();
  EXPECT_TRUE(bare_back->points_3d.empty());
  EXPECT_TRUE(bare_back->bow.empty());
  Keyframe empty;
  auto empty_back = DecodeKeyframe(EncodeKeyframe(empty), "empty");
  ASSERT_TRUE(empty_back.ok());
  EXPECT_EQ(empty_back->size(), 0u);
}

TEST(KeyframeCodec, HostileBytesGiveErrors) {
  std::mt19937_64 rng(9);
  const auto bytes = EncodeKeyframe(SampleKeyframe(rng));
  // Every truncation.
  for (size_t n = 0; n < bytes.size(); n += 7) {
    auto r = DecodeKeyframe(std::span(bytes.data(), n), "peer 2 topic kf");
    ASSERT_FALSE(r.ok()) << n;
    EXPECT_NE(r.status().message().find("peer 2 topic kf"), std::string::npos);
  }
  // Random corruption (the checksum catches it) and garbage.
  for (int t = 0; t < 200; ++t) {
    auto bad = bytes;
    bad[rng() % bad.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
    EXPECT_FALSE(DecodeKeyframe(bad, "flip").ok());
    std::vector<uint8_t> junk(rng() % 300);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    EXPECT_FALSE(DecodeKeyframe(junk, "junk").ok());
  }
}

// Internally inconsistent contents with a valid checksum: what a buggy or malicious peer sends.
TEST(KeyframeCodec, ValidChecksumButInvalidContent) {
  std::mt19937_64 rng(4);
  Keyframe kf = SampleKeyframe(rng);
  kf.bearings[2] = Eigen::Vector3f(0, 0, 2);  // not unit
  EXPECT_FALSE(DecodeKeyframe(EncodeKeyframe(kf), "bearing").ok());
  kf = SampleKeyframe(rng);
  kf.bow.entries = {{5, 0.5f}, {5, 0.5f}};  // repeated word
  EXPECT_FALSE(DecodeKeyframe(EncodeKeyframe(kf), "bow").ok());
  kf = SampleKeyframe(rng);
  kf.direct_index.features = {0, 5, 100000};  // feature out of range
  EXPECT_FALSE(DecodeKeyframe(EncodeKeyframe(kf), "di").ok());
  kf = SampleKeyframe(rng);
  kf.points_3d[1] = Eigen::Vector3f(0, 0, -1);  // behind the camera
  EXPECT_FALSE(DecodeKeyframe(EncodeKeyframe(kf), "point").ok());
  kf = SampleKeyframe(rng);
  kf.keypoints[0].x = INFINITY;
  EXPECT_FALSE(kf.Validate("kp").ok());
}

}  // namespace
}  // namespace chorus::vision
