#pragma once
// Comparing measurements and graphs up to a tolerance: de-duplication of edges that appear in
// two robots' files, and round-trip checks of the writers.

#include <string>

#include "chorus/graph/pose_graph.h"

namespace chorus {

// Tolerances for "the same measurement". Defaults suit files printed with ~6 significant digits
// (the Kimera-Multi CSV files): two copies of one edge agree far better than this, two different
// loop closures between the same poses differ far more.
struct MeasurementTolerance {
  // Translations agree when |t_a - t_b| <= translation_rel * max(1, |t_a|) (metres).
  double translation_rel = 1e-4;
  // Rotations agree when the angle of R_a^T R_b is at most this (radians).
  double rotation_rad = 1e-4;
  // Information matrices agree when max|I_a - I_b| <= information_rel * max(1, max|I_a|).
  double information_rel = 1e-4;
  // Robust weights agree when |w_a - w_b| <= weight_abs.
  double weight_abs = 1e-4;

  bool IsValid(std::string* why) const;
};

// Same relative pose within tolerance (translation and rotation only).
bool SamePose(const Pose3& a, const Pose3& b, const MeasurementTolerance& tol);
bool SameInformation(const Matrix6d& a, const Matrix6d& b, const MeasurementTolerance& tol);

// a and b describe the same constraint: same endpoints and relative pose and information, or
// reversed endpoints with the inverse relative pose (the information is then compared as stored,
// which is exact for isotropic blocks such as diag(tau I3, 2 kappa I3)). Weights and
// known_inlier flags are not compared here; see SameAnnotations.
bool SameConstraint(const Measurement& a, const Measurement& b, const MeasurementTolerance& tol);
// Same known_inlier flag and weights within tol.weight_abs.
bool SameAnnotations(const Measurement& a, const Measurement& b, const MeasurementTolerance& tol);

// Options for DiffGraphs.
struct GraphDiffOptions {
  MeasurementTolerance tolerance;
  // Compare pose estimates (false: only the set of pose ids).
  bool compare_poses = true;
  // Compare measurements in order (false: as multisets, matched greedily one-to-one).
  bool ordered_measurements = true;
  // Compare weights and known_inlier flags.
  bool compare_annotations = true;
  // Compare graph.fixed, graph.planar and graph.key_format.
  bool compare_metadata = true;

  bool IsValid(std::string* why) const;  // the tolerance must be valid
};

// Empty when the graphs are equal under `options`; otherwise the first difference found (or why
// the options are invalid).
std::string DiffGraphs(const PoseGraph& a, const PoseGraph& b,
                       const GraphDiffOptions& options = {});

}  // namespace chorus
