#pragma once
// Test helpers: synthetic keyframe pairs with a known relative pose (no images), the way the
// keyframe-level simulator will drive the vision module.

#include <cmath>
#include <random>

#include "chorus/geometry/random.h"
#include "chorus/vision/keyframe.h"

namespace chorus::vision::testing {

inline Descriptor RandomDescriptor(std::mt19937_64& rng) {
  Descriptor d;
  for (auto& b : d) b = static_cast<uint8_t>(rng() & 0xff);
  return d;
}

inline Descriptor FlipBits(Descriptor d, int bits, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> bit(0, kDescriptorBytes * 8 - 1);
  for (int i = 0; i < bits; ++i) {
    const int b = bit(rng);
    d[b / 8] ^= static_cast<uint8_t>(1u << (b % 8));
  }
  return d;
}

struct SyntheticPair {
  Keyframe a, b;
  Pose3 T_a_b;
};

struct SyntheticOptions {
  int points = 300;          // landmarks seen by both keyframes
  int outliers = 100;        // extra features per keyframe with unrelated descriptors
  double pixel_noise = 0.5;  // pixels
  double depth_noise_rel = 0.01;
  int descriptor_bit_noise = 12;
  double focal = 400;
};

// Landmarks 2-8 m in front of camera a; camera b at T_a_b; features of both keyframes shuffled.
inline SyntheticPair MakePair(std::mt19937_64& rng, const Pose3& T_a_b,
                              const SyntheticOptions& o = {}) {
  SyntheticPair p;
  p.T_a_b = T_a_b;
  const PinholeCamera cam{o.focal, o.focal, 320, 240, 640, 480};
  p.a.camera = p.b.camera = cam;
  p.a.id = GlobalPoseId(0, 1);
  p.b.id = GlobalPoseId(1, 7);
  std::normal_distribution<double> px(0.0, o.pixel_noise), unit(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1, 1), depth(2.0, 8.0);
  const Pose3 T_b_a = T_a_b.Inverse();
  auto add = [&](Keyframe& kf, const Eigen::Vector3d& p_cam, const Descriptor& d) {
    const Eigen::Vector2d uv = cam.Project(p_cam) + Eigen::Vector2d(px(rng), px(rng));
    Keypoint k;
    k.x = static_cast<float>(uv.x());
    k.y = static_cast<float>(uv.y());
    kf.keypoints.push_back(k);
    kf.descriptors.push_back(d);
    kf.bearings.push_back(cam.Bearing(uv.x(), uv.y()).cast<float>());
    const double z = p_cam.z() * (1.0 + o.depth_noise_rel * unit(rng));
    kf.points_3d.push_back(
        (cam.Bearing(uv.x(), uv.y()) * (z / cam.Bearing(uv.x(), uv.y()).z())).cast<float>());
  };
  int made = 0;
  while (made < o.points) {
    const double z = depth(rng);
    const Eigen::Vector3d pa(u(rng) * z * 0.7, u(rng) * z * 0.5, z);
    const Eigen::Vector3d pb = T_b_a * pa;
    if (pb.z() < 0.5) continue;
    const Eigen::Vector2d uvb = cam.Project(pb);
    if (uvb.x() < 0 || uvb.x() >= 640 || uvb.y() < 0 || uvb.y() >= 480) continue;
    const Descriptor d = RandomDescriptor(rng);
    add(p.a, pa, FlipBits(d, o.descriptor_bit_noise / 2, rng));
    add(p.b, pb, FlipBits(d, o.descriptor_bit_noise / 2, rng));
    ++made;
  }
  for (Keyframe* kf : {&p.a, &p.b}) {
    for (int i = 0; i < o.outliers; ++i) {
      const double z = depth(rng);
      add(*kf, Eigen::Vector3d(u(rng) * z * 0.7, u(rng) * z * 0.5, z), RandomDescriptor(rng));
    }
    // Shuffle so that index i in a is not index i in b.
    std::vector<size_t> perm(kf->size());
    for (size_t i = 0; i < perm.size(); ++i) perm[i] = i;
    std::shuffle(perm.begin(), perm.end(), rng);
    Keyframe s = *kf;
    for (size_t i = 0; i < perm.size(); ++i) {
      s.keypoints[i] = kf->keypoints[perm[i]];
      s.descriptors[i] = kf->descriptors[perm[i]];
      s.bearings[i] = kf->bearings[perm[i]];
      s.points_3d[i] = kf->points_3d[perm[i]];
    }
    *kf = std::move(s);
  }
  return p;
}

}  // namespace chorus::vision::testing
