#pragma once
// Outlier loop closures injected into a pose graph, following the study of Suenderhauf and
// Protzel (Vertigo, "Switchable constraints for robust pose graph SLAM"): random, local and
// group outliers.

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

enum class OutlierMode {
  kRandom,  // between two poses drawn uniformly at random, with a random relative pose
  kLocal,   // between a random pose and one within local_radius pose indices of it
  kGroup,   // groups of group_size mutually consistent wrong loop closures
};
// "random", "local", "group".
const char* ToString(OutlierMode mode);
bool FromString(const std::string& name, OutlierMode* mode);

struct OutlierOptions {
  OutlierMode mode = OutlierMode::kRandom;
  // Fraction of the OUTPUT graph's loop closures that are injected outliers: with L loop closures
  // before, round(fraction * L / (1 - fraction)) are added. In [0, 1). With inter_robot_only,
  // L and the fraction count inter-robot loop closures only.
  double fraction = 0.3;
  // kGroup: mutually consistent outliers per group (the last group may be smaller). >= 1.
  int group_size = 10;
  // kLocal: the second pose is 2..local_radius pose indices away from the first, on the same
  // robot (with inter_robot_only: on another robot, at an index within local_radius of the
  // first's index). A pose-index offset rather than metres, so it does not depend on the
  // quality of the initial guess. >= 2.
  double local_radius = 10;
  // Only between different robots (needs a multi-robot graph).
  bool inter_robot_only = false;
  // Seed of the generator (std::mt19937_64). The same graph, options and seed give the same
  // outliers.
  uint64_t seed = 1;
  // If >= 0, add exactly this many outliers and ignore `fraction` (needed for graphs without
  // loop closures, where a fraction of them is undefined).
  int64_t count = -1;

  bool IsValid(std::string* why) const;
};

struct OutlierInjection {
  std::vector<size_t> outlier_indices;  // into graph.measurements (appended at the end)
  size_t loop_closures_before = 0;      // counted as in OutlierOptions::fraction
  size_t loop_closures_after = 0;
};

// Appends outlier loop closures to `graph`: known_inlier = false, weight = 1, information = the
// loop-closure information of median trace (odometry's if there are no loop closures). Relative
// poses: uniform rotation (yaw only for planar graphs) and uniform translation in a cube of
// half-width max(1 m, half the diagonal of the poses' bounding box) for kRandom; for kLocal the
// half-width is local_radius times the median odometry step (>= 0.1 m); for kGroup a random
// wrong offset T_wrong (as kRandom) is shared by the group: edge k joins (i+k, j+k) with
// (T_i^-1 T_i+k)^-1 T_wrong (T_j^-1 T_j+k) from the current pose estimates. Endpoint pairs that
// already have an edge are not used. Fails (graph unchanged) if the options are invalid or the
// outliers cannot be placed.
Result<OutlierInjection> InjectOutliers(PoseGraph* graph, const OutlierOptions& options);

}  // namespace chorus
