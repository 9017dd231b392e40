#pragma once
// Multi-robot graphs stored as one g2o file per robot, as in distributed-mapper's blocks-world
// (0.g2o, 1.g2o, ... plus fullGraph.g2o) and Kimera-RPGO's tests (robot_a.g2o, robot_b.g2o).
//
// A per-robot file declares its robot's vertices and lists every edge touching that robot, so an
// inter-robot edge appears in both robots' files and its other endpoint is not declared there.
// Reading merges the files: vertices declared in several files must agree, duplicate edges are
// kept once (matched one-to-one across files, as for Kimera CSV directories), and poses that no
// file declares get an initial guess by chaining. Keys are gtsam Symbols; a file with plain
// integer keys belongs wholly to the robot its name gives (N.g2o: robot N; robot_<c>.g2o:
// robot c - symbol_first_letter).

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/compare.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct G2oDirectoryReadOptions {
  // Edges from different files are one edge when SameConstraint holds within this tolerance;
  // vertices declared in several files must agree within it.
  MeasurementTolerance duplicate_tolerance;
  // Odometry flag and Symbol letter, as for single files.
  bool consecutive_edges_are_odometry = true;
  char symbol_first_letter = 'a';

  bool IsValid(std::string* why) const;
};

// The per-robot files of a directory, in robot order: names "<N>.g2o" (decimal N) or
// "robot_<letter>.g2o". Other files (fullGraph.g2o, ordered.g2o, ...) are not part of the set.
// NotFound when there are none.
Result<std::vector<std::string>> FindPerRobotG2oFiles(const std::string& dir);

Result<PoseGraph> ReadG2oDirectory(const std::string& dir,
                                   const G2oDirectoryReadOptions& options = {});
// Merges the given per-robot files (any names; plain keys then belong to the file's index).
Result<PoseGraph> ReadPerRobotG2oFiles(const std::vector<std::string>& files,
                                       const G2oDirectoryReadOptions& options = {});

// Writes dir/<K>.g2o for every robot K with Symbol keys: K's vertices, every edge touching K,
// and FIX lines for K's fixed poses. 2D when graph.planar.
Status WriteG2oDirectory(const PoseGraph& graph, const std::string& dir);

}  // namespace chorus
