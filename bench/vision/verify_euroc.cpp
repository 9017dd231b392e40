// Geometric verification against ground truth on EuRoC stereo frames.
//
//   vision_verify_euroc EUROC_ROOT GT_TUM [--max-gap K] [--vocab VOCAB] [--lcd DIR]
//                       [--refine-iterations N]
//
// Builds a stereo keyframe for every frame, verifies every pair (i, i + k), k = 1..K, and compares
// T_a_b with the ground-truth relative pose of the rectified left cameras (body poses from the TUM
// file composed with T_BS and the rectification rotation). With --lcd, also verifies Kimera-VIO's
// loop-closure test pairs (left/right_img_{0..3}.png taken from V1_01_easy at known timestamps).
// Prints markdown tables.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "chorus/graph/trajectory.h"
#include "chorus/vision/euroc.h"
#include "chorus/vision/keyframe_builder.h"
#include "chorus/vision/verification.h"

using namespace chorus;
using namespace chorus::vision;

namespace {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = p * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

bool LookupPose(const Trajectory& gt, int64_t t_ns, Pose3* T) {
  auto it = std::lower_bound(gt.begin(), gt.end(), t_ns,
                             [](const StampedPose& p, int64_t t) { return p.t_ns < t; });
  for (auto c : {it, it == gt.begin() ? it : it - 1}) {
    if (c != gt.end() && std::llabs(c->t_ns - t_ns) < 1000000) {
      *T = c->T_world_body;
      return true;
    }
  }
  return false;
}

struct Errors {
  std::vector<double> rot_deg, trans_cm, inliers, mono_inliers, gt_rot_deg, gt_trans_cm, time_ms;
  int attempts = 0, verified = 0;
  void Add(const VerificationResult& r, const Pose3& gt) {
    ++attempts;
    time_ms.push_back(r.time_s * 1e3);
    if (!r.verified()) return;
    ++verified;
    rot_deg.push_back(RotationDistance(r.T_a_b, gt) * 180 / M_PI);
    trans_cm.push_back(TranslationDistance(r.T_a_b, gt) * 100);
    inliers.push_back(r.stereo_inliers);
    mono_inliers.push_back(r.mono_inliers);
    gt_rot_deg.push_back(RotationAngle(gt.R()) * 180 / M_PI);
    gt_trans_cm.push_back(gt.t.norm() * 100);
  }
};

void PrintRow(const std::string& label, const Errors& e) {
  std::printf(
      "| %s | %d/%d | %.3f | %.3f | %.3f | %.2f | %.2f | %.2f | %.0f | %.0f | %.3f | %.2f | %.1f "
      "|\n",
      label.c_str(), e.verified, e.attempts, Percentile(e.rot_deg, 0.5), Percentile(e.rot_deg, 0.9),
      Percentile(e.rot_deg, 1.0), Percentile(e.trans_cm, 0.5), Percentile(e.trans_cm, 0.9),
      Percentile(e.trans_cm, 1.0), Percentile(e.mono_inliers, 0.5), Percentile(e.inliers, 0.5),
      Percentile(e.gt_rot_deg, 0.5), Percentile(e.gt_trans_cm, 0.5), Percentile(e.time_ms, 0.5));
}

void PrintHeader() {
  std::printf(
      "| pairs | verified | rot med (deg) | rot p90 | rot max | trans med (cm) | trans p90 | "
      "trans max | mono inliers med | stereo inliers med | GT rot med (deg) | GT trans med "
      "(cm) | time med (ms) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: %s EUROC_ROOT GT_TUM [--max-gap K] [--vocab V] [--lcd DIR] "
                 "[--refine-iterations N]\n",
                 argv[0]);
    return 2;
  }
  int max_gap = 30;
  std::string vocab_path, lcd_dir;
  VerificationOptions vo;
  for (int i = 3; i < argc; i += 2) {
    if (i + 1 >= argc) return std::fprintf(stderr, "%s: %s needs a value\n", argv[0], argv[i]), 2;
    if (!std::strcmp(argv[i], "--max-gap")) {
      max_gap = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--refine-iterations")) {
      vo.refine_iterations = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--vocab")) {
      vocab_path = argv[i + 1];
    } else if (!std::strcmp(argv[i], "--lcd")) {
      lcd_dir = argv[i + 1];
    } else {
      return std::fprintf(stderr, "%s: unknown option %s\n", argv[0], argv[i]), 2;
    }
  }
  std::string why;
  if (max_gap < 1 || !vo.IsValid(&why)) {
    return std::fprintf(stderr, "%s: bad options (--max-gap >= 1) %s\n", argv[0], why.c_str()), 2;
  }
  auto seq = ReadEurocStereo(argv[1]);
  if (!seq.ok()) return std::fprintf(stderr, "%s\n", seq.status().ToString().c_str()), 1;
  auto gt = ReadTum(argv[2]);
  if (!gt.ok()) return std::fprintf(stderr, "%s\n", gt.status().ToString().c_str()), 1;
  std::optional<Vocabulary> voc;
  if (!vocab_path.empty()) {
    auto v = Vocabulary::Load(vocab_path);
    if (!v.ok()) return std::fprintf(stderr, "%s\n", v.status().ToString().c_str()), 1;
    voc = std::move(*v);
  }
  KeyframeOptions ko;
  auto builder = StereoKeyframeBuilder::Create(seq->left, seq->right, ko);
  if (!builder.ok()) return std::fprintf(stderr, "%s\n", builder.status().ToString().c_str()), 1;
  const Pose3 T_body_sensor = builder->rectifier().T_body_rect();
  std::vector<Keyframe> kfs;
  std::vector<Pose3> T_world_sensor;
  std::vector<double> points;
  for (size_t i = 0; i < seq->frames.size(); ++i) {
    const auto& f = seq->frames[i];
    Pose3 T_wb;
    if (!LookupPose(*gt, f.t_ns, &T_wb)) continue;
    auto l = LoadGrayImage(f.left_path);
    auto r = LoadGrayImage(f.right_path);
    if (!l.ok() || !r.ok()) return std::fprintf(stderr, "cannot read frame %zu\n", i), 1;
    auto kf = builder->Build(GlobalPoseId(0, i), f.t_ns, *l, *r, voc ? &*voc : nullptr);
    if (!kf.ok()) return std::fprintf(stderr, "%s\n", kf.status().ToString().c_str()), 1;
    points.push_back(static_cast<double>(kf->NumPoints()));
    kfs.push_back(std::move(*kf));
    T_world_sensor.push_back(T_wb * T_body_sensor);
  }
  std::printf(
      "%zu stereo keyframes, median %.0f 3D points each (rectified baseline %.4f m, fx %.1f)\n\n",
      kfs.size(), Percentile(points, 0.5), builder->rectifier().baseline_m(),
      builder->rectifier().rectified_camera().fx);
  Errors all;
  std::map<int, Errors> by_band;
  struct Worst {
    double rot_deg, trans_cm;
    size_t i;
    int k;
    VerificationResult r;
  };
  std::vector<Worst> worst;
  for (size_t i = 0; i < kfs.size(); ++i) {
    for (int k = 1; k <= max_gap && i + k < kfs.size(); ++k) {
      auto res = VerifyKeyframes(kfs[i], kfs[i + k], vo);
      if (!res.ok()) return std::fprintf(stderr, "%s\n", res.status().ToString().c_str()), 1;
      const Pose3 gt_ab = T_world_sensor[i].Inverse() * T_world_sensor[i + k];
      all.Add(*res, gt_ab);
      by_band[(k - 1) / 10].Add(*res, gt_ab);
      if (res->verified()) {
        worst.push_back({RotationDistance(res->T_a_b, gt_ab) * 180 / M_PI,
                         TranslationDistance(res->T_a_b, gt_ab) * 100, i, k, std::move(*res)});
      }
    }
  }
  PrintHeader();
  for (const auto& [band, e] : by_band) {
    PrintRow("k = " + std::to_string(band * 10 + 1) + ".." + std::to_string(band * 10 + 10), e);
  }
  PrintRow("all k = 1.." + std::to_string(max_gap), all);
  // The worst verified pairs, by rotation error then translation error.
  std::sort(worst.begin(), worst.end(), [](const Worst& x, const Worst& y) {
    return std::max(x.rot_deg, x.trans_cm) > std::max(y.rot_deg, y.trans_cm);
  });
  std::printf(
      "\nWorst verified pairs (max of rotation error in deg and translation error in cm):\n\n");
  std::printf(
      "| pair (i, i + k) | rot err (deg) | trans err (cm) | matches | mono inliers | 3D in both | "
      "stereo inliers | mono seed won | RMS residual (cm) "
      "|\n|---|---|---|---|---|---|---|---|---|\n");
  for (size_t w = 0; w < std::min<size_t>(worst.size(), 5); ++w) {
    const Worst& x = worst[w];
    std::printf("| (%zu, %zu) | %.3f | %.2f | %d | %d | %d | %d | %s | %.2f |\n", x.i, x.i + x.k,
                x.rot_deg, x.trans_cm, x.r.num_matches, x.r.mono_inliers, x.r.points_in_both,
                x.r.stereo_inliers, x.r.mono_seed_won ? "yes" : "no", x.r.rms_residual_m * 100);
  }
  if (!lcd_dir.empty()) {
    // Kimera-VIO's LCD test pairs: (match, query) = (0, 1) and (2, 3).
    const int64_t ts[4] = {1403715386762142976, 1403715288312143104, 1403715400762142976,
                           1403715400262142976};
    std::vector<Keyframe> lk;
    std::vector<Pose3> lT;
    for (int i = 0; i < 4; ++i) {
      auto l = LoadGrayImage(lcd_dir + "/left_img_" + std::to_string(i) + ".png");
      auto r = LoadGrayImage(lcd_dir + "/right_img_" + std::to_string(i) + ".png");
      Pose3 T_wb;
      if (!l.ok() || !r.ok() || !LookupPose(*gt, ts[i], &T_wb)) {
        return std::fprintf(stderr, "cannot read LCD pair image %d\n", i), 1;
      }
      auto kf = builder->Build(GlobalPoseId(1, i), ts[i], *l, *r, voc ? &*voc : nullptr);
      if (!kf.ok()) return std::fprintf(stderr, "%s\n", kf.status().ToString().c_str()), 1;
      lk.push_back(std::move(*kf));
      lT.push_back(T_wb * T_body_sensor);
    }
    std::printf(
        "\n| loop-closure pair | status | rot err (deg) | trans err (cm) | GT rot (deg) | GT trans "
        "(cm) | matches | mono inliers | stereo inliers |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (int p = 0; p < 2; ++p) {
      auto res = VerifyKeyframes(lk[2 * p], lk[2 * p + 1], vo);
      if (!res.ok()) return std::fprintf(stderr, "%s\n", res.status().ToString().c_str()), 1;
      const Pose3 gt_ab = lT[2 * p].Inverse() * lT[2 * p + 1];
      std::printf("| img %d vs img %d | %s | %.3f | %.2f | %.2f | %.1f | %d | %d | %d |\n", 2 * p,
                  2 * p + 1, ToString(res->status),
                  res->verified() ? RotationDistance(res->T_a_b, gt_ab) * 180 / M_PI : NAN,
                  res->verified() ? TranslationDistance(res->T_a_b, gt_ab) * 100 : NAN,
                  RotationAngle(gt_ab.R()) * 180 / M_PI, gt_ab.t.norm() * 100, res->num_matches,
                  res->mono_inliers, res->stereo_inliers);
    }
  }
  return 0;
}
