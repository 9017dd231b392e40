#pragma once
// The experiment `chorus run` carries out: which mission (a `chorus simulate` preset), how many
// robots, the communication scenario, the replay speed, faults (kill / restart of robot
// processes at mission times) and the options handed to every `chorus robot`.
//
// EXPERIMENT.yaml (every key optional; unknown keys are errors, all reported at once):
//   preset: tunnels            # tunnels | hybrid | outdoor (chorus simulate --preset)
//   robots: 0                  # 0: the preset's (tunnels 8, hybrid 8, outdoor 6)
//   seed: 1                    # mission seed (chorus simulate --seed) and scenario seed
//   path_length_m: -1          # per robot; -1: the preset's
//   duration_s: -1             # mission duration limit; -1: none
//   keyframes: false           # keyframe-level mission (chorus simulate --keyframes)
//   keyframe_spacing_m: -1     # keyframes: one every this many metres; -1: simulate's (0.2)
//   base: false                # keyframes: also run the base station (`chorus base`) as Cent;
//                              # always on for scenario base with keyframes
//   scenario: full             # full | random | distance | base
//   range_m: 75                # distance / base: communication radius
//   random_count: 3            # random: disconnections per robot ...
//   random_duration_s: 90      # ... of this many mission seconds each
//   speed: 20                  # mission seconds per wall-clock second
//   settle_s: -1               # mission seconds after the mission end before the run stops;
//                              # -1: until mission time 3500 s as the paper stops, and at least
//                              # as long as the mission. The team ends the run sooner once
//                              # every robot is done and no round has run for the robots'
//                              # node.settle_s ("team_done").
//   min_settle_wall_s: 15      # ... but at least this many wall seconds
//   max_wall_s: 1800           # hard limit of the whole run
//   kills: ["1@300"]           # SIGKILL robot 1 at mission time 300 s
//   restarts: ["1@400"]        # start robot 1 again (from its store) at 400 s
//   cent_solves: 8             # centralized solves over time for the Cent ATE curve (>= 1)
//   backend: {...}             # distributed back-end options (chorus dpgo --print-config)
//   robot: {...}               # further keys copied into every robot config (node, store, ...)

#include <cstdint>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/distributed/options.h"

namespace chorus::app {

struct ProcessEvent {
  uint32_t robot = 0;
  double mission_t_s = 0.0;
};
// "ROBOT@SECONDS".
Status ParseProcessEvent(const std::string& text, ProcessEvent* event);

// The paper's experiments stop at mission time 3500 s (the default settling time reaches it).
constexpr double kPaperStopS = 3500.0;

struct ExperimentOptions {
  // Mission (chorus simulate).
  std::string preset = "tunnels";
  int robots = 0;  // 0: the preset's
  uint64_t seed = 1;
  double path_length_m = -1.0;  // -1: the preset's
  double duration_s = -1.0;     // -1: no limit
  bool keyframes = false;
  double keyframe_spacing_m = -1.0;  // -1: chorus simulate's default
  // Run a `chorus base` process (keyframe missions only); see RunsBase().
  bool base = false;
  // Communication scenario (the paper's Section V-A).
  std::string scenario = "full";
  double range_m = 75.0;
  int random_count = 3;
  double random_duration_s = 90.0;
  // Replay and stopping.
  double speed = 20.0;
  double settle_s = -1.0;  // -1: max(the mission's duration, kPaperStopS - the mission's)
  double min_settle_wall_s = 15.0;
  double max_wall_s = 1800.0;
  // Process faults at mission times (scaled by speed).
  std::vector<ProcessEvent> kills, restarts;
  // Evaluation: centralized solves over time (the last one is the final graph).
  int cent_solves = 8;
  // Back-end options (validated here; handed to every robot as its `backend:` block) and their
  // YAML text (empty: the defaults).
  distributed::BackendOptions backend;
  std::string backend_yaml;
  // Extra YAML keys for every robot config (a mapping as text; empty: none).
  std::string robot_yaml;

  bool IsValid(std::string* why) const;
  // Whether the run starts a base station: keyframe missions with `base` or scenario base.
  bool RunsBase() const { return keyframes && (base || scenario == "base"); }
};

// Starts from `options` (e.g. a preset's), then applies the file.
Status LoadExperiment(const std::string& path, ExperimentOptions* options);
// The effective experiment as YAML (written to DIR/experiment.yaml).
std::string ExperimentToYaml(const ExperimentOptions& options);

}  // namespace chorus::app
