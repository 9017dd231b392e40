#include "chorus/vision/pr_eval.h"

#include <algorithm>
#include <sstream>

namespace chorus::vision {

std::string PrEvaluation::BriefReport() const {
  std::ostringstream os;
  os << queries << " queries, " << positives << " with a loop: recall@100%P "
     << recall_at_full_precision << ", AP " << average_precision << ", top-1 " << top1;
  return os.str();
}

PrEvaluation EvaluatePr(const std::vector<PrSample>& samples) {
  PrEvaluation e;
  e.queries = static_cast<int>(samples.size());
  int top1 = 0;
  std::vector<const PrSample*> predicted;
  for (const PrSample& s : samples) {
    e.positives += s.has_loop;
    if (s.has_loop && s.match >= 0 && s.correct) ++top1;
    if (s.match >= 0) predicted.push_back(&s);
  }
  e.top1 = e.positives > 0 ? double(top1) / e.positives : 0.0;
  std::sort(predicted.begin(), predicted.end(), [](const PrSample* a, const PrSample* b) {
    if (a->confidence != b->confidence) return a->confidence > b->confidence;
    return a->query < b->query;
  });
  int tp = 0, fp = 0;
  double prev_recall = 0;
  bool clean = true;
  for (size_t i = 0; i < predicted.size();) {
    const double c = predicted[i]->confidence;
    for (; i < predicted.size() && predicted[i]->confidence == c; ++i) {
      if (predicted[i]->correct) {
        ++tp;
      } else {
        ++fp;
      }
    }
    PrPoint p;
    p.threshold = c;
    p.recall = e.positives > 0 ? double(tp) / e.positives : 0.0;
    p.precision = double(tp) / (tp + fp);
    e.average_precision += (p.recall - prev_recall) * p.precision;
    prev_recall = p.recall;
    if (fp > 0) clean = false;
    if (clean) {
      e.recall_at_full_precision = p.recall;
      e.threshold_at_full_precision = c;
    }
    e.curve.push_back(p);
  }
  return e;
}

Status ValidateGroundTruth(const GroundTruthMatrix& gt, size_t num_images,
                           const std::string& where) {
  if (gt.size() != num_images) {
    return InvalidArgument(where + ": ground-truth matrix has " + std::to_string(gt.size()) +
                           " rows for " + std::to_string(num_images) + " images");
  }
  for (size_t r = 0; r < gt.size(); ++r) {
    if (gt[r].size() != num_images) {
      return InvalidArgument(where + ": ground-truth row " + std::to_string(r) + " has " +
                             std::to_string(gt[r].size()) + " columns, expected " +
                             std::to_string(num_images));
    }
  }
  return Status::Ok();
}

std::vector<PrSample> RunPlainBow(const std::vector<Keyframe>& kfs, const GroundTruthMatrix& gt,
                                  int min_gap) {
  std::vector<PrSample> out;
  const int n = static_cast<int>(kfs.size());
  for (int i = min_gap; i < n; ++i) {
    PrSample s;
    s.query = i;
    double best = 0;
    for (int j = 0; j <= i - min_gap; ++j) {
      s.has_loop = s.has_loop || gt[i][j] != 0;
      const double score = ScoreL1(kfs[i].bow, kfs[j].bow);
      if (score > best) {
        best = score;
        s.match = j;
      }
    }
    s.confidence = best;
    s.correct = s.match >= 0 && gt[i][s.match] != 0;
    out.push_back(s);
  }
  return out;
}

Result<std::vector<PrSample>> RunLoopDetector(const std::vector<Keyframe>& kfs,
                                              const GroundTruthMatrix& gt, size_t num_words,
                                              const LoopDetectorOptions& options) {
  CHORUS_ASSIGN_OR_RETURN(LoopDetector detector, LoopDetector::Create(num_words, options));
  std::vector<PrSample> out;
  const int n = static_cast<int>(kfs.size());
  const int gap = static_cast<int>(options.place.recent_keyframes_excluded) + 1;
  for (int i = 0; i < n; ++i) {
    if (kfs[i].id != GlobalPoseId(0, static_cast<uint64_t>(i))) {
      return InvalidArgument("place-recognition evaluation: keyframe " + std::to_string(i) +
                             " has id " + kfs[i].id.ToString() + ", expected r0:p" +
                             std::to_string(i));
    }
    if (i >= 2) {
      CHORUS_ASSIGN_OR_RETURN(LoopDetection d, detector.Detect(kfs[i]));
      PrSample s;
      s.query = i;
      for (int j = 0; j <= i - gap; ++j) s.has_loop = s.has_loop || gt[i][j] != 0;
      if (d.detected) {
        s.match = static_cast<int>(d.match.pose.value());
        s.confidence = d.inliers;
        s.correct = gt[i][s.match] != 0;
      }
      out.push_back(s);
    }
    CHORUS_RETURN_IF_ERROR(detector.Add(kfs[i]));
  }
  return out;
}

}  // namespace chorus::vision
