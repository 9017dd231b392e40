// ORB extraction, stereo and RGB-D keyframes, on real images and on images with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "chorus/testing/data.h"
#include "chorus/vision/euroc.h"
#include "chorus/vision/keyframe_builder.h"

namespace chorus::vision {
namespace {

std::string Euroc() { return ::chorus::testing::DataPath("images/euroc-v101-micro"); }

GrayImage EurocLeft(int frame) {
  auto seq = ReadEurocStereo(Euroc());
  return *LoadGrayImage(seq->frames[frame].left_path);
}

TEST(Orb, ExtractsAboutAThousandUniformFeatures) {
  CHORUS_REQUIRE_DATA("images/euroc-v101-micro/mav0/cam0/sensor.yaml");
  const GrayImage img = EurocLeft(40);
  OrbOptions bucketed;
  OrbOptions plain;
  plain.cell_size_px = 0;
  plain.fast_threshold = 20;
  OrbSummary sb, sp;
  auto fb = OrbExtractor::Create(bucketed)->Extract(img, &sb);
  auto fp = OrbExtractor::Create(plain)->Extract(img, &sp);
  ASSERT_TRUE(fb.ok() && fp.ok());
  EXPECT_GE(fb->size(), 950u);
  EXPECT_LE(fb->size(), 1000u);
  EXPECT_EQ(fb->keypoints.size(), fb->descriptors.size());
  // Coverage of a 12 x 8 grid: bucketing spreads the features over far more cells.
  auto coverage = [&](const Features& f) {
    std::vector<int> cells(96, 0);
    for (const Keypoint& k : f.keypoints) {
      cells[std::min(7, int(k.y / 60)) * 12 + std::min(11, int(k.x / (752.0 / 12)))] = 1;
    }
    int n = 0;
    for (int c : cells) n += c;
    return n;
  };
  EXPECT_GT(coverage(*fb), coverage(*fp) + 10);
  EXPECT_GT(sb.occupied_cells, 80);
  for (const Keypoint& k : fb->keypoints) {
    EXPECT_GE(k.x, 0.f);
    EXPECT_LT(k.x, 752.f);
    EXPECT_GE(k.angle_deg, 0.f);
    EXPECT_LT(k.angle_deg, 360.f);
  }
}

TEST(Orb, BadImages) {
  auto orb = OrbExtractor::Create(OrbOptions{});
  ASSERT_TRUE(orb.ok());
  EXPECT_FALSE(orb->Extract(GrayImage{}).ok());             // empty
  EXPECT_FALSE(orb->Extract(GrayImage(40, 40, 128)).ok());  // smaller than the ORB border
  GrayImage broken(100, 100);
  broken.pixels.resize(10);  // buffer does not match the size
  EXPECT_FALSE(orb->Extract(broken).ok());
  auto flat = orb->Extract(GrayImage(640, 480, 90));  // no texture: no features, no error
  ASSERT_TRUE(flat.ok());
  EXPECT_EQ(flat->size(), 0u);
  OrbOptions bad;
  bad.scale_factor = 0.5;
  EXPECT_FALSE(OrbExtractor::Create(bad).ok());
  EXPECT_FALSE(LoadGrayImage("/nonexistent.png").ok());
}

TEST(Stereo, RectifiesEurocAndRecoversAKnownDisparity) {
  CHORUS_REQUIRE_DATA("images/euroc-v101-micro/mav0/cam0/sensor.yaml");
  auto seq = ReadEurocStereo(Euroc());
  ASSERT_TRUE(seq.ok()) << seq.status().ToString();
  EXPECT_EQ(seq->frames.size(), 95u);
  auto rect = StereoRectifier::Create(seq->left, seq->right);
  ASSERT_TRUE(rect.ok()) << rect.status().ToString();
  EXPECT_NEAR(rect->baseline_m(), 0.110, 0.002);
  // A right image that is the left one shifted by 12.5 px: every match has that disparity.
  const GrayImage left = EurocLeft(0);
  GrayImage right(left.width, left.height);
  const double shift = 12.5;
  for (int y = 0; y < left.height; ++y) {
    for (int x = 0; x < left.width; ++x) {
      const double sx = x + shift;
      const int x0 = static_cast<int>(std::floor(sx));
      const double f = sx - x0;
      const int a = left.at(std::min(x0, left.width - 1), y),
                b = left.at(std::min(x0 + 1, left.width - 1), y);
      right.at(x, y) = static_cast<uint8_t>(std::lround((1 - f) * a + f * b));
    }
  }
  auto feats = OrbExtractor::Create(OrbOptions{})->Extract(left);
  ASSERT_TRUE(feats.ok());
  const PinholeCamera cam = rect->rectified_camera();
  StereoMatchSummary s;
  auto points = MatchStereo(*feats, left, right, cam, rect->baseline_m(), OrbOptions{},
                            StereoMatchOptions{}, &s);
  ASSERT_TRUE(points.ok()) << points.status().ToString();
  EXPECT_GT(s.matched, 700);
  const double z_true = cam.fx * rect->baseline_m() / shift;
  int close = 0, valid = 0;
  for (const auto& p : *points) {
    if (!std::isfinite(p.z())) continue;
    ++valid;
    close += std::abs(p.z() - z_true) < 0.02 * z_true;  // 0.25 px of disparity
  }
  EXPECT_GT(close, 0.97 * valid);
  // Images of different sizes, or a non-positive baseline, are errors.
  EXPECT_FALSE(
      MatchStereo(*feats, left, GrayImage(100, 100), cam, 0.11, OrbOptions{}, StereoMatchOptions{})
          .ok());
  EXPECT_FALSE(
      MatchStereo(*feats, left, right, cam, -1.0, OrbOptions{}, StereoMatchOptions{}).ok());
}

TEST(Stereo, EurocKeyframeHasPlausibleDepths) {
  CHORUS_REQUIRE_DATA("images/euroc-v101-micro/mav0/cam0/sensor.yaml");
  auto seq = ReadEurocStereo(Euroc());
  auto builder = StereoKeyframeBuilder::Create(seq->left, seq->right, KeyframeOptions{});
  ASSERT_TRUE(builder.ok());
  KeyframeBuildSummary s;
  auto kf = builder->Build(GlobalPoseId(0, 5), seq->frames[5].t_ns,
                           *LoadGrayImage(seq->frames[5].left_path),
                           *LoadGrayImage(seq->frames[5].right_path), nullptr, &s);
  ASSERT_TRUE(kf.ok()) << kf.status().ToString();
  EXPECT_TRUE(kf->Validate("euroc").ok());
  EXPECT_GT(s.points, 600);  // most left features find their match
  std::vector<float> z;
  for (size_t i = 0; i < kf->size(); ++i) {
    if (kf->HasPoint(i)) z.push_back(kf->points_3d[i].z());
  }
  std::sort(z.begin(), z.end());
  // The Vicon room seen from the MAV on the floor: walls 1-7 m away.
  EXPECT_GT(z[z.size() / 2], 1.0);
  EXPECT_LT(z[z.size() / 2], 5.0);
  EXPECT_GE(z.front(), 0.3f);
  // Images of the wrong size are rejected.
  EXPECT_FALSE(
      builder->Build(GlobalPoseId(0, 0), 0, GrayImage(100, 100), GrayImage(100, 100), nullptr)
          .ok());
}

TEST(Rgbd, KeyframeFromKimeraRgbdFrameAndFromAKnownPlane) {
  const PinholeCamera cam{415.69219381653056, 415.69219381653056, 360.0, 240.0, 720, 480};
  // A textured fronto-parallel plane at 2 m: every point must have z = 2.
  GrayImage color(720, 480);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 720; ++x)
      color.at(x, y) = static_cast<uint8_t>(((x / 12 + y / 12) % 2) * 150 + (x * 7 + y * 13) % 50);
  }
  DepthImage depth(720, 480, 2.0f);
  auto kf = BuildRgbdKeyframe(GlobalPoseId(0, 0), 0, color, depth, cam, Pose3(), nullptr,
                              KeyframeOptions{});
  ASSERT_TRUE(kf.ok()) << kf.status().ToString();
  ASSERT_GT(kf->NumPoints(), 100u);
  for (size_t i = 0; i < kf->size(); ++i) {
    if (kf->HasPoint(i)) {
      EXPECT_NEAR(kf->points_3d[i].z(), 2.0f, 1e-5f);
    }
  }
  // Mismatched sizes are an error.
  EXPECT_FALSE(BuildRgbdKeyframe(GlobalPoseId(0, 0), 0, color, DepthImage(10, 10), cam, Pose3(),
                                 nullptr, KeyframeOptions{})
                   .ok());

  CHORUS_REQUIRE_DATA("images/kimera-vio-frames/ForRgbd/depth_img_0.tiff");
  const std::string dir = ::chorus::testing::DataPath("images/kimera-vio-frames/ForRgbd");
  auto c = LoadGrayImage(dir + "/left_img_0.png");
  auto d = LoadDepthImage(dir + "/depth_img_0.tiff", 1.0);
  ASSERT_TRUE(c.ok() && d.ok()) << d.status().ToString();
  auto real =
      BuildRgbdKeyframe(GlobalPoseId(0, 1), 0, *c, *d, cam, Pose3(), nullptr, KeyframeOptions{});
  ASSERT_TRUE(real.ok());
  EXPECT_GT(real->NumPoints(), real->size() / 3);
  EXPECT_FALSE(LoadDepthImage(dir + "/depth_img_0.tiff", 0.0).ok());  // bad scale
}

TEST(Camera, ReadsEurocSensorYamlAndRejectsBrokenOnes) {
  CHORUS_REQUIRE_DATA("images/euroc-v101-micro/mav0/cam0/sensor.yaml");
  auto c = ReadEurocCameraYaml(Euroc() + "/mav0/cam0/sensor.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_DOUBLE_EQ(c->intrinsics.fx, 458.654);
  EXPECT_EQ(c->intrinsics.width, 752);
  EXPECT_DOUBLE_EQ(c->distortion.k1, -0.28340811);
  EXPECT_NEAR(c->T_body_camera.t.x(), -0.0216401454975, 1e-12);
  const auto dir = ::chorus::testing::MakeTempDir("calib");
  const std::string bad = (dir / "bad.yaml").string();
  std::ofstream(bad) << "%YAML:1.0\ncamera_model: pinhole\ndistortion_model: radial-tangential\n"
                        "resolution: [752, 480]\nintrinsics: [458.6, 457.2, 367.2]\n";
  auto r = ReadEurocCameraYaml(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("intrinsics"), std::string::npos) << r.status().ToString();
  std::ofstream(bad) << "not: [yaml";
  EXPECT_FALSE(ReadEurocCameraYaml(bad).ok());
}

}  // namespace
}  // namespace chorus::vision
