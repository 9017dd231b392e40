#include "run/cent_base.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <ostream>

#include <nlohmann/json.hpp>

#include "chorus/distributed/options.h"
#include "chorus/eval/ate.h"
#include "chorus/eval/report.h"
#include "robot/robot_comms.h"
#include "run/base_reach.h"
#include "run/cent.h"

namespace chorus::app {

namespace fs = std::filesystem;
using nlohmann::json;

eval::AteOptions TeamAteOptions() {
  eval::AteOptions o;
  o.association.require_all_robots = false;
  o.per_robot_alignment = false;
  return o;
}

Result<json> EvaluateCentAtBase(const ExperimentOptions& o, const std::string& mission_dir,
                                const PoseGraph& mission, int robots,
                                const eval::TeamTrajectory& gt, double mission_end_s,
                                double random_duration_s, const eval::TeamTrajectory* dist_est,
                                std::ostream& progress) {
  comms::ScenarioOptions so;
  if (!comms::ParseScenarioKind(o.scenario, &so.kind) || so.kind == comms::ScenarioKind::kScripted)
    return InvalidArgument("cent_base: scenario '" + o.scenario + "' is not full, random, "
                           "distance or base");
  const bool positional =
      so.kind == comms::ScenarioKind::kDistance || so.kind == comms::ScenarioKind::kBase;
  // The base station is one more node, placed at the origin; in range like a robot under
  // Distance and Base, never down under Random (the paper applies the scenario to it only
  // optionally).
  const RobotId base(static_cast<uint32_t>(robots));
  so.seed = o.seed;
  so.range_m = o.range_m;
  so.random_count = o.random_count;
  so.random_duration_s = random_duration_s;
  so.mission_duration_s = std::max(mission_end_s, random_duration_s);
  so.base_stations = {base};
  so.apply_to_base = positional;
  std::string why;
  if (!so.IsValid(&why)) return InvalidArgument("cent_base: scenario: " + why);
  comms::ConnectivityScenario scenario(so);
  if (positional) {
    auto samples = ReadPositionsCsv((fs::path(mission_dir) / "positions.csv").string());
    if (!samples.ok()) return samples.status();
    for (const PositionSample& s : *samples)
      scenario.SetPosition(s.robot, static_cast<int64_t>(std::llround(s.t_s * 1e9)), s.p);
  }
  std::vector<RobotId> team;
  for (int k = 0; k < robots; ++k) team.push_back(RobotId(k));
  const std::map<RobotId, double> reach = BaseReach(scenario, base, team, mission_end_s, 1.0);

  json block;
  block["model"] =
      "centralized solve of what a base station at the origin receives under the run's "
      "scenario: a robot's data while it is in the base's connected component (in range, or "
      "through robots in range of one another), a loop closure through either robot; delivery "
      "immediate while connected";
  block["scenario"] = o.scenario;
  if (positional) block["range_m"] = o.range_m;
  bool all = true;
  json reached = json::object();
  for (const auto& [r, until] : reach) {
    json e;
    e["all"] = until == kReachedAll;
    if (until != kReachedAll) e["until_s"] = std::isfinite(until) ? json(until) : json(nullptr);
    all = all && until == kReachedAll;
    reached[std::to_string(r.value())] = e;
  }
  block["reached"] = reached;
  block["same_as_cent"] = all;
  if (all) return block;  // the base has every robot's graph: the union graph, i.e. `cent`

  auto det = ReadDetectionTimes((fs::path(mission_dir) / "loop_closures.csv").string(), mission);
  if (!det.ok()) return det.status();
  const std::map<GlobalPoseId, int64_t> pose_t = PoseTimes(gt);
  const PoseGraph prefix = ReachedPrefix(mission, pose_t, *det, reach);
  const size_t loops = prefix.NumLoopClosures();
  block["poses"] = prefix.poses.size();
  block["loops"] = loops;
  if (prefix.poses.size() < 3) {
    block["ate_m"] = nullptr;
    block["robots_in_global_frame"] = 0;
    return block;
  }
  auto c = SolveCentral(prefix, distributed::CentralizedEquivalent(o.backend));
  if (!c.ok()) return Status(c.status().code(), "cent_base solve: " + c.status().message());
  block["time_s"] = c->time_s;
  block["robots_in_global_frame"] = c->aligned.size();
  auto ate = CentralAte(*c, gt, nullptr);
  block["ate_m"] = ate.ok() && ate->num_pairs >= 3 ? json(ate->team.rmse) : json(nullptr);
  if (ate.ok()) block["ate_pairs"] = ate->num_pairs;
  if (dist_est) {
    // Both systems on the same poses: those the base holds of its aligned robots, and Dist too.
    eval::TeamTrajectory d, b;
    d.has_timestamps = b.has_timestamps = false;
    for (const auto& [robot, samples] : dist_est->robots) {
      if (!c->aligned.count(robot)) continue;
      for (const eval::TrajectorySample& x : samples) {
        const GlobalPoseId id(robot, x.id);
        if (!c->result.graph.HasPose(id)) continue;
        d.robots[robot].push_back({x.id, kNoTimestamp, x.T_world_body});
        b.robots[robot].push_back({x.id, kNoTimestamp, c->result.graph.pose(id)});
      }
    }
    eval::AteOptions ao = TeamAteOptions();
    ao.association.type = eval::AssociationType::kId;
    auto da = eval::ComputeAte(d, gt, ao);
    auto ba = eval::ComputeAte(b, gt, ao);
    const bool both = da.ok() && ba.ok() && da->num_pairs >= 3;
    block["poses_compared"] = both ? da->num_pairs : 0;
    block["dist_ate_on_base_poses_m"] = both ? json(da->team.rmse) : json(nullptr);
    block["cent_ate_on_those_poses_m"] = both ? json(ba->team.rmse) : json(nullptr);
  }
  progress << "run: cent at a base station under the scenario: " << prefix.poses.size()
           << " poses, " << loops << " loop closures, " << c->aligned.size()
           << " robots aligned, ATE "
           << (ate.ok() ? eval::FormatFixed(ate->team.rmse, 3) + " m" : ate.status().ToString())
           << std::endl;
  return block;
}

json DistOnCentRobots(const eval::TeamTrajectory& dist_est, const std::set<RobotId>& cent_aligned,
                      const eval::TeamTrajectory& gt) {
  eval::TeamTrajectory est = dist_est;
  json left_out = json::array(), kept = json::array();
  for (auto it = est.robots.begin(); it != est.robots.end();) {
    if (cent_aligned.count(it->first)) {
      kept.push_back(it->first.value());
      ++it;
    } else {
      left_out.push_back(it->first.value());
      it = est.robots.erase(it);
    }
  }
  json block{{"robots", kept}, {"left_out", left_out}, {"ate_m", nullptr}};
  if (est.robots.empty()) return block;
  auto ate = eval::ComputeAte(est, gt, TeamAteOptions());
  if (ate.ok()) block["ate_m"] = ate->team.rmse;
  return block;
}

std::string DistOnCentNote(const json& block) {
  std::string out = "dist over the robots cent aligns (dist_on_cent_robots in summary.json): ";
  out += block["ate_m"].is_number() ? "ATE " + eval::FormatFixed(block["ate_m"].get<double>(), 3) + " m"
                                    : std::string("no ATE");
  out += "; left out, in Dist's global frame but not aligned by Cent:";
  for (const json& r : block["left_out"]) out.append(" ").append(std::to_string(r.get<uint32_t>()));
  return out;
}

json WithCentFigures(const json& block, const json& cent) {
  json out = block;
  if (!block.value("same_as_cent", false) || !cent.is_object()) return out;
  for (const char* key : {"ate_m", "robots_in_global_frame", "poses", "loops"})
    if (cent.contains(key)) out[key] = cent[key];
  return out;
}

std::string CentAtBaseNote(const json& block) {
  std::string s = "cent at a base station at the origin under the scenario (cent_base in "
                  "summary.json): ";
  if (block.value("same_as_cent", false))
    return s + "every robot reaches the base by the end, so it is cent";
  std::string partial;
  for (const auto& [robot, e] : block["reached"].items())
    if (!e.value("all", false))
      partial += " " + robot + (e["until_s"].is_number()
                                    ? " until " + eval::FormatFixed(e["until_s"].get<double>(), 0) + " s"
                                    : " never");
  s += "data of robot" + partial + "; ";
  if (block.contains("ate_m") && block["ate_m"].is_number())
    s += "ATE " + eval::FormatFixed(block["ate_m"].get<double>(), 3) + " m over " +
         std::to_string(block.value("robots_in_global_frame", 0)) + " robots in its frame";
  else
    s += "no ATE (fewer than 3 aligned poses)";
  return s;
}

}  // namespace chorus::app
