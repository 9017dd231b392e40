#pragma once
// Kimera-Multi / dpgo_ros per-robot measurement files (robotK/measurements.csv):
//
//   robot_src,pose_src,robot_dst,pose_dst,qx,qy,qz,qw,tx,ty,tz,kappa,tau,is_known_inlier,weight
//
// One row per relative-pose measurement T_src_dst. information = diag(tau I3, 2 kappa I3) in the
// [t; rot] order; is_known_inlier -> Measurement::known_inlier; weight -> Measurement::weight.
// The files hold no poses: every referenced pose gets an initial guess by chaining (odometry
// first). In a directory, each inter-robot edge is listed in both robots' files; reading merges
// the files and keeps one copy of each (see ReadKimeraCsv). Every read error names file and line.

#include <iosfwd>
#include <string>

#include "chorus/common/status.h"
#include "chorus/graph/compare.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct KimeraCsvReadOptions {
  // Two rows from different files are one edge when SameConstraint holds within this tolerance
  // (same endpoints and measurement, or reversed endpoints and inverse measurement). Copies are
  // matched one-to-one, so a graph with two equal edges between the same poses survives a round
  // trip. Copies that match but disagree on known_inlier or weight (beyond weight_abs) are an
  // error naming both rows.
  MeasurementTolerance duplicate_tolerance;
  // Require the first line to be the column header (false: a header is still accepted).
  bool require_header = true;

  bool IsValid(std::string* why) const;
};

struct KimeraCsvWriteOptions {
  // Information matrices that are not diag(tau I3, 2 kappa I3) cannot be written exactly. false:
  // WriteKimeraCsv* fails naming the measurement. true: write tau = trace(I_tt) / 3 and
  // kappa = trace(I_rr) / 6 (lossy).
  bool project_information = false;
  // The format has no pose lines: a pose without any measurement cannot be written. false: fail
  // naming the pose. true: drop it (logged at warn level).
  bool drop_isolated_poses = false;

  bool IsValid(std::string* why) const;  // every setting is valid
};

// `path` is one measurements.csv file or a directory holding robot<K>/measurements.csv
// (K = 0, 1, ...; at least one). Files are read in robot order.
Result<PoseGraph> ReadKimeraCsv(const std::string& path, const KimeraCsvReadOptions& options = {});
// One file from a stream; `source` names it in error messages.
Result<PoseGraph> ParseKimeraCsv(std::istream& in, const std::string& source,
                                 const KimeraCsvReadOptions& options = {});

// All measurements, once each, in one file (header + rows).
Status WriteKimeraCsvFile(const PoseGraph& graph, const std::string& path,
                          const KimeraCsvWriteOptions& options = {});
Status WriteKimeraCsv(const PoseGraph& graph, std::ostream& out,
                      const KimeraCsvWriteOptions& options = {});
// The per-robot layout: dir/robot<K>/measurements.csv for every robot K of the graph, each with
// every measurement touching K (so each inter-robot edge is in both robots' files). Reading the
// directory back gives the same measurements in the same order (when the graph lists each
// robot's measurements before those of higher robots) and the same chained poses.
Status WriteKimeraCsvDirectory(const PoseGraph& graph, const std::string& dir,
                               const KimeraCsvWriteOptions& options = {});

// information = diag(tau I3, 2 kappa I3) and the inverse (false if not of that form within a
// relative 1e-9, with `why` saying which entry).
Matrix6d KimeraInformation(double kappa, double tau);
bool KimeraWeightsFromInformation(const Matrix6d& info, double* kappa, double* tau,
                                  std::string* why);

}  // namespace chorus
