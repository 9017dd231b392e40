#include "run/evaluate.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <tuple>

#include <nlohmann/json.hpp>

#include "chorus/eval/loop_closures.h"
#include "chorus/eval/report.h"
#include "chorus/graph/g2o.h"
#include "chorus/graph/trajectory.h"
#include "run/base_reach.h"
#include "run/cent.h"
#include "run/cent_base.h"

namespace chorus::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

template <typename... Parts>
std::string P(const std::string& dir, const Parts&... parts) {
  fs::path p(dir);
  ((p /= parts), ...);
  return p.string();
}

// One robot's outputs (each may be missing: a killed robot never wrote its end files).
struct RobotFiles {
  json summary;  // null when absent
  eval::RobotLog log;
  std::vector<eval::TrajectorySnapshot> snapshots;
  std::optional<Trajectory> trajectory;
  std::optional<PoseGraph> graph;            // graph.g2o (coarse graph for keyframe missions)
  std::optional<PoseGraph> keyframe_graph;   // graph_keyframes.g2o (keyframe missions)
  std::optional<Trajectory> coarse;          // trajectory_coarse.tum (keyframe missions)
};

Result<std::optional<PoseGraph>> MaybeG2o(const std::string& path) {
  if (!fs::exists(path)) return std::optional<PoseGraph>{};
  G2oReadOptions ro;
  ro.allow_undeclared_vertices = true;
  auto g = ReadG2o(path, ro);
  if (!g.ok()) return g.status();
  return std::optional<PoseGraph>(std::move(g).value());
}

Result<std::optional<Trajectory>> MaybeTum(const std::string& path) {
  if (!fs::exists(path)) return std::optional<Trajectory>{};
  auto t = ReadTum(path);
  if (!t.ok()) return t.status();
  return std::optional<Trajectory>(std::move(t).value());
}

Result<RobotFiles> ReadRobotFiles(const std::string& dir, RobotId robot) {
  RobotFiles f;
  const std::string summary = P(dir, "summary.json");
  if (fs::exists(summary)) {
    std::ifstream in(summary);
    f.summary = json::parse(in, nullptr, false);
    if (f.summary.is_discarded() || !f.summary.is_object())
      return ParseError(summary + ": not a JSON object");
  }
  if (fs::exists(P(dir, "log.jsonl"))) {
    auto log = eval::ReadRobotLog(P(dir, "log.jsonl"), robot);
    if (!log.ok()) return log.status();
    f.log = std::move(log).value();
  }
  f.log.robot = robot;
  auto snaps = eval::ReadSnapshots(P(dir, "trajectory_snapshots.jsonl"));
  if (!snaps.ok()) return snaps.status();
  f.snapshots = std::move(snaps).value();
  auto tum = MaybeTum(P(dir, "trajectory.tum"));
  if (!tum.ok()) return tum.status();
  f.trajectory = std::move(tum).value();
  auto coarse = MaybeTum(P(dir, "trajectory_coarse.tum"));
  if (!coarse.ok()) return coarse.status();
  f.coarse = std::move(coarse).value();
  auto g = MaybeG2o(P(dir, "graph.g2o"));
  if (!g.ok()) return g.status();
  f.graph = std::move(g).value();
  auto kg = MaybeG2o(P(dir, "graph_keyframes.g2o"));
  if (!kg.ok()) return kg.status();
  f.keyframe_graph = std::move(kg).value();
  return f;
}

double SumKey(const std::vector<RobotFiles>& files, const char* key, bool* found) {
  double s = 0;
  *found = false;
  for (const RobotFiles& f : files)
    if (f.summary.is_object() && f.summary.contains(key) && f.summary[key].is_number()) {
      s += f.summary[key].get<double>();
      *found = true;
    }
  return s;
}

// Each robot's own poses from its file; every measurement once (a loop closure between two
// robots is in both robots' files).
PoseGraph MergeGraphs(const std::vector<const PoseGraph*>& graphs) {
  PoseGraph out;
  out.key_format = KeyFormat::kSymbol;
  std::set<std::tuple<GlobalPoseId, GlobalPoseId, long long, long long, long long>> seen;
  std::map<GlobalPoseId, PoseNode> foreign;
  for (size_t k = 0; k < graphs.size(); ++k) {
    if (!graphs[k]) continue;
    const PoseGraph& g = *graphs[k];
    for (const auto& [id, node] : g.poses) {
      if (id.robot == RobotId(static_cast<uint32_t>(k)))
        out.poses[id] = node;
      else
        foreign.emplace(id, node);
    }
    for (const Measurement& m : g.measurements) {
      const auto key = std::make_tuple(m.from, m.to, std::llround(m.T_from_to.t.x() * 1e6),
                                       std::llround(m.T_from_to.t.y() * 1e6),
                                       std::llround(m.T_from_to.t.z() * 1e6));
      if (seen.insert(key).second) out.measurements.push_back(m);
    }
    for (const GlobalPoseId& f : g.fixed)
      if (f.robot == RobotId(static_cast<uint32_t>(k))) out.fixed.insert(f);
  }
  // Poses of robots without a file (killed): the neighbours' last estimate of them.
  for (const auto& [id, node] : foreign) out.poses.emplace(id, node);
  return out;
}

size_t OwnPoses(const PoseGraph& g, int robots) {
  size_t n = 0;
  for (const auto& [id, node] : g.poses) n += id.robot.value() < static_cast<uint32_t>(robots);
  return n;
}

}  // namespace

Result<eval::TeamTrajectory> LoadGroundTruth(const std::string& mission_dir, int robots,
                                             bool keyframes) {
  if (!keyframes) return eval::LoadTeamTrajectory(P(mission_dir, "gt"));
  eval::TeamTrajectory gt;
  gt.source = mission_dir;
  gt.has_timestamps = true;
  for (int k = 0; k < robots; ++k) {
    auto t = ReadTum(P(mission_dir, "robot" + std::to_string(k), "gt_keyframes.tum"));
    if (!t.ok()) return t.status();
    gt.robots[RobotId(k)] = eval::FromTrajectory(*t, RobotId(k)).robots[RobotId(k)];
  }
  return gt;
}

Result<eval::RunReport> EvaluateRun(const ExperimentOptions& o, const TeamLayout& L,
                                    const TeamOutcome& outcome, std::ostream& progress) {
  const int n = L.robots;
  eval::RunReport r;
  r.title = o.preset + ", " + std::to_string(n) + " robots, " + o.scenario + ", seed " +
            std::to_string(o.seed);
  r.settings = {{"preset", o.preset},
                {"robots", std::to_string(n)},
                {"scenario", o.scenario},
                {"speed", eval::FormatFixed(o.speed, 1) + "x"},
                {"seed", std::to_string(o.seed)},
                {"mission", o.keyframes ? "keyframe level" : "pose-graph level"},
                {"cent", L.base ? "base station process (chorus base)"
                                : "centralized solve of the union graph"},
                {"eps_g", eval::FormatFixed(o.backend.gradient_tolerance, 3)},
                {"eps_rel", eval::FormatFixed(o.backend.relative_change_tolerance_m, 3) + " m"}};
  r.mission_end_s = L.mission_end_s;
  r.stopped_at_s = outcome.stopped_at_s;
  r.stop_reason = outcome.stop_reason;
  r.notes = L.notes;
  auto gt = LoadGroundTruth(L.mission_dir, n, L.keyframes);
  if (!gt.ok()) return gt.status();

  std::vector<RobotFiles> files;
  for (int k = 0; k < n; ++k) {
    auto f = ReadRobotFiles(L.output_dirs[k], RobotId(k));
    if (!f.ok()) return f.status();
    files.push_back(std::move(f).value());
  }

  // ---- Dist: trajectories, ATE, ATE over time ----
  json robots_json = json::array();
  eval::TeamTrajectory dist_est;
  dist_est.source = "robots";
  dist_est.has_timestamps = true;
  std::error_code ec;
  fs::create_directories(P(L.dir, "trajectories", "dist"), ec);
  fs::create_directories(P(L.dir, "trajectories", "gt"), ec);
  fs::create_directories(P(L.dir, "trajectories", "cent"), ec);
  CHORUS_RETURN_IF_ERROR(eval::WriteTeamTrajectory(*gt, P(L.dir, "trajectories", "gt")));
  size_t in_global = 0;
  for (int k = 0; k < n; ++k) {
    const RobotFiles& f = files[k];
    const RobotOutcome& ro = k < static_cast<int>(outcome.robots.size()) ? outcome.robots[k]
                                                                         : RobotOutcome{};
    std::optional<Trajectory> traj = f.trajectory;
    bool global = f.summary.is_object() && f.summary.value("in_global_frame", false);
    std::string source = "trajectory.tum";
    if (!traj && !f.snapshots.empty()) {  // never wrote its end files: its last snapshot
      traj = f.snapshots.back().trajectory;
      global = f.snapshots.back().in_global_frame;
      source = "last snapshot (t=" + eval::FormatFixed(f.snapshots.back().mission_t_s, 1) + " s)";
      r.notes.push_back("robot " + std::to_string(k) + " wrote no trajectory.tum (" +
                        ro.last_exit.ToString() + "): its " + source + " is used");
    }
    if (!traj) {
      source = "none";
      r.notes.push_back("robot " + std::to_string(k) + " left no trajectory (" +
                        ro.last_exit.ToString() + ")");
    } else {
      CHORUS_RETURN_IF_ERROR(
          WriteTum(*traj, P(L.dir, "trajectories", "dist", "robot" + std::to_string(k) + ".tum")));
      if (global) {
        dist_est.robots[RobotId(k)] = eval::FromTrajectory(*traj, RobotId(k)).robots[RobotId(k)];
        ++in_global;
      }
    }
    robots_json.push_back({{"robot", k},
                           {"launches", ro.launches},
                           {"killed", ro.killed},
                           {"last_exit", ro.last_exit.ToString()},
                           {"stopped_by_run", ro.stopped_by_run},
                           {"in_global_frame", global},
                           {"trajectory", source},
                           {"stop_reason", f.summary.is_object() ? f.summary.value("stop_reason", "")
                                                                 : std::string("")}});
  }
  r.dist.system = "dist";
  r.dist.label = std::to_string(n) + " chorus robot processes on loopback (ENet), " +
                 (L.keyframes ? "keyframe front-end + coarsened graph" : "pose-graph missions") +
                 "; ATE over the robots in the global frame, SE(3)-aligned";
  r.dist.robots = n;
  r.dist.robots_in_global_frame = in_global;
  const eval::AteOptions ate_o = TeamAteOptions();
  if (!dist_est.robots.empty()) {
    auto ate = eval::ComputeAte(dist_est, *gt, ate_o);
    if (ate.ok())
      r.dist.ate_m = ate->team.rmse;
    else
      r.notes.push_back("dist ATE: " + ate.status().ToString());
  }
  std::map<RobotId, std::vector<eval::TrajectorySnapshot>> snaps;
  std::set<double> snap_times;
  for (int k = 0; k < n; ++k)
    if (!files[k].snapshots.empty()) {
      snaps[RobotId(k)] = files[k].snapshots;
      for (const auto& s : files[k].snapshots) snap_times.insert(s.mission_t_s);
    }
  if (snaps.empty())
    r.notes.push_back("no robot wrote trajectory_snapshots.jsonl: no Dist ATE-over-time curve");
  r.dist_ate = eval::SnapshotAteOverTime(snaps, *gt, {snap_times.begin(), snap_times.end()}, n,
                                         ate_o);

  // ---- Dist: front-end and back-end figures ----
  std::vector<const PoseGraph*> graphs, kf_graphs;
  for (const RobotFiles& f : files) {
    graphs.push_back(f.graph ? &*f.graph : nullptr);
    kf_graphs.push_back(f.keyframe_graph ? &*f.keyframe_graph : nullptr);
    if (!f.graph) r.notes.push_back("robot " + std::to_string(&f - files.data()) + " wrote no graph.g2o");
  }
  const PoseGraph merged = MergeGraphs(graphs);
  G2oWriteOptions wo;
  wo.key_format = KeyFormat::kSymbol;
  CHORUS_RETURN_IF_ERROR(WriteG2o(merged, P(L.dir, "graph.g2o"), wo));
  // Loop closures are classified at the level whose ids the ground truth has.
  const PoseGraph lc_graph = L.keyframes ? MergeGraphs(kf_graphs) : merged;
  auto cls = eval::ClassifyLoopClosures(lc_graph, *gt);
  r.dist.loops = lc_graph.NumLoopClosures();
  if (cls.ok()) {
    r.dist.inlier_fraction = cls->InlierFraction();
  } else {
    r.notes.push_back("loop-closure classification: " + cls.status().ToString());
    r.dist.inlier_fraction = eval::kNotMeasured;
  }
  r.dist.poses = OwnPoses(merged, n);
  bool found = false;
  const double bow = SumKey(files, "bow_matches", &found);
  r.dist.bow_matches = found ? static_cast<size_t>(bow) : r.dist.loops;
  if (!found)
    r.notes.push_back("pose-graph mission: no place recognition, every simulated loop closure "
                      "counts as one BoW match");
  const double backlog = SumKey(files, "backlog", &found);
  PoseGraph mission;
  if (auto m = ReadG2o(P(L.mission_dir, "graph.g2o")); m.ok()) mission = std::move(m).value();
  if (found) {
    r.dist.backlog_at_end = static_cast<size_t>(backlog);
  } else {
    const size_t expected = mission.NumLoopClosures();
    r.dist.backlog_at_end = expected > merged.NumLoopClosures() ? expected - merged.NumLoopClosures() : 0;
    r.notes.push_back("backlog (pose-graph missions) = loop closures of the mission missing from "
                      "the robots' final graphs: " + std::to_string(r.dist.backlog_at_end) +
                      " of " + std::to_string(expected));
  }
  std::vector<eval::OptimizationRecord> rounds;
  std::vector<eval::RobotLog> logs;
  std::vector<eval::LinkSample> samples;
  std::vector<eval::SummaryLink> summary_links;
  for (int k = 0; k < n; ++k) {
    const eval::RobotLog& lg = files[k].log;
    rounds.insert(rounds.end(), lg.rounds.begin(), lg.rounds.end());
    samples.insert(samples.end(), lg.links.begin(), lg.links.end());
    logs.push_back(lg);
    if (files[k].summary.is_object()) {
      auto sl = eval::ParseSummaryLinks(files[k].summary, RobotId(k),
                                        P(L.output_dirs[k], "summary.json"));
      if (!sl.ok()) return sl.status();
      summary_links.insert(summary_links.end(), sl->begin(), sl->end());
    }
  }
  r.dist.optimization = eval::SummarizeOptimizations(rounds);
  r.loops_t_s = eval::LoopClosureTimes(logs);
  eval::ComputeLinkTable(samples, &r.links, &r.bandwidth, o.speed);
  eval::ApplySummaryLinks(summary_links, &r.links);
  if (L.base) {  // Table II is the team's links (Dist); the base's are in its summary
    const RobotId b(L.base_id);
    const size_t before = r.links.size();
    std::erase_if(r.links, [&](const eval::LinkRow& l) { return l.from == b || l.to == b; });
    std::erase_if(r.bandwidth, [&](const eval::LinkSeries& l) { return l.from == b || l.to == b; });
    r.notes.push_back("Table II: the " + std::to_string(before - r.links.size()) +
                      " directed links between robots and the base station are left out (the "
                      "base's receive figures are in summary.json base.summary.links)");
  }
  r.link_average = eval::AverageLinks(r.links);

  // ---- Cent: the base station's result, or the union-graph solve ----
  json base_json = nullptr;
  json dist_on_cent = nullptr;  // Dist's ATE over the robots Cent aligns (union-graph Cent)
  if (L.base) {
    CHORUS_RETURN_IF_ERROR(EvaluateBase(L.base_output_dir, n, L.base_id, *gt,
                                        std::max(outcome.stopped_at_s, L.mission_end_s), L.dir,
                                        &r, &base_json));
    progress << "run: cent = base station: " << r.cent.loops << " loops, " << r.cent.poses
             << " poses, ATE " << eval::FormatFixed(r.cent.ate_m, 3) << " m" << std::endl;
  } else {
    const SolverOptions so = distributed::CentralizedEquivalent(o.backend);
    r.cent.system = "cent";
    r.cent.robots = n;
    r.cent.bow_matches = r.dist.bow_matches;
    r.cent.loops = r.dist.loops;
    r.cent.inlier_fraction = r.dist.inlier_fraction;
    r.cent.poses = r.dist.poses;
    r.cent.backlog_at_end = 0;
    std::map<GlobalPoseId, int64_t> coarse_times;  // keyframe missions: coarse node timestamps
    if (L.keyframes)
      for (int k = 0; k < n; ++k)
        if (files[k].coarse)
          for (size_t i = 0; i < files[k].coarse->size(); ++i)
            coarse_times[GlobalPoseId(k, i)] = (*files[k].coarse)[i].t_ns;
    std::vector<eval::OptimizationRecord> solves;
    // Over time: the mission graph as far as it was known (pose-graph missions).
    if (!L.keyframes && !mission.poses.empty() && o.cent_solves > 1) {
      auto det = ReadDetectionTimes(P(L.mission_dir, "loop_closures.csv"), mission);
      if (!det.ok()) return det.status();
      const std::map<GlobalPoseId, int64_t> pose_t = PoseTimes(*gt);
      for (int i = 1; i < o.cent_solves; ++i) {
        const double t = L.mission_end_s * i / (o.cent_solves - 1);
        std::map<RobotId, double> until;  // the mission graph as far as it was known at t
        for (RobotId rid : mission.Robots()) until[rid] = t;
        const PoseGraph prefix = ReachedPrefix(mission, pose_t, *det, until);
        if (prefix.poses.size() < 3) continue;
        auto c = SolveCentral(prefix, so);
        if (!c.ok()) {
          r.notes.push_back("cent solve at t=" + eval::FormatFixed(t, 0) + " s: " + c.status().ToString());
          continue;
        }
        solves.push_back({t, c->result.summary.lm_iterations, c->time_s});
        auto ate = CentralAte(*c, *gt, nullptr);
        if (ate.ok() && ate->num_pairs >= 3)
          r.cent_ate.push_back({t, ate->team.rmse, c->aligned.size(), static_cast<size_t>(n), ate->num_pairs});
        progress << "run: cent at t=" << eval::FormatFixed(t, 0) << " s: " << prefix.poses.size()
                 << " poses, " << c->aligned.size() << " robots aligned, " << eval::FormatFixed(c->time_s, 2)
                 << " s" << std::endl;
      }
    }
    // Final: the union of the robots' final graphs.
    auto c = SolveCentral(merged, so);
    if (c.ok()) {
      solves.push_back({outcome.stopped_at_s, c->result.summary.lm_iterations, c->time_s});
      G2oWriteOptions cw;
      cw.key_format = KeyFormat::kSymbol;
      CHORUS_RETURN_IF_ERROR(WriteG2o(c->result.graph, P(L.dir, "graph_cent.g2o"), cw));
      // The union graph has no timestamps (g2o): Cent's trajectories take the ground truth's
      // (pose-graph missions) or the coarse nodes' (keyframe missions), as Dist's have, so that
      // evo associates them by time.
      PoseGraph stamped = c->result.graph;
      const std::map<GlobalPoseId, int64_t> stamps = L.keyframes ? coarse_times : PoseTimes(*gt);
      for (auto& [id, node] : stamped.poses) {
        auto t = stamps.find(id);
        if (node.t_ns == kNoTimestamp && t != stamps.end()) node.t_ns = t->second;
      }
      for (RobotId rid : stamped.Robots())
        CHORUS_RETURN_IF_ERROR(WriteTum(TrajectoryOf(stamped, rid),
                                        P(L.dir, "trajectories", "cent", "robot" + std::to_string(rid.value()) + ".tum")));
      r.cent.robots_in_global_frame = c->aligned.size();
      dist_on_cent = DistOnCentRobots(dist_est, c->aligned, *gt);
      if (!dist_on_cent["left_out"].empty())
        r.notes.push_back(DistOnCentNote(dist_on_cent));
      auto ate = CentralAte(*c, *gt, L.keyframes ? &coarse_times : nullptr);
      if (ate.ok()) {
        r.cent.ate_m = ate->team.rmse;
        r.cent_ate.push_back({std::max(outcome.stopped_at_s, L.mission_end_s), ate->team.rmse,
                              c->aligned.size(), static_cast<size_t>(n), ate->num_pairs});
      } else {
        r.notes.push_back("cent ATE: " + ate.status().ToString());
      }
      progress << "run: cent final: " << c->result.summary.BriefReport() << std::endl;
    } else {
      r.notes.push_back("cent final solve: " + c.status().ToString());
    }
    r.cent.optimization = eval::SummarizeOptimizations(solves);
    r.cent.label = "centralized solver (robust frame init + GNC + LM, the back-end's GNC and "
                   "frame-init settings) on the union of the robots' final graphs; over time on "
                   "the mission graph known at each time (no base-station process, communication "
                   "not simulated); iterations are LM iterations";
    r.cent.source = "union_graph";
  }
  // ---- Cent at a base station under the scenario (pose-graph missions, no base process) ----
  json cent_base = nullptr;
  if (!L.base && !L.keyframes && !mission.poses.empty()) {
    auto cb = EvaluateCentAtBase(o, L.mission_dir, mission, n, *gt, L.mission_end_s,
                                 L.random_duration_s, &dist_est, progress);
    if (cb.ok()) {
      cent_base = std::move(cb).value();
      r.notes.push_back(CentAtBaseNote(cent_base));
    } else {
      r.notes.push_back("cent_base: " + cb.status().ToString());
    }
  }
  if (r.dist.optimization.count == 0) r.notes.push_back("no distributed round was logged");
  r.notes.push_back("opt time (dist) = wall duration of each round a robot led (iterations and "
                    "communication included); opt time (cent) = wall time of each solve");

  json j = eval::ToJson(r);
  j["robots"] = robots_json;
  if (!cent_base.is_null()) j["cent_base"] = WithCentFigures(cent_base, j["cent"]);
  if (!dist_on_cent.is_null()) j["dist_on_cent_robots"] = dist_on_cent;
  if (L.base)
    j["base"] = {{"id", L.base_id},
                 {"last_exit", outcome.base.last_exit.ToString()},
                 {"stopped_by_run", outcome.base.stopped_by_run},
                 {"failure", outcome.base.failure},
                 {"summary", base_json}};
  j["wall_s"] = outcome.wall_s;
  if (!outcome.failure.empty()) j["failure"] = outcome.failure;
  std::ofstream out(P(L.dir, "summary.json"));
  out << j.dump(1) << "\n";
  if (!out) return IoError("cannot write " + P(L.dir, "summary.json"));
  return r;
}

}  // namespace chorus::app
