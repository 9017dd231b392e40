// `chorus vision verify`: relative pose between two stereo or two RGB-D frames.
//
//   stereo: --left-a L --right-a R --left-b L --right-b R --calib-left cam0/sensor.yaml
//           --calib-right cam1/sensor.yaml                      (EuRoC / Kimera sensor.yaml)
//   RGB-D:  --color-a A.png --depth-a A.png|pgm|tiff --color-b ... --depth-b ...
//           --fx --fy --cx --cy --depth-scale S                 (depth * S = metres)
//
// Prints the verification summary; --json writes T_a_b as [tx, ty, tz, qx, qy, qz, qw] (p_a =
// T_a_b p_b in the frames' camera frames: rectified left camera for stereo), the inlier count and
// the covariance. A candidate that does not verify is a result (exit 0, "verified": false); an
// unreadable or textureless image is an error.
#include <iostream>

#include "chorus/common/timer.h"
#include "chorus/vision/verification.h"
#include "command.h"
#include "vision_common.h"

namespace chorus::app::vision_cmd {
namespace {

using namespace chorus::vision;

struct VerifyArgs {
  std::string left_a, right_a, left_b, right_b, calib_left, calib_right;
  std::string color_a, depth_a, color_b, depth_b;
  double fx = 0, fy = 0, cx = 0, cy = 0, depth_scale = 0.001;
  std::string vocab, json;
  OrbOptions orb;
  bool no_bucketing = false;
  VerificationOptions verification;
};

int Run(VerifyArgs a) {
  const std::string cmd = "vision verify";
  const bool stereo =
      !a.left_a.empty() || !a.right_a.empty() || !a.left_b.empty() || !a.right_b.empty();
  const bool rgbd =
      !a.color_a.empty() || !a.depth_a.empty() || !a.color_b.empty() || !a.depth_b.empty();
  if (stereo == rgbd) {
    return Fail(cmd,
                "give either --left-a/--right-a/--left-b/--right-b (stereo) or "
                "--color-a/--depth-a/--color-b/--depth-b (RGB-D)");
  }
  if (a.no_bucketing) {
    a.orb.cell_size_px = 0;
    a.orb.fast_threshold = 20;
  }
  KeyframeOptions ko;
  ko.orb = a.orb;
  std::optional<Vocabulary> voc;
  if (!a.vocab.empty()) {
    auto v = Vocabulary::Load(a.vocab);
    if (!v.ok()) return Fail(cmd, v.status().ToString());
    voc = std::move(*v);
  }
  const Vocabulary* vp = voc ? &*voc : nullptr;
  Timer timer;
  std::vector<Keyframe> kf;
  if (stereo) {
    if (a.left_a.empty() || a.right_a.empty() || a.left_b.empty() || a.right_b.empty() ||
        a.calib_left.empty() || a.calib_right.empty()) {
      return Fail(cmd,
                  "stereo needs --left-a --right-a --left-b --right-b --calib-left --calib-right");
    }
    auto cl = ReadEurocCameraYaml(a.calib_left);
    if (!cl.ok()) return Fail(cmd, cl.status().ToString());
    auto cr = ReadEurocCameraYaml(a.calib_right);
    if (!cr.ok()) return Fail(cmd, cr.status().ToString());
    auto builder = StereoKeyframeBuilder::Create(*cl, *cr, ko);
    if (!builder.ok()) return Fail(cmd, builder.status().ToString());
    const std::string paths[2][2] = {{a.left_a, a.right_a}, {a.left_b, a.right_b}};
    for (int f = 0; f < 2; ++f) {
      auto l = LoadGrayImage(paths[f][0]);
      if (!l.ok()) return Fail(cmd, l.status().ToString());
      auto r = LoadGrayImage(paths[f][1]);
      if (!r.ok()) return Fail(cmd, r.status().ToString());
      auto k = builder->Build(GlobalPoseId(0, f), 0, *l, *r, vp);
      if (!k.ok()) return Fail(cmd, paths[f][0] + ": " + k.status().ToString());
      kf.push_back(std::move(*k));
    }
  } else {
    if (a.color_a.empty() || a.depth_a.empty() || a.color_b.empty() || a.depth_b.empty()) {
      return Fail(cmd, "RGB-D needs --color-a --depth-a --color-b --depth-b");
    }
    const std::string paths[2][2] = {{a.color_a, a.depth_a}, {a.color_b, a.depth_b}};
    for (int f = 0; f < 2; ++f) {
      auto c = LoadGrayImage(paths[f][0]);
      if (!c.ok()) return Fail(cmd, c.status().ToString());
      auto d = LoadDepthImage(paths[f][1], a.depth_scale);
      if (!d.ok()) return Fail(cmd, d.status().ToString());
      const PinholeCamera cam{a.fx, a.fy, a.cx, a.cy, c->width, c->height};
      std::string why;
      if (!cam.IsValid(&why)) return Fail(cmd, "--fx --fy --cx --cy: " + why);
      auto k = BuildRgbdKeyframe(GlobalPoseId(0, f), 0, *c, *d, cam, Pose3(), vp, ko);
      if (!k.ok()) return Fail(cmd, paths[f][0] + ": " + k.status().ToString());
      kf.push_back(std::move(*k));
    }
  }
  for (int f = 0; f < 2; ++f) {
    if (kf[f].size() < 8) {
      return Fail(cmd, std::string("frame ") + (f == 0 ? "a" : "b") + " has only " +
                           std::to_string(kf[f].size()) + " ORB features (textureless image?)");
    }
  }
  const double build_s = timer.ElapsedSeconds();
  auto res = VerifyKeyframes(kf[0], kf[1], a.verification);
  if (!res.ok()) return Fail(cmd, res.status().ToString());
  const VerificationResult& r = *res;
  std::cout << "frame a: " << kf[0].size() << " features, " << kf[0].NumPoints() << " 3D points\n"
            << "frame b: " << kf[1].size() << " features, " << kf[1].NumPoints() << " 3D points\n"
            << r.BriefReport() << "\n";
  if (r.verified()) {
    std::cout << "T_a_b: t = [" << r.T_a_b.t.transpose() << "] q(xyzw) = [" << r.T_a_b.q.x() << " "
              << r.T_a_b.q.y() << " " << r.T_a_b.q.z() << " " << r.T_a_b.q.w() << "]\n";
  }
  std::cout << std::flush;
  nlohmann::json cov = nlohmann::json::array();
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) cov.push_back(r.covariance(i, j));
  }
  nlohmann::json j = {{"mode", stereo ? "stereo" : "rgbd"},
                      {"verified", r.verified()},
                      {"status", ToString(r.status)},
                      {"T_a_b", PoseJson(r.T_a_b)},
                      {"inliers", r.stereo_inliers},
                      {"mono_inliers", r.mono_inliers},
                      {"matches", r.num_matches},
                      {"rotation_deg", RotationAngle(r.T_a_b.R()) * 180.0 / M_PI},
                      {"translation_m", r.T_a_b.t.norm()},
                      {"rms_residual_m", r.rms_residual_m},
                      {"covariance_t_r", cov},
                      {"features", {kf[0].size(), kf[1].size()}},
                      {"points", {kf[0].NumPoints(), kf[1].NumPoints()}},
                      {"keyframe_time_s", build_s},
                      {"verification_time_s", r.time_s}};
  if (Status st = WriteJson(j, a.json); !st.ok()) return Fail(cmd, st.ToString());
  return 0;
}

}  // namespace

std::function<int()> SetupVerify(CLI::App& sub) {
  auto a = std::make_shared<VerifyArgs>();
  sub.add_option("--left-a", a->left_a, "stereo: left image of frame a (raw, distorted)");
  sub.add_option("--right-a", a->right_a, "stereo: right image of frame a");
  sub.add_option("--left-b", a->left_b, "stereo: left image of frame b");
  sub.add_option("--right-b", a->right_b, "stereo: right image of frame b");
  sub.add_option("--calib-left", a->calib_left, "stereo: left camera sensor.yaml");
  sub.add_option("--calib-right", a->calib_right, "stereo: right camera sensor.yaml");
  sub.add_option("--color-a", a->color_a, "RGB-D: colour image of frame a");
  sub.add_option("--depth-a", a->depth_a, "RGB-D: depth image of frame a (registered)");
  sub.add_option("--color-b", a->color_b, "RGB-D: colour image of frame b");
  sub.add_option("--depth-b", a->depth_b, "RGB-D: depth image of frame b");
  sub.add_option("--fx", a->fx, "RGB-D focal length x (pixels)");
  sub.add_option("--fy", a->fy, "RGB-D focal length y (pixels)");
  sub.add_option("--cx", a->cx, "RGB-D principal point x");
  sub.add_option("--cy", a->cy, "RGB-D principal point y");
  sub.add_option("--depth-scale", a->depth_scale, "RGB-D: metres per depth unit")
      ->capture_default_str();
  sub.add_option("--vocab", a->vocab, "vocabulary: match through its direct index (faster)");
  sub.add_option("--mono-threshold", a->verification.mono_threshold,
                 "5-point RANSAC threshold (1 - cos)")
      ->capture_default_str();
  sub.add_option("--min-inliers", a->verification.min_stereo_inliers, "stereo inliers required")
      ->capture_default_str();
  AddOrbFlags(sub, &a->orb, &a->no_bucketing);
  sub.add_option("--json", a->json, "write the result as JSON");
  return [a]() { return Run(*a); };
}

}  // namespace chorus::app::vision_cmd
