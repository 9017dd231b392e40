#pragma once
// YAML config of `chorus robot` (one robot process). Every missing or invalid key is reported at
// once; unknown keys are errors. Relative paths are relative to the config file. The full list
// of keys with their defaults and a comment each is what `chorus robot --print-config` prints
// (RobotConfigToYaml); the main ones:
//
//   robot_id: 1
//   roster: roster.yaml            # comms roster: ids, addresses, ports, team_key_file
//   mission_dir: mission/          # output of `chorus simulate` (with --keyframes: keyframe mode)
//   output_dir: out/robot1         # store.log, graph.g2o, trajectory*.tum, log.jsonl, summary.json,
//                                  # trajectory_snapshots.jsonl
//   replay_speed: 10               # mission seconds per wall-clock second (> 0)
//   start_unix_s: 0                # wall-clock time of mission time 0 shared by the team;
//                                  # 0: the first launch's time (kept in output_dir/mission_start)
//   max_wall_s: 600                # give up (exit 1) after this long
//   snapshot_period_s: 5           # mission seconds between trajectory snapshots
//   base_station: -1               # keyframe missions: roster id of the `chorus base` process
//                                  # that receives every keyframe; -1: none
//   node: {resend_period_s: 2, checkpoint_period_s: 5, state_period_s: 0.5, settle_s: 3}
//   store: {sync_odometry: false, sync_loop_closures: true, ...}
//   backend: {...}                 # distributed back-end options (as `chorus dpgo --config`)
//   frontend: {bow_every_n: 3, alpha: 0.5, verification: {...}, coarsening: {distance_m: 2}}
//   budgets: {frontend: 0, backend: 0}        # per-link bytes/s of each module, 0 = unlimited
//   priorities: {backend: 7, equal: false}    # equal: back-end at the keyframe topic's priority
//   comms: {loss: 0.45, scenario: random, random_count: 1, random_duration_s: 30, ...}

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/comms/faults.h"
#include "chorus/common/status.h"
#include "chorus/robot/keyframe_node.h"
#include "chorus/robot/node.h"

namespace chorus::app {

// Link priorities of the back-end topic. The default scheme: back-end 7, robot loop
// closures/acks 5, robot state 4, front-end control 3, BoW 2, keyframes 1. `equal` puts the
// back-end at the front-end keyframe topic's priority (1), so that back-end messages wait
// behind keyframes on a congested link (to measure what the scheme buys).
struct RobotPriorities {
  int backend = 7;
  bool equal = false;
};

// Faults and connectivity applied by this process's transport (comms/faults.h, scenario.h).
// Scenario times are MISSION seconds (the scenario starts at mission time 0 and runs on the
// mission clock, i.e. replay_speed times faster than wall-clock time); fault delays and
// bandwidths are link properties in wall-clock seconds and bytes/s.
struct RobotCommsConfig {
  comms::FaultProfile faults;
  double link_rate_bytes_per_s = 0.0;  // pacing of everything a link sends (0: none)
  std::string scenario = "full";       // full | random | distance | base
  int random_count = 3;                // Random: disconnections per robot
  double random_duration_s = 90.0;     // Random: length of one (mission s)
  double mission_duration_s = 0.0;     // Random: window they fall in (0: the mission's length)
  uint64_t scenario_seed = 1;          // seed of the Random schedule
  double range_m = 75.0;               // Distance / Base: radius, metres
  std::vector<uint32_t> base_stations; // Base: robots that are base stations
  bool apply_to_base = false;          // Random/Distance/Base also apply to base stations
  std::string positions;               // Distance / Base: CSV t_s,robot,x,y,z (mission time);
                                       // "" = mission_dir/positions.csv (ground truth)
};

struct RobotConfig {
  uint32_t robot_id = 0;
  std::string roster;
  std::string mission_dir;
  std::string output_dir;
  double replay_speed = 1.0;
  double start_unix_s = 0.0;
  double max_wall_s = 3600.0;
  double snapshot_period_s = 5.0;
  std::string log_level = "info";
  robot::NodeOptions node;
  robot::StoreOptions store;
  // Keyframe missions: the front-end, its budgets, the intra-robot exclusion distance and the
  // restart hold (node/backend/link settings are copied from `node` at run time).
  robot::KeyframeNodeOptions keyframe;
  RobotPriorities priorities;
  RobotCommsConfig comms;
};

Status LoadRobotConfig(const std::string& path, RobotConfig* config);
// A complete config with every key at its value (what --print-config shows).
std::string RobotConfigToYaml(const RobotConfig& config);

}  // namespace chorus::app
