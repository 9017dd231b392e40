#pragma once
// Simulated loop closures. Inliers: pairs of keyframes (of one robot, or of two robots) that
// revisit a place: within `radius_m` of each other and facing the same way (relative rotation
// within `heading_window_deg`; visual loop closures fail in the opposite direction), each such
// candidate detected with `detection_probability`, measured with Gaussian noise truncated at
// 3 sigma. Outliers are added to reach `inlier_fraction`:
//  - local: a pair of keyframes near each other (a real revisit, within `local_radius_m`) with a
//    wrong relative pose (a bad geometric verification), off by `local_error_min_m` to
//    `local_error_max_m` and up to `local_error_max_deg` in yaw. This is what real outliers
//    mostly are: in the Kimera-Multi tunnels graph, 94% of the loop closures that centralized
//    GNC rejects join poses less than 10 m apart in the solved map (median 2.7 m);
//  - random: two far-apart keyframes anywhere, with a plausible-looking (small) relative pose;
//  - perceptual aliasing: a stretch of consecutive keyframes matched to a stretch of the same
//    length at a far-away place travelled in the same direction (a similar corridor elsewhere),
//    all with the same small relative pose, so the group is mutually consistent.
// The ground truth of every loop closure's kind is kept.

#include <random>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus::sim {

enum class LoopClosureKind { kInlier, kRandomOutlier, kAliasingOutlier, kLocalOutlier };
// "inlier", "random_outlier", "aliasing_outlier", "local_outlier".
const char* ToString(LoopClosureKind kind);

struct LoopClosureOptions {
  // A true revisit: ground-truth distance between the keyframes below this, metres (> 0).
  double radius_m = 3.0;
  // ... and relative rotation angle below this, degrees, in (0, 180].
  double heading_window_deg = 30.0;
  // Same robot: the path travelled between the two keyframes must be at least this, metres.
  double min_path_separation_m = 30.0;
  // Probability that a candidate pair is detected as a loop closure, in [0, 1].
  double detection_probability = 0.3;
  // Generate intra-robot / inter-robot loop closures (outliers follow the same switches).
  bool intra_robot = true;
  bool inter_robot = true;
  // Measurement noise of inliers, per axis: translation (m) and rotation (deg), > 0.
  double sigma_translation_m = 0.02;
  double sigma_rotation_deg = 0.5;
  // The uncertainty every loop closure reports (its information is diag(1/st^2 I3, 1/sr^2 I3)):
  // like a real front-end it reports a fixed covariance, not the true error. Kimera-Multi uses
  // tau = 100 (0.1 m) for translation. Metres and degrees, > 0.
  double information_sigma_translation_m = 0.1;
  double information_sigma_rotation_deg = 1.0;
  // Target fraction of inliers among all loop closures, in (0, 1]; 1 means no outliers.
  double inlier_fraction = 0.2;
  // Fractions of the outliers that are local and that come from perceptual aliasing (the rest
  // are random), each in [0, 1], summing to at most 1.
  double local_fraction = 0.0;
  double aliasing_fraction = 0.5;
  // Local outliers: ground-truth distance between the keyframes below this, metres (> 0), and
  // the error of the reported relative pose: translation in [min, max] metres (min >= 0.2, so
  // that it fails the 10 cm inlier rule), yaw within +-max degrees (>= 0).
  double local_radius_m = 8.0;
  double local_error_min_m = 0.5;
  double local_error_max_m = 3.0;
  double local_error_max_deg = 15.0;
  // Length range of an aliasing group (consecutive keyframe pairs), >= 1.
  int aliasing_group_min = 2;
  int aliasing_group_max = 6;
  // Outliers join keyframes at least this far apart in truth, metres (>= radius_m + 1).
  double outlier_min_distance_m = 15.0;

  bool IsValid(std::string* why) const;
};

// A keyframe as the loop-closure generator sees it.
struct KeyframeInfo {
  GlobalPoseId id;
  int64_t t_ns = 0;
  Pose3 T_global_body;      // ground truth
  double distance_m = 0.0;  // path length travelled by its robot until this keyframe
};

struct SimLoopClosure {
  Measurement measurement;  // noisy, with the reported information
  LoopClosureKind kind = LoopClosureKind::kInlier;
  int group = -1;                // aliasing group index, -1 otherwise
  int64_t detection_t_ns = 0;    // when it could be detected: the later keyframe's time
  size_t measurement_index = 0;  // index in Mission::graph.measurements (set by the simulator)
  bool IsOutlier() const { return kind != LoopClosureKind::kInlier; }
};

struct LoopClosureStats {
  size_t candidate_pairs = 0;  // true revisits found (before detection sampling)
  size_t inliers = 0;
  size_t random_outliers = 0;
  size_t aliasing_outliers = 0;
  size_t aliasing_groups = 0;
  size_t local_outliers = 0;
  size_t requested_outliers = 0;
  // Why fewer outliers were generated than requested (empty when all were).
  std::string message;
};

// `robots[r]` holds the keyframes of one robot in time order. Loop closures come back sorted by
// detection time (then ids), so outliers are not grouped at the end.
Result<std::vector<SimLoopClosure>> GenerateLoopClosures(
    const std::vector<std::vector<KeyframeInfo>>& robots, const LoopClosureOptions& options,
    std::mt19937_64& rng, LoopClosureStats* stats);

}  // namespace chorus::sim
