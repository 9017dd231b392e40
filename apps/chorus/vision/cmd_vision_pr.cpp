// `chorus vision pr IMAGE_DIR GT_MATRIX`: precision/recall of place recognition.
//
// Every image of IMAGE_DIR (numeric order) is a monocular keyframe; image i queries the earlier
// ones. Two methods (--method):
//   bow   plain BoW retrieval, DBoW2's protocol: query i against images 1..i-min_gap, the best
//         raw L1 score as confidence;
//   full  the loop detector (place_recognition.h): recent-keyframe exclusion, normalized score
//         >= alpha, geometric verification of the top candidates, inliers as confidence.
// The vocabulary comes from --vocab (Chorus or DBoW2 file) or is trained on --train-dir images.
// Writes the PR curves as CSV (--curve) and the summary as JSON (--json).
#include <fstream>
#include <iomanip>
#include <iostream>

#include "chorus/common/timer.h"
#include "chorus/vision/pr_eval.h"
#include "command.h"
#include "vision_common.h"

namespace chorus::app::vision_cmd {
namespace {

using namespace chorus::vision;

struct PrArgs {
  std::string image_dir, gt, vocab, curve, json, method = "both";
  std::vector<std::string> train_dirs;
  VocabularyTrainOptions train;
  OrbOptions orb;
  bool no_bucketing = false;
  int min_gap = 2;
  LoopDetectorOptions detector;
  double fx = 0, fy = 0, cx = -1, cy = -1;
};

nlohmann::json EvalJson(const PrEvaluation& e) {
  nlohmann::json curve = nlohmann::json::array();
  for (const PrPoint& p : e.curve) curve.push_back({p.threshold, p.recall, p.precision});
  return {{"queries", e.queries},
          {"positives", e.positives},
          {"recall_at_100_precision", e.recall_at_full_precision},
          {"threshold_at_100_precision", e.threshold_at_full_precision},
          {"average_precision", e.average_precision},
          {"top1", e.top1},
          {"curve_threshold_recall_precision", curve}};
}

int Run(PrArgs a) {
  const std::string cmd = "vision pr";
  if (a.method != "both" && a.method != "bow" && a.method != "full") {
    return Fail(cmd, "--method must be bow, full or both");
  }
  if (a.vocab.empty() == a.train_dirs.empty())
    return Fail(cmd, "give exactly one of --vocab or --train-dir");
  if (a.no_bucketing) {
    a.orb.cell_size_px = 0;
    a.orb.fast_threshold = 20;
  }
  KeyframeOptions ko;
  ko.orb = a.orb;
  auto extractor = OrbExtractor::Create(ko.orb);
  if (!extractor.ok()) return Fail(cmd, extractor.status().ToString());
  Timer timer;
  std::optional<Vocabulary> voc;
  if (!a.vocab.empty()) {
    auto v = Vocabulary::Load(a.vocab);
    if (!v.ok()) return Fail(cmd, v.status().ToString());
    voc = std::move(*v);
  } else {
    std::vector<std::vector<Descriptor>> train;
    for (const std::string& dir : a.train_dirs) {
      auto files = ListImages(dir);
      if (!files.ok()) return Fail(cmd, files.status().ToString());
      for (const std::string& f : *files) {
        auto image = LoadGrayImage(f);
        if (!image.ok()) return Fail(cmd, image.status().ToString());
        auto feats = extractor->Extract(*image);
        if (!feats.ok()) return Fail(cmd, f + ": " + feats.status().ToString());
        train.push_back(std::move(feats->descriptors));
      }
    }
    auto v = Vocabulary::Train(train, a.train);
    if (!v.ok()) return Fail(cmd, v.status().ToString());
    voc = std::move(*v);
  }
  const double vocab_s = timer.ElapsedSeconds();
  auto gt = LoadBinaryMatrixImage(a.gt);
  if (!gt.ok()) return Fail(cmd, gt.status().ToString());
  auto files = ListImages(a.image_dir, a.gt);
  if (!files.ok()) return Fail(cmd, files.status().ToString());
  if (Status st = ValidateGroundTruth(*gt, files->size(), a.gt); !st.ok())
    return Fail(cmd, st.ToString());
  timer.Reset();
  std::vector<Keyframe> kfs;
  int textureless = 0;
  for (size_t i = 0; i < files->size(); ++i) {
    auto image = LoadGrayImage((*files)[i]);
    if (!image.ok()) return Fail(cmd, image.status().ToString());
    // Uncalibrated sequences: a pinhole guess (focal = image width, ~53 deg field of view).
    PinholeCamera cam{a.fx > 0 ? a.fx : image->width,
                      a.fy > 0 ? a.fy : (a.fx > 0 ? a.fx : image->width),
                      a.cx >= 0 ? a.cx : image->width / 2.0,
                      a.cy >= 0 ? a.cy : image->height / 2.0,
                      image->width,
                      image->height};
    auto kf = BuildMonoKeyframe(GlobalPoseId(0, i), static_cast<int64_t>(i), *image, cam, {},
                                Pose3(), &*voc, ko);
    if (!kf.ok()) return Fail(cmd, (*files)[i] + ": " + kf.status().ToString());
    if (kf->size() < 8) ++textureless;
    kfs.push_back(std::move(*kf));
  }
  const double keyframe_s = timer.ElapsedSeconds();
  nlohmann::json j = {{"images", kfs.size()},
                      {"vocabulary", voc->Describe()},
                      {"vocabulary_time_s", vocab_s},
                      {"keyframe_time_s", keyframe_s},
                      {"textureless_images", textureless}};
  std::ofstream curve;
  if (!a.curve.empty()) {
    curve.open(a.curve);
    if (!curve) return Fail(cmd, a.curve + ": cannot open for writing");
    curve << "method,threshold,recall,precision\n";
  }
  std::cout << kfs.size() << " images (" << textureless << " with < 8 features), vocabulary "
            << voc->Describe() << "\n\n"
            << std::left << std::setw(64) << "method" << std::setw(14) << "recall@100%P"
            << std::setw(8) << "AP" << std::setw(8) << "top-1"
            << "time [s]\n";
  auto report = [&](const std::string& name, const std::string& label, const PrEvaluation& e,
                    double t) {
    std::cout << std::setw(64) << label << std::setw(14) << std::setprecision(3)
              << e.recall_at_full_precision << std::setw(8) << e.average_precision << std::setw(8)
              << e.top1 << t << "\n";
    for (const PrPoint& p : e.curve) {
      if (curve)
        curve << name << "," << p.threshold << "," << p.recall << "," << p.precision << "\n";
    }
    j[name] = EvalJson(e);
    j[name]["time_s"] = t;
  };
  if (a.method != "full") {
    timer.Reset();
    const PrEvaluation e = EvaluatePr(RunPlainBow(kfs, *gt, a.min_gap));
    report("bow", "plain BoW (query i vs 1..i-" + std::to_string(a.min_gap) + ", raw L1)", e,
           timer.ElapsedSeconds());
  }
  if (a.method != "bow") {
    timer.Reset();
    a.detector.verification.mode = VerificationMode::kMonoOnly;
    auto samples = RunLoopDetector(kfs, *gt, voc->num_words(), a.detector);
    if (!samples.ok()) return Fail(cmd, samples.status().ToString());
    const PrEvaluation e = EvaluatePr(*samples);
    report("full",
           "full detector (recent " + std::to_string(a.detector.place.recent_keyframes_excluded) +
               ", alpha " + std::to_string(a.detector.place.alpha).substr(0, 4) +
               ", verified top-" + std::to_string(a.detector.max_verifications) + ")",
           e, timer.ElapsedSeconds());
  }
  std::cout << std::flush;
  if (Status st = WriteJson(j, a.json); !st.ok()) return Fail(cmd, st.ToString());
  return 0;
}

}  // namespace

std::function<int()> SetupPr(CLI::App& sub) {
  auto a = std::make_shared<PrArgs>();
  sub.add_option("IMAGE_DIR", a->image_dir, "folder of images (numeric order)")->required();
  sub.add_option("GT_MATRIX", a->gt, "N x N ground-truth image (non-zero = same place)")
      ->required();
  sub.add_option("--vocab", a->vocab, "vocabulary (Chorus binary, DBoW2 YAML/.yml.gz or text)");
  sub.add_option("--train-dir", a->train_dirs, "train a vocabulary on these folders instead");
  sub.add_option("--k", a->train.k, "training branching factor")->capture_default_str();
  sub.add_option("--L", a->train.L, "training depth")->capture_default_str();
  sub.add_option("--seed", a->train.seed, "training seed")->capture_default_str();
  sub.add_option("--method", a->method, "bow|full|both")->capture_default_str();
  sub.add_option("--min-gap", a->min_gap, "plain BoW: query i against 1..i-min_gap")
      ->capture_default_str();
  sub.add_option("--recent", a->detector.place.recent_keyframes_excluded,
                 "full: recent keyframes excluded")
      ->capture_default_str();
  sub.add_option("--alpha", a->detector.place.alpha, "full: normalized-score threshold")
      ->capture_default_str();
  sub.add_option("--min-nss", a->detector.place.min_nss_factor,
                 "full: smallest usable score against the previous keyframe")
      ->capture_default_str();
  sub.add_option("--max-verifications", a->detector.max_verifications,
                 "full: candidates verified per query")
      ->capture_default_str();
  sub.add_option("--mono-threshold", a->detector.verification.mono_threshold,
                 "full: 5-point RANSAC threshold (1 - cos)")
      ->capture_default_str();
  sub.add_option("--fx", a->fx, "focal length x (default: image width)");
  sub.add_option("--fy", a->fy, "focal length y (default: fx)");
  sub.add_option("--cx", a->cx, "principal point x (default: centre)");
  sub.add_option("--cy", a->cy, "principal point y (default: centre)");
  AddOrbFlags(sub, &a->orb, &a->no_bucketing);
  sub.add_option("--curve", a->curve,
                 "write the PR curves as CSV (method,threshold,recall,precision)");
  sub.add_option("--json", a->json, "write the summary as JSON");
  return [a]() { return Run(*a); };
}

}  // namespace chorus::app::vision_cmd
