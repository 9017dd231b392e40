// `chorus cent-base DIR`: adds (or replaces) the `cent_base` block of an existing pose-graph
// `chorus run` folder's summary.json: the centralized solve of what a base station at the
// origin would have received under the run's scenario, and the `dist_on_cent_robots` block:
// Dist's ATE over the robots Cent aligns (run/cent_base.h; Cent's union-graph solve is run again
// on DIR/graph.g2o for its aligned robots). For runs made before `chorus run` wrote them.
//
//   chorus cent-base out/run
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "chorus/distributed/options.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "command.h"
#include "run/cent.h"
#include "run/cent_base.h"
#include "run/evaluate.h"
#include "run/experiment.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Status AddCentAtBase(const std::string& dir) {
  const std::string summary_path = (fs::path(dir) / "summary.json").string();
  std::ifstream in(summary_path);
  if (!in) return NotFound(summary_path + ": cannot open (not a chorus run folder?)");
  json summary = json::parse(in, nullptr, false);
  if (summary.is_discarded() || !summary.is_object())
    return ParseError(summary_path + ": not a JSON object");
  ExperimentOptions o;
  CHORUS_RETURN_IF_ERROR(LoadExperiment((fs::path(dir) / "experiment.yaml").string(), &o));
  if (o.keyframes)
    return InvalidArgument(dir + ": a keyframe run; its Cent under the scenario is the base "
                                 "station process (chorus run --base)");
  const std::string mission_dir = (fs::path(dir) / "mission").string();
  auto gt = LoadGroundTruth(mission_dir, 0, false);
  if (!gt.ok()) return gt.status();
  auto mission = ReadG2o((fs::path(mission_dir) / "graph.g2o").string());
  if (!mission.ok()) return mission.status();
  double end_s = 0.0;
  for (const auto& [robot, samples] : gt->robots)
    if (!samples.empty()) end_s = std::max(end_s, 1e-9 * static_cast<double>(samples.back().t_ns));
  // Dist: the trajectories of the robots in its global frame, as the run evaluated them.
  eval::TeamTrajectory dist_est;
  dist_est.source = dir;
  dist_est.has_timestamps = true;
  const json robots = summary.contains("robots") && summary["robots"].is_array() ? summary["robots"] : json::array();
  for (const json& r : robots) {
    if (!r.is_object()) return ParseError(summary_path + ": robots: an entry is not an object");
    if (!r.value("in_global_frame", false)) continue;
    const uint32_t k = r.value("robot", 0u);
    auto t = ReadTum((fs::path(dir) / "trajectories" / "dist" / ("robot" + std::to_string(k) + ".tum")).string());
    if (!t.ok()) return t.status();
    dist_est.robots[RobotId(k)] = eval::FromTrajectory(*t, RobotId(k)).robots[RobotId(k)];
  }
  auto block = EvaluateCentAtBase(o, mission_dir, *mission, static_cast<int>(gt->robots.size()),
                                  *gt, end_s, o.random_duration_s, &dist_est, std::cout);
  if (!block.ok()) return block.status();
  const json cent = summary.contains("cent") && summary["cent"].is_object() ? summary["cent"] : json::object();
  summary["cent_base"] = WithCentFigures(*block, cent);
  std::cout << CentAtBaseNote(summary["cent_base"]) << std::endl;
  // Dist over the robots Cent aligns: Cent's union-graph solve again (graph.g2o is the union).
  if (cent.value("source", "") == "union_graph") {
    auto merged = ReadG2o((fs::path(dir) / "graph.g2o").string());
    if (!merged.ok()) return merged.status();
    auto c = SolveCentral(*merged, distributed::CentralizedEquivalent(o.backend));
    if (!c.ok()) return c.status();
    summary["dist_on_cent_robots"] = DistOnCentRobots(dist_est, c->aligned, *gt);
    std::cout << DistOnCentNote(summary["dist_on_cent_robots"]) << std::endl;
  }
  const std::string tmp = summary_path + ".tmp";
  {
    std::ofstream out(tmp);
    out << summary.dump(1) << "\n";
    if (!out) return IoError("cannot write " + tmp);
  }
  std::error_code ec;
  fs::rename(tmp, summary_path, ec);
  if (ec) return IoError("cannot replace " + summary_path + ": " + ec.message());
  return Status::Ok();
}

std::function<int()> SetupCentBase(CLI::App& sub) {
  auto dir = std::make_shared<std::string>();
  sub.add_option("dir", *dir, "a pose-graph chorus run folder (summary.json, experiment.yaml, "
                              "mission/)")->required();
  return [dir]() -> int {
    if (Status st = AddCentAtBase(*dir); !st.ok()) return Fail("cent-base", st.ToString());
    std::cout << "wrote the cent_base block of " << (fs::path(*dir) / "summary.json").string()
              << std::endl;
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kCentBase, "cent-base",
                        "Add to a pose-graph run folder the centralized solve of what a base "
                        "station at the origin receives under the run's scenario",
                        SetupCentBase);

}  // namespace
}  // namespace chorus::app
