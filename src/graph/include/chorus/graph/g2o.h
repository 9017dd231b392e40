#pragma once
// g2o pose-graph files: VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX.
//
// Vertex keys are plain integers (robot 0) or gtsam Symbols (robot letter in the top byte).
// Files with edges only get an initial guess by chaining edges along a spanning tree.
// Every error names the file and line.

#include <iosfwd>
#include <string>

#include "chorus/common/status.h"
#include "chorus/graph/chaining.h"  // InitializeMissingPosesByChaining (was declared here)
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct G2oReadOptions {
  // Edges between consecutive poses of one robot are odometry (known inliers).
  bool consecutive_edges_are_odometry = true;
  // Letter of robot 0 in gtsam Symbol keys.
  char symbol_first_letter = 'a';
  // Edges may refer to vertices the file does not declare even when it declares others (the
  // per-robot files of a multi-robot graph point at other robots' poses). Such poses get an
  // initial guess by chaining. When false, an undeclared endpoint is an error naming the line.
  bool allow_undeclared_vertices = false;

  bool IsValid(std::string* why) const;  // symbol_first_letter must be a letter
};

struct G2oWriteOptions {
  // Key format of the output; kPlain requires every pose to belong to robot 0.
  KeyFormat key_format = KeyFormat::kPlain;
  // Write a 2D graph (VERTEX_SE2/EDGE_SE2). Only valid for planar graphs.
  bool planar = false;
  char symbol_first_letter = 'a';
  // Write FIX lines for graph.fixed.
  bool write_fixed = true;

  bool IsValid(std::string* why) const;  // symbol_first_letter must be a letter
};

Result<PoseGraph> ReadG2o(const std::string& path, const G2oReadOptions& options = {});
// `source` names the stream in error messages.
Result<PoseGraph> ParseG2o(std::istream& in, const std::string& source,
                           const G2oReadOptions& options = {});

// Writes with the graph's own key format and dimension (graph.key_format, graph.planar).
Status WriteG2o(const PoseGraph& graph, const std::string& path);
Status WriteG2o(const PoseGraph& graph, const std::string& path, const G2oWriteOptions& options);
Status WriteG2o(const PoseGraph& graph, std::ostream& out, const G2oWriteOptions& options);

}  // namespace chorus
