#pragma once
// Evaluation of a finished `chorus run`: reads what the robot processes left (summary.json,
// log.jsonl, trajectory_snapshots.jsonl, trajectory.tum, graph.g2o), solves the union of their
// final graphs centrally (the `cent` column), and writes the report folder:
//   DIR/summary.json              eval::RunReport as JSON (+ "robots": per-robot outcome)
//   DIR/graph.g2o                 the merged final graph at the distributed estimate
//   DIR/graph_cent.g2o            the centralized solution of the same graph
//   DIR/trajectories/{gt,dist,cent}/robot<K>.tum
//   DIR/plots/*.png               (scripts/plot_run.py; absent without matplotlib)
//   DIR/report.md, DIR/report.html

#include <string>

#include "chorus/common/status.h"
#include "chorus/eval/run_report.h"
#include "chorus/graph/pose_graph.h"
#include "run/experiment.h"
#include "run/team.h"

namespace chorus::app {

// Ground truth of the mission (pose-graph: gt/robot<K>.tum; keyframes: robot<K>/gt_keyframes.tum).
Result<eval::TeamTrajectory> LoadGroundTruth(const std::string& mission_dir, int robots,
                                             bool keyframes);

// Builds the report and writes DIR/summary.json, graphs and trajectories (not the plots).
Result<eval::RunReport> EvaluateRun(const ExperimentOptions& options, const TeamLayout& layout,
                                    const TeamOutcome& outcome, std::ostream& progress);

// Runs the plot script on DIR (plots into DIR/plots) and writes report.md / report.html from
// DIR/summary.json. A missing plotting library is a note in the report, not an error.
// `plot_script` empty: $CHORUS_PLOT_SCRIPT, else the source tree's scripts/plot_run.py.
Status RenderReport(const std::string& dir, const std::string& plot_script);

}  // namespace chorus::app
