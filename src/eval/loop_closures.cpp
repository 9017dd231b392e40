#include "chorus/eval/loop_closures.h"

#include <cmath>

namespace chorus::eval {

bool LoopClosureRuleOptions::IsValid(std::string* why) const {
  if (!(max_translation_error_m >= 0.0 && std::isfinite(max_translation_error_m))) {
    if (why) *why = "max_translation_error_m must be finite and >= 0";
    return false;
  }
  if (!(max_rotation_error_deg >= 0.0 && max_rotation_error_deg <= 180.0)) {
    if (why) *why = "max_rotation_error_deg must be in [0, 180]";
    return false;
  }
  return true;
}

double LoopClosureClassification::InlierFraction() const {
  return verdicts.empty() ? 0.0 : double(num_inliers) / double(verdicts.size());
}

Result<LoopClosureClassification> ClassifyLoopClosures(const PoseGraph& graph,
                                                       const TeamTrajectory& ground_truth,
                                                       const LoopClosureRuleOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("loop-closure rule: " + why);
  LoopClosureClassification out;
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (!m.IsLoopClosure()) continue;
    const TrajectorySample* a = ground_truth.Find(m.from);
    const TrajectorySample* b = ground_truth.Find(m.to);
    if (!a || !b)
      return NotFound("measurement " + std::to_string(k) + " (" + m.from.ToString() + " -> " +
                      m.to.ToString() + "): pose " + (a ? m.to : m.from).ToString() +
                      " has no ground truth in " + ground_truth.source);
    if (!m.T_from_to.AllFinite())
      return InvalidArgument("measurement " + std::to_string(k) + " has non-finite values");
    const Pose3 gt = a->T_world_body.Inverse() * b->T_world_body;
    const Pose3 e = m.T_from_to.Inverse() * gt;
    LoopClosureVerdict v;
    v.measurement_index = k;
    v.from = m.from;
    v.to = m.to;
    v.inter_robot = m.IsInterRobot();
    v.translation_error_m = e.t.norm();
    v.rotation_error_deg = RotationAngle(e.R()) * 180.0 / M_PI;
    v.inlier = v.translation_error_m <= options.max_translation_error_m &&
               v.rotation_error_deg <= options.max_rotation_error_deg;
    out.num_inliers += v.inlier ? 1 : 0;
    out.num_outliers += v.inlier ? 0 : 1;
    out.num_inter_robot += v.inter_robot ? 1 : 0;
    out.num_inter_robot_inliers += v.inter_robot && v.inlier ? 1 : 0;
    out.verdicts.push_back(v);
  }
  return out;
}

Result<InlierDecisionScore> ScoreInlierDecisions(const LoopClosureClassification& truth,
                                                 const std::vector<bool>& accepted) {
  if (accepted.size() != truth.verdicts.size())
    return InvalidArgument("inlier decisions: " + std::to_string(accepted.size()) +
                           " decisions for " + std::to_string(truth.verdicts.size()) +
                           " loop closures");
  InlierDecisionScore s;
  for (size_t k = 0; k < accepted.size(); ++k) {
    const bool in = truth.verdicts[k].inlier;
    if (accepted[k])
      (in ? s.true_positives : s.false_positives)++;
    else
      (in ? s.false_negatives : s.true_negatives)++;
  }
  if (s.true_positives + s.false_positives > 0)
    s.precision = double(s.true_positives) / double(s.true_positives + s.false_positives);
  if (s.true_positives + s.false_negatives > 0)
    s.recall = double(s.true_positives) / double(s.true_positives + s.false_negatives);
  return s;
}

Result<InlierDecisionScore> ScoreInlierDecisions(const LoopClosureClassification& truth,
                                                 const PoseGraph& solved, double weight_threshold) {
  if (!std::isfinite(weight_threshold))
    return InvalidArgument("inlier decisions: weight threshold is not finite");
  std::vector<bool> accepted;
  accepted.reserve(truth.verdicts.size());
  for (const LoopClosureVerdict& v : truth.verdicts) {
    if (v.measurement_index >= solved.measurements.size())
      return InvalidArgument("solved graph has " + std::to_string(solved.measurements.size()) +
                             " measurements; loop closure " + std::to_string(v.measurement_index) +
                             " is missing");
    const Measurement& m = solved.measurements[v.measurement_index];
    if (m.from != v.from || m.to != v.to)
      return InvalidArgument("solved graph measurement " + std::to_string(v.measurement_index) +
                             " is " + m.from.ToString() + " -> " + m.to.ToString() + ", expected " +
                             v.from.ToString() + " -> " + v.to.ToString());
    if (!std::isfinite(m.weight))
      return InvalidArgument("solved graph measurement " + std::to_string(v.measurement_index) +
                             " has a non-finite weight");
    accepted.push_back(m.weight >= weight_threshold);
  }
  return ScoreInlierDecisions(truth, accepted);
}

}  // namespace chorus::eval
