// EvaluateBase (cent.h): the Cent row of a run with a base station, from what `chorus base`
// left in DIR/base (summary.json, graph_keyframes.g2o, robot<K>.tum, trajectory_snapshots.jsonl,
// graph.g2o). Formats: apps/chorus/base/base_outputs.h.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "chorus/eval/loop_closures.h"
#include "chorus/eval/report.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "run/cent.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A non-negative count of the base's summary; an absent or ill-typed key is an error naming it.
Status Count(const json& j, const char* key, const std::string& where, size_t* out) {
  if (!j.contains(key) || !j[key].is_number() || j[key].get<double>() < 0)
    return ParseError(where + ": \"" + key + "\" missing or not a count");
  *out = static_cast<size_t>(j[key].get<double>());
  return Status::Ok();
}
Status Number(const json& j, const char* key, const std::string& where, double* out) {
  if (!j.contains(key) || !j[key].is_number())
    return ParseError(where + ": \"" + key + "\" missing or not a number");
  *out = j[key].get<double>();
  return Status::Ok();
}

}  // namespace

Status EvaluateBase(const std::string& base_dir, int robots, uint32_t base_id,
                    const eval::TeamTrajectory& gt, double end_s, const std::string& run_dir,
                    eval::RunReport* r, nlohmann::json* base_summary) {
  eval::SystemRow& c = r->cent;
  c.system = "cent";
  c.source = "base_station";
  c.robots = static_cast<size_t>(robots);
  c.ate_m = eval::kNotMeasured;
  c.inlier_fraction = eval::kNotMeasured;
  const std::string summary_path = (fs::path(base_dir) / "summary.json").string();
  std::ifstream in(summary_path);
  if (!in) {
    c.label = "base station (chorus base, roster id " + std::to_string(base_id) +
              "): wrote no summary.json; no Cent figures";
    r->notes.push_back("the base station wrote no " + summary_path + " (see base.txt)");
    *base_summary = nullptr;
    return Status::Ok();
  }
  json s = json::parse(in, nullptr, false);
  if (s.is_discarded() || !s.is_object()) return ParseError(summary_path + ": not a JSON object");
  *base_summary = s;
  CHORUS_RETURN_IF_ERROR(Count(s, "bow_matches", summary_path, &c.bow_matches));
  CHORUS_RETURN_IF_ERROR(Count(s, "loops", summary_path, &c.loops));
  CHORUS_RETURN_IF_ERROR(Count(s, "poses", summary_path, &c.poses));
  CHORUS_RETURN_IF_ERROR(Count(s, "backlog_at_end", summary_path, &c.backlog_at_end));
  CHORUS_RETURN_IF_ERROR(Count(s, "solves", summary_path, &c.optimization.count));
  size_t iterations_max = 0;
  CHORUS_RETURN_IF_ERROR(Count(s, "iterations_max", summary_path, &iterations_max));
  c.optimization.iterations_max = static_cast<int>(iterations_max);
  CHORUS_RETURN_IF_ERROR(
      Number(s, "iterations_median", summary_path, &c.optimization.iterations_median));
  CHORUS_RETURN_IF_ERROR(Number(s, "opt_time_max_s", summary_path, &c.optimization.time_max_s));
  CHORUS_RETURN_IF_ERROR(Number(s, "opt_time_avg_s", summary_path, &c.optimization.time_avg_s));
  const std::string stop = s.value("stop_reason", std::string("?"));
  std::set<RobotId> global;
  if (!s.contains("in_global_frame") || !s["in_global_frame"].is_array())
    return ParseError(summary_path + ": \"in_global_frame\" missing or not a list");
  for (const json& id : s["in_global_frame"]) {
    if (!id.is_number_unsigned() || id.get<uint64_t>() >= static_cast<uint64_t>(robots))
      return ParseError(summary_path + ": \"in_global_frame\" holds " + id.dump() +
                        ", not a robot of the team");
    global.insert(RobotId(id.get<uint32_t>()));
  }
  c.robots_in_global_frame = global.size();
  c.label = "base station (chorus base process, roster id " + std::to_string(base_id) +
            "): every robot's keyframes over comms (base/keyframe), central place recognition, "
            "verification and coarsening, GNC + LM solves with the back-end's GNC and "
            "frame-init settings; ATE over its keyframe trajectories of the robots in its "
            "global frame, SE(3)-aligned; iterations are LM iterations per solve; stopped: " +
            stop;
  if (stop != "done")
    r->notes.push_back("base station stop_reason " + stop +
                       " (done = every stream complete and idle; stopped = SIGTERM from the run "
                       "at its end): its figures are as far as it got");
  size_t mission_keyframes = 0;
  for (const auto& [robot, samples] : gt.robots) mission_keyframes += samples.size();
  if (!s.value("streams_complete", false))
    r->notes.push_back("base station: received " + std::to_string(s.value("keyframes", 0)) +
                       " of the mission's " + std::to_string(mission_keyframes) +
                       " keyframes (not every stream complete: base/keyframe messages still "
                       "queued when a robot process ended never arrived)");
  {  // Per robot: keyframes at the base of the mission's, and what the robot says the base
     // never acknowledged (its summary.json base_keyframes_unacked, base_drain).
    std::string per_robot;
    const json by_robot = s.value("keyframes_by_robot", json::object());
    for (const auto& [robot, samples] : gt.robots) {
      const std::string id = std::to_string(robot.value());
      per_robot += (per_robot.empty() ? "" : "; ") + std::string("robot ") + id + " " +
                   std::to_string(by_robot.value(id, 0)) + "/" + std::to_string(samples.size());
      std::ifstream rs(fs::path(run_dir) / "robots" / ("robot" + id) / "summary.json");
      const json j = rs ? json::parse(rs, nullptr, false) : json();
      if (j.is_object() && j.contains("base_keyframes_unacked"))
        per_robot += " (robot: " + std::to_string(j.value("base_keyframes_unacked", 0)) +
                     " never acknowledged, wait " + j.value("base_drain", std::string("?")) + ")";
    }
    r->notes.push_back("base station keyframes received per robot: " + per_robot);
  }
  if (s.value("pending_keyframes_at_end", 0) > 0)
    r->notes.push_back("base station: " + std::to_string(s.value("pending_keyframes_at_end", 0)) +
                       " received keyframes had not been through place recognition at the end");
  if (s.value("rejected_messages", 0) > 0)
    r->notes.push_back("base station rejected " + std::to_string(s.value("rejected_messages", 0)) +
                       " messages (last: " + s.value("last_rejection", std::string()) + ")");

  // Inlier fraction: the base's keyframe-level loop closures against the ground truth.
  const std::string kf_graph = (fs::path(base_dir) / "graph_keyframes.g2o").string();
  if (fs::exists(kf_graph)) {
    G2oReadOptions ro;
    ro.allow_undeclared_vertices = true;
    auto g = ReadG2o(kf_graph, ro);
    if (!g.ok()) return g.status();
    auto cls = eval::ClassifyLoopClosures(*g, gt);
    if (cls.ok())
      c.inlier_fraction = cls->InlierFraction();
    else
      r->notes.push_back("cent loop-closure classification: " + cls.status().ToString());
  } else {
    r->notes.push_back("the base station wrote no graph_keyframes.g2o: no Cent inlier fraction");
  }

  // Trajectories and ATE of the robots in the base's global frame.
  std::error_code ec;
  fs::create_directories(fs::path(run_dir) / "trajectories" / "cent", ec);
  eval::TeamTrajectory est;
  est.source = base_dir;
  est.has_timestamps = true;
  for (int k = 0; k < robots; ++k) {
    const std::string name = "robot" + std::to_string(k) + ".tum";
    const fs::path tum = fs::path(base_dir) / name;
    if (!fs::exists(tum)) continue;  // no keyframe of this robot reached the base
    auto t = ReadTum(tum.string());
    if (!t.ok()) return t.status();
    CHORUS_RETURN_IF_ERROR(
        WriteTum(*t, (fs::path(run_dir) / "trajectories" / "cent" / name).string()));
    if (global.count(RobotId(k)))
      est.robots[RobotId(k)] = eval::FromTrajectory(*t, RobotId(k)).robots[RobotId(k)];
  }
  if (fs::exists(fs::path(base_dir) / "graph.g2o"))
    fs::copy_file(fs::path(base_dir) / "graph.g2o", fs::path(run_dir) / "graph_cent.g2o",
                  fs::copy_options::overwrite_existing, ec);
  eval::AteOptions ate_o;
  ate_o.association.require_all_robots = false;
  ate_o.per_robot_alignment = false;
  size_t final_pairs = 0;
  if (!est.robots.empty()) {
    auto ate = eval::ComputeAte(est, gt, ate_o);
    if (ate.ok()) {
      c.ate_m = ate->team.rmse;
      final_pairs = ate->num_pairs;
    } else {
      r->notes.push_back("cent ATE: " + ate.status().ToString());
    }
  }

  // ATE over time from the base's snapshots (coarse nodes at anchor keyframe times), then the
  // final estimate.
  auto snaps = eval::ReadTeamSnapshots((fs::path(base_dir) / "trajectory_snapshots.jsonl").string());
  if (!snaps.ok()) return snaps.status();
  std::set<double> times;
  for (const auto& [robot, list] : *snaps)
    for (const auto& snap : list) times.insert(snap.mission_t_s);
  r->cent_ate = eval::SnapshotAteOverTime(*snaps, gt, {times.begin(), times.end()},
                                          static_cast<size_t>(robots), ate_o);
  if (std::isfinite(c.ate_m)) {
    const double t = std::max(end_s, r->cent_ate.empty() ? 0.0 : r->cent_ate.back().t_s);
    r->cent_ate.push_back({t, c.ate_m, est.robots.size(), static_cast<size_t>(robots),
                           final_pairs});
  }
  return Status::Ok();
}

}  // namespace chorus::app
