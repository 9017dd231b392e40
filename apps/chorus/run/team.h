#pragma once
// The team of one `chorus run`: generates the mission (`chorus simulate`), writes the roster,
// team key and one `chorus robot` config per robot, starts one robot process per robot on
// loopback, kills and restarts processes at the experiment's mission times, prints progress,
// and stops the team at the end.
//
// Layout of the run folder DIR:
//   DIR/mission/                 chorus simulate -o (graph.g2o, gt/, positions.csv, ...)
//   DIR/setup/                   roster.yaml, team.key, robot<K>.yaml
//   DIR/robots/robot<K>/         each robot's output_dir (log.jsonl, summary.json, ...)
//   DIR/robots/robot<K>.txt      its stdout/stderr
//   DIR/setup/base.yaml          with a base station (ExperimentOptions::RunsBase): its config
//   DIR/base/                    the base station's output_dir (summary.json, robot<K>.tum, ...)
//   DIR/base.txt                 its stdout/stderr

#include <iosfwd>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "run/experiment.h"
#include "run/process.h"

namespace chorus::app {

struct TeamLayout {
  std::string dir, mission_dir, setup_dir, robots_dir;
  int robots = 0;
  bool keyframes = false;
  double mission_end_s = 0.0;  // every robot finished its path (mission time)
  // Random scenario: the disconnection length the robots use (see PrepareTeam).
  double random_duration_s = 0.0;
  std::vector<std::string> notes;  // for the report
  std::vector<std::string> configs, output_dirs, stdout_logs;
  // The base station (`chorus base`): roster id = robots (the first id after the team), its
  // config, output_dir and stdout log. Empty paths: no base station.
  bool base = false;
  uint32_t base_id = 0;
  std::string base_config, base_output_dir, base_stdout_log;
};

// Generates the mission and the configs. `robots` is the mission's team size once generated.
// Random scenario: when random_count disconnections of random_duration_s do not fit in half the
// mission, their length is scaled to the paper's share (3 x 90 s of a ~1800 s mission: 15% of the
// mission in total) and a note says so.
Status PrepareTeam(const ExperimentOptions& options, const std::string& self_exe,
                   const std::string& dir, TeamLayout* layout);

struct RobotOutcome {
  int launches = 0;
  bool killed = false;      // by the experiment (SIGKILL) and not restarted after
  ExitInfo last_exit;       // how its last process ended
  bool stopped_by_run = false;  // still running at the end: the run stopped it
};

// The base station process: started with the team, never killed or restarted by the
// experiment's faults; it stops by itself (every stream complete + its settle time) or gets
// SIGTERM from the runner at the end (mission end + settling, or the team's end).
struct BaseOutcome {
  bool ran = false;
  ExitInfo last_exit;
  bool stopped_by_run = false;  // still running at the end: the run sent SIGTERM
  std::string failure;          // a non-zero exit or a signal the run did not send
};

struct TeamOutcome {
  std::vector<RobotOutcome> robots;
  BaseOutcome base;
  double stopped_at_s = 0.0;  // mission time
  double wall_s = 0.0;
  std::string stop_reason;    // "team_done" | "settling_time" | "max_wall_s" | "robot_failed"
  std::string failure;        // the first unexpected robot exit
};

// Runs the team (and the base station, if any) to its end; progress lines go to `progress`.
// Without a base the run ends when every robot exited (team_done) or at mission end + settling;
// with one, a team that is done waits for the base to finish until mission end + settling, and
// at least min_settle_wall_s after the team's end; then the base gets SIGTERM.
Status RunTeam(const ExperimentOptions& options, const std::string& self_exe,
               const TeamLayout& layout, std::ostream& progress, TeamOutcome* outcome);

}  // namespace chorus::app
