#pragma once
// Writing a simulated mission to disk, in the field's formats, and its summary as JSON.
//
// Layout of the output directory:
//   graph.g2o                       noisy graph, gtsam Symbol keys ('a' + robot), FIX on a0
//   kimera/robot<K>/measurements.csv  the same measurements in the Kimera-Multi CSV layout
//   gt/robot<K>.tum                 ground-truth keyframes (global frame); row k = pose k
//   odometry/robot<K>.tum           dead reckoning from the true start (the drift-only baseline)
//   loop_closures.csv               every loop closure with its true kind (the outlier list):
//     measurement_index,robot_from,pose_from,robot_to,pose_to,kind,is_outlier,group,detection_t_s
//     (measurement_index = order of the EDGE lines in graph.g2o, odometry first)
//   positions.csv                   t_s,robot,x_m,y_m,z_m of every robot at a fixed rate
//   world.json                      the street network in the global frame (nodes, segments)
// `chorus eval` reads gt/ and odometry/ (robot<K>.tum naming of chorus/eval/team_trajectory.h).

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "chorus/common/status.h"
#include "chorus/sim/simulator.h"

namespace chorus::sim {

struct MissionWriteOptions {
  // Rate of positions.csv, Hz (> 0).
  double position_rate_hz = 1.0;
  // Also write the Kimera CSV directory.
  bool write_kimera_csv = true;

  bool IsValid(std::string* why) const;
};

Status WriteMission(const Mission& mission, const std::string& dir,
                    const MissionWriteOptions& options = {});

// The summary with units in key names (path_length_m, duration_s, ...).
nlohmann::json ToJson(const SimSummary& summary);
// A readable table: one row per robot and a total row, then the loop-closure counts.
std::string FormatSummaryTable(const SimSummary& summary);

}  // namespace chorus::sim
