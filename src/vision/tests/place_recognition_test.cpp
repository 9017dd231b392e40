#include "chorus/vision/place_recognition.h"

#include <gtest/gtest.h>

#include <random>

#include "chorus/testing/data.h"
#include "chorus/vision/euroc.h"
#include "chorus/vision/keyframe_builder.h"
#include "chorus/vision/pr_eval.h"

namespace chorus::vision {
namespace {

BowVector Bow(std::vector<std::pair<WordId, float>> e) {
  BowVector v;
  float sum = 0;
  for (auto [w, x] : e) sum += x;
  for (auto [w, x] : e) v.entries.push_back({w, x / sum});
  return v;
}

TEST(PlaceRecognizer, NormalizedScoreAlphaAndRecency) {
  PlaceRecognitionOptions o;
  o.recent_keyframes_excluded = 2;
  auto pr = PlaceRecognizer::Create(100, o);
  ASSERT_TRUE(pr.ok());
  const BowVector place = Bow({{1, 1}, {2, 1}, {3, 1}, {4, 1}});
  // Robot 0 saw the place at pose 0, then other things; robot 1's keyframes arrive out of order.
  ASSERT_TRUE(pr->Add(GlobalPoseId(0, 0), place).ok());
  for (int p = 1; p < 10; ++p)
    ASSERT_TRUE(pr->Add(GlobalPoseId(0, p), Bow({{10 + p, 1}, {50, 1}})).ok());
  ASSERT_TRUE(pr->Add(GlobalPoseId(1, 7), Bow({{1, 1}, {2, 1}, {60, 2}})).ok());
  ASSERT_TRUE(pr->Add(GlobalPoseId(1, 3), Bow({{70, 1}})).ok());
  // Query: robot 0 at pose 10 sees the place again; its previous keyframe (pose 9) is a
  // different view that shares word 50 with the query.
  const BowVector query = Bow({{1, 1}, {2, 1}, {3, 1}, {4, 1}, {50, 1}});
  PlaceQuerySummary s;
  auto c = pr->Query(GlobalPoseId(0, 10), query, nullptr, &s);
  EXPECT_EQ(s.outcome, PlaceQuerySummary::Outcome::kCandidates);
  EXPECT_NEAR(s.normalizer, ScoreL1(query, *pr->database().Find(GlobalPoseId(0, 9))), 1e-9);
  ASSERT_GE(c.size(), 2u);
  EXPECT_EQ(c[0].id, GlobalPoseId(0, 0));
  EXPECT_NEAR(c[0].normalized_score, c[0].score / s.normalizer, 1e-9);
  EXPECT_EQ(c[1].id, GlobalPoseId(1, 7));
  for (const auto& k : c) {
    EXPECT_GE(k.normalized_score, o.alpha);
    if (k.id.robot == RobotId(0)) {
      EXPECT_LT(k.id.pose.value(), 8u);  // poses 8, 9 are recent
    }
  }
  // A higher alpha keeps only the revisited place; inter-robot only keeps robot 1.
  o.alpha = 3.5;
  auto strict = PlaceRecognizer::Create(100, o);
  for (int p = 0; p < 10; ++p)
    (void)strict->Add(GlobalPoseId(0, p), *pr->database().Find(GlobalPoseId(0, p)));
  EXPECT_EQ(strict->Query(GlobalPoseId(0, 10), query).size(), 1u);
  o.alpha = 0.5;
  o.inter_robot_only = true;
  auto inter = PlaceRecognizer::Create(100, o);
  for (int p = 0; p < 10; ++p)
    (void)inter->Add(GlobalPoseId(0, p), *pr->database().Find(GlobalPoseId(0, p)));
  (void)inter->Add(GlobalPoseId(1, 7), *pr->database().Find(GlobalPoseId(1, 7)));
  auto ci = inter->Query(GlobalPoseId(0, 10), query);
  ASSERT_EQ(ci.size(), 1u);
  EXPECT_EQ(ci[0].id, GlobalPoseId(1, 7));
  // No previous keyframe of the querying robot: no normalization, no candidates.
  EXPECT_TRUE(pr->Query(GlobalPoseId(5, 3), query, nullptr, &s).empty());
  EXPECT_EQ(s.outcome, PlaceQuerySummary::Outcome::kNoPrevious);
  PlaceRecognitionOptions bad;
  bad.max_db_results = 0;
  EXPECT_FALSE(PlaceRecognizer::Create(100, bad).ok());
}

TEST(PrEval, CurveApAndRecallAtFullPrecision) {
  // Confidences 0.9 (TP), 0.8 (TP), 0.8 (FP), 0.5 (TP), one positive never predicted.
  std::vector<PrSample> s = {{1, 0, 0.9, true, true},
                             {2, 0, 0.8, true, true},
                             {3, 1, 0.8, false, false},
                             {4, 2, 0.5, true, true},
                             {5, -1, 0, false, true}};
  const PrEvaluation e = EvaluatePr(s);
  EXPECT_EQ(e.positives, 4);
  ASSERT_EQ(e.curve.size(), 3u);
  // The tie at 0.8 is accepted or rejected as a whole: recall at 100% precision is 1/4.
  EXPECT_DOUBLE_EQ(e.recall_at_full_precision, 0.25);
  EXPECT_DOUBLE_EQ(e.curve[1].precision, 2.0 / 3.0);
  EXPECT_NEAR(e.average_precision, 0.25 * 1.0 + 0.25 * (2.0 / 3.0) + 0.25 * 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(e.top1, 0.75);
}

// The place-recognition-84 benchmark with a small vocabulary trained on EuRoC (never on these
// images): plain BoW retrieval and the full detector. Loose bounds: the benchmark in
// docs/benchmarks/vision.md uses the full k=10, L=5 vocabulary.
TEST(PrEval, PlaceRecognition84) {
  CHORUS_REQUIRE_DATA("images/place-recognition-84/samples_GT.bmp");
  CHORUS_REQUIRE_DATA("images/euroc-v101-micro/mav0/cam0/sensor.yaml");
  auto seq = ReadEurocStereo(::chorus::testing::DataPath("images/euroc-v101-micro"));
  ASSERT_TRUE(seq.ok());
  KeyframeOptions ko;
  auto orb = OrbExtractor::Create(ko.orb);
  std::vector<std::vector<Descriptor>> train;
  for (size_t i = 0; i < seq->frames.size(); i += 2) {
    train.push_back(orb->Extract(*LoadGrayImage(seq->frames[i].left_path))->descriptors);
  }
  VocabularyTrainOptions to;
  to.k = 8;
  to.L = 4;
  auto voc = Vocabulary::Train(train, to);
  ASSERT_TRUE(voc.ok());
  auto gt = LoadBinaryMatrixImage(
      ::chorus::testing::DataPath("images/place-recognition-84/samples_GT.bmp"));
  ASSERT_TRUE(gt.ok());
  ASSERT_TRUE(ValidateGroundTruth(*gt, 84, "gt").ok());
  EXPECT_FALSE(ValidateGroundTruth(*gt, 83, "gt").ok());
  std::vector<Keyframe> kfs;
  for (int i = 0; i < 84; ++i) {
    auto img = LoadGrayImage(::chorus::testing::DataPath("images/place-recognition-84/" +
                                                         std::to_string(i + 1) + ".jpg"));
    ASSERT_TRUE(img.ok());
    const PinholeCamera cam{512, 512, 256, 192, 512, 384};
    auto kf = BuildMonoKeyframe(GlobalPoseId(0, i), i, *img, cam, {}, Pose3(), &*voc, ko);
    ASSERT_TRUE(kf.ok()) << kf.status().ToString();
    kfs.push_back(std::move(*kf));
  }
  const PrEvaluation plain = EvaluatePr(RunPlainBow(kfs, *gt, 2));
  EXPECT_EQ(plain.positives, 44);
  EXPECT_GT(plain.average_precision, 0.6);
  EXPECT_GT(plain.top1, 0.75);
  LoopDetectorOptions lo;
  lo.verification.mode = VerificationMode::kMonoOnly;
  lo.max_verifications = 3;
  auto samples = RunLoopDetector(kfs, *gt, voc->num_words(), lo);
  ASSERT_TRUE(samples.ok()) << samples.status().ToString();
  const PrEvaluation full = EvaluatePr(*samples);
  EXPECT_EQ(full.positives, 44);
  EXPECT_GE(full.recall_at_full_precision, 0.8) << full.BriefReport();
  EXPECT_GT(full.recall_at_full_precision, plain.recall_at_full_precision);
}

}  // namespace
}  // namespace chorus::vision
