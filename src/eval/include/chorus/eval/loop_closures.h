#pragma once
// Loop-closure inlier classification against ground truth, with the rule of the Kimera-Multi
// field paper: a loop closure is an inlier if its measured relative pose is within 10 cm in
// translation and 10 degrees in rotation of the ground-truth relative pose (both configurable).
// The error of measurement Z from pose i to pose j is E = Z^-1 (T_i^-1 T_j) with ground-truth
// T_i, T_j; its translation norm and rotation angle are compared with the thresholds.
//
// Then the inlier decisions of a robust solver (its weights) are scored against that truth with
// precision and recall.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/eval/team_trajectory.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::eval {

struct LoopClosureRuleOptions {
  // Largest translation error of an inlier, metres (the paper: 0.10).
  double max_translation_error_m = 0.10;
  // Largest rotation error of an inlier, degrees (the paper: 10).
  double max_rotation_error_deg = 10.0;

  bool IsValid(std::string* why) const;
};

struct LoopClosureVerdict {
  size_t measurement_index = 0;  // index in PoseGraph::measurements
  GlobalPoseId from, to;
  bool inter_robot = false;
  double translation_error_m = 0.0;
  double rotation_error_deg = 0.0;
  bool inlier = false;
};

struct LoopClosureClassification {
  std::vector<LoopClosureVerdict> verdicts;  // one per loop closure, in measurement order
  size_t num_inliers = 0;
  size_t num_outliers = 0;
  size_t num_inter_robot = 0;
  size_t num_inter_robot_inliers = 0;
  // num_inliers / verdicts.size() (0 when there are no loop closures).
  double InlierFraction() const;
};

// Classifies every loop closure (every measurement that is not odometry, see
// Measurement::IsLoopClosure) of `graph` against ground-truth poses found by (robot, pose id) in
// `ground_truth`. A loop closure whose endpoint has no ground truth is an error naming it.
Result<LoopClosureClassification> ClassifyLoopClosures(const PoseGraph& graph,
                                                       const TeamTrajectory& ground_truth,
                                                       const LoopClosureRuleOptions& options = {});

struct InlierDecisionScore {
  size_t true_positives = 0;   // accepted, truly inlier
  size_t false_positives = 0;  // accepted, truly outlier
  size_t false_negatives = 0;  // rejected, truly inlier
  size_t true_negatives = 0;   // rejected, truly outlier
  // TP / (TP + FP); 1 when nothing was accepted (no false acceptances).
  double precision = 1.0;
  // TP / (TP + FN); 1 when there are no true inliers.
  double recall = 1.0;
};

// Scores decisions given per verdict (accepted[k] for truth.verdicts[k]).
Result<InlierDecisionScore> ScoreInlierDecisions(const LoopClosureClassification& truth,
                                                 const std::vector<bool>& accepted);
// Scores the weights of a solved graph whose measurements are those `truth` was computed from
// (same order; every verdict's endpoints are checked): accepted when weight >= weight_threshold.
Result<InlierDecisionScore> ScoreInlierDecisions(const LoopClosureClassification& truth,
                                                 const PoseGraph& solved,
                                                 double weight_threshold = 0.5);

}  // namespace chorus::eval
