#pragma once
// YAML config of `chorus robot` (one robot process). Every missing or invalid key is reported at
// once; unknown keys are errors. Relative paths are relative to the config file.
//
//   robot_id: 1
//   roster: roster.yaml            # comms roster: ids, addresses, ports, team_key_file
//   mission_dir: mission/          # output of `chorus simulate`
//   output_dir: out/robot1         # store.log, graph.g2o, trajectory.tum, log.jsonl, summary.json
//   replay_speed: 10               # mission seconds per wall-clock second (> 0)
//   start_unix_s: 0                # wall-clock time of mission time 0 shared by the team;
//                                  # 0: the first launch's time (kept in output_dir/mission_start)
//   max_wall_s: 600                # give up (exit 1) after this long
//   log_level: info
//   node: {resend_period_s: 2, checkpoint_period_s: 5, state_period_s: 0.5, settle_s: 3}
//   store: {sync_odometry: false, sync_loop_closures: true, ...}
//   backend: {...}                 # distributed back-end options (as `chorus dpgo --config`)

#include <string>

#include "chorus/common/status.h"
#include "chorus/robot/node.h"

namespace chorus::app {

struct RobotConfig {
  uint32_t robot_id = 0;
  std::string roster;
  std::string mission_dir;
  std::string output_dir;
  double replay_speed = 1.0;
  double start_unix_s = 0.0;
  double max_wall_s = 3600.0;
  std::string log_level = "info";
  robot::NodeOptions node;
  robot::StoreOptions store;
};

Status LoadRobotConfig(const std::string& path, RobotConfig* config);
// A complete config with every key at its value (what --print-config shows).
std::string RobotConfigToYaml(const RobotConfig& config);

}  // namespace chorus::app
