#pragma once
// One entry point for every pose-graph format Chorus reads and writes.
//
// Reading (kAuto) picks the format from the path:
//   file  *.g2o -> g2o;  *.graph, *.toro -> TORO;  *.csv -> one Kimera CSV file;
//         any other name -> sniffed from the first non-comment line (g2o tags, TORO tags, or the
//         Kimera CSV header).
//   dir   robot<K>/measurements.csv -> Kimera CSV directory;
//         <N>.g2o or robot_<c>.g2o files -> per-robot g2o directory;
//         poses.txt + edges.txt -> Vertigo ground truth (see vertigo.h).
// Anything else is a NotFound/InvalidArgument error that says what was looked for.
//
// Writing (kAuto) picks the format from the extension: *.g2o -> g2o (Symbol keys when the graph
// has a robot other than 0, 2D when planar), *.graph / *.toro -> TORO, *.csv -> one Kimera CSV
// file. Directories need an explicit format (kKimeraCsvDirectory or kG2oDirectory).

#include <string>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

enum class GraphFormat {
  kAuto,                // detect (reading) / from the extension (writing)
  kG2o,                 // one g2o file
  kToro,                // one TORO file
  kKimeraCsv,           // one Kimera CSV file
  kKimeraCsvDirectory,  // robot<K>/measurements.csv
  kG2oDirectory,        // one g2o file per robot
  kVertigoGroundTruth,  // poses.txt + edges.txt (read only)
};
// "auto", "g2o", "toro", "kimera-csv", "kimera-csv-dir", "g2o-dir", "vertigo-gt".
const char* ToString(GraphFormat format);
bool FromString(const std::string& name, GraphFormat* format);

// The format ReadPoseGraph(path) would use (never kAuto), or why none matches.
Result<GraphFormat> DetectGraphFormat(const std::string& path);

Result<PoseGraph> ReadPoseGraph(const std::string& path);
Result<PoseGraph> ReadPoseGraph(const std::string& path, GraphFormat format);

Status WritePoseGraph(const PoseGraph& graph, const std::string& path);
Status WritePoseGraph(const PoseGraph& graph, const std::string& path, GraphFormat format);

}  // namespace chorus
