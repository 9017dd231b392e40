#pragma once
// YAML config of `chorus base` (the centralized base station process). Every missing or invalid
// key is reported at once; unknown keys are errors; relative paths are relative to the config
// file. `chorus base --print-config` prints every key with its default and a comment:
//
//   base_id: 3                  # the base station's id in the roster
//   roster: roster.yaml         # the team's roster (with an entry for base_id)
//   mission_dir: mission/       # vocabulary, team, mission length, positions (no keyframes)
//   output_dir: out/base        # graph.g2o, robotK.tum, robotK_coarse.tum, log.jsonl, ...
//   team_config: robot0.yaml    # a `chorus robot` config of the team: frontend/backend/comms
//   replay_speed: 10            # mission seconds per wall-clock second
//   solve_period_s: 10          # a centralized solve this often (mission s)
//
// The contract with `chorus run` is /work/notes/G4-base-contract.md.

#include <cstdint>
#include <string>

#include "chorus/common/status.h"
#include "chorus/robot/base_station.h"
#include "robot/robot_config.h"

namespace chorus::app {

struct BaseConfig {
  uint32_t base_id = 0;
  std::string roster;
  std::string mission_dir;
  std::string output_dir;
  // A `chorus robot` config of the team whose frontend:, backend: and comms: blocks this base
  // uses (the same parameters and links as the distributed system); "" = defaults.
  std::string team_config;
  double replay_speed = 1.0;
  double start_unix_s = 0.0;
  double max_wall_s = 3600.0;
  double snapshot_period_s = 5.0;
  // After every stream is complete and the base is idle, keep serving this long (wall s).
  double settle_s = 3.0;
  std::string log_level = "info";
  // Base-only settings (solve period, verification rate, solver limits); the front-end,
  // back-end and odometry settings are filled from the team config.
  robot::BaseStationOptions base;
  // The team config as loaded (or the defaults): its comms block drives this process's links.
  RobotConfig team;
};

Status LoadBaseConfig(const std::string& path, BaseConfig* config);
// A complete config with every key at its value (what --print-config shows).
std::string BaseConfigToYaml(const BaseConfig& config);

}  // namespace chorus::app
