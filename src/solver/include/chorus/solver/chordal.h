#pragma once
// Chordal initialization of a pose graph (Martinec & Pajdla 2007; Carlone et al. 2015).
//
// 1. Rotations: the relaxed linear least-squares problem
//      min sum_k kappa_k || R_j - R_i R_ij ||_F^2      (R_i free 3x3 matrices)
//    with the gauge anchors held at their current rotations, solved as one sparse system with
//    three right-hand sides (the rows of R decouple), then each R_i projected to SO(3).
// 2. Translations: min sum_k || t_j - t_i - R_i t_ij ||^2_{W_k} given the rotations, with
//    W_k = R_i Omega_tt R_i^T (the translation block of the information, rotated to the world).
// kappa_k is the mean rotation precision trace(Omega_rr) / 3. Both are multiplied by the
// measurement's robust weight. Planar graphs stay planar (rotations about z, z = 0).

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct ChordalOptions {
  // Multiply each measurement's precisions by its robust weight (Measurement::weight).
  bool use_weights = true;
  // Measurements with weight <= min_weight are left out (known inliers never are). Default 0:
  // measurements rejected by GNC do not take part.
  double min_weight = 0.0;

  bool IsValid(std::string* why) const;
};

struct ChordalSummary {
  size_t num_free_poses = 0;   // poses that were estimated (not gauge anchors)
  size_t num_anchors = 0;      // fixed poses plus one per connected component without one
  size_t num_measurements = 0; // measurements that took part
  double time_s = 0.0;
};

// Replaces every pose of `graph` that is not a gauge anchor by its chordal estimate. The graph
// must pass Validate(); anchors are the fixed poses, plus the smallest id of each connected
// component (over the participating measurements) without a fixed pose, and keep their values.
Status ChordalInitialize(PoseGraph* graph, const ChordalOptions& options = {},
                         ChordalSummary* summary = nullptr);

}  // namespace chorus
