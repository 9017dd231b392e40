// Measurement driver of bench/distributed/run (plain executable, prints one JSON object): stage 1
// of the distributed back-end on one simulated mission (`chorus simulate -o DIR`), with the
// stage-1 rules before this change and with the current defaults, side by side, and the
// centralized solve of the same graph (distributed::CentralizedEquivalent), all scored against
// the mission's ground truth.
//
//   frame_init_bench DIR [LOG_LEVEL]  (reads DIR/graph.g2o, DIR/gt/, DIR/loop_closures.csv;
//                                      logs to stderr at LOG_LEVEL, default warn)
//
// Per system: robots in the global frame (Dist: the agents that stage 1 aligned; Cent: those
// joined to robot 0 by inter-robot loop closures GNC kept, weight >= 0.5), the ATE over those
// robots (one SE(3) team alignment), and each robot's position RMSE under robot 0's own SE(3)
// alignment (the global frame as robot 0 fixes it; a robot placed in a wrong frame is tens of
// metres off). `reachable`: robots joined to robot 0 by true inter-robot loop closures.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "chorus/common/log.h"
#include "chorus/distributed/team.h"
#include "chorus/eval/ate.h"
#include "chorus/graph/io.h"
#include "chorus/solver/pose_graph_solver.h"

namespace {

using namespace chorus;
using nlohmann::json;

struct UnionFind {
  std::map<uint32_t, uint32_t> parent;
  uint32_t Find(uint32_t x) {
    if (!parent.count(x)) parent[x] = x;
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Join(uint32_t a, uint32_t b) { parent[Find(a)] = Find(b); }
};

// Robots joined to robot 0 by the inter-robot measurements `use` accepts.
template <typename Use>
std::set<RobotId> ConnectedToZero(const PoseGraph& g, Use use) {
  UnionFind uf;
  for (size_t k = 0; k < g.measurements.size(); ++k) {
    const Measurement& m = g.measurements[k];
    if (m.IsInterRobot() && use(k)) uf.Join(m.from.robot.value(), m.to.robot.value());
  }
  std::set<RobotId> out{RobotId(0)};
  for (RobotId r : g.Robots())
    if (uf.Find(r.value()) == uf.Find(0)) out.insert(r);
  return out;
}

// measurement_index -> is_outlier, from loop_closures.csv.
Result<std::map<size_t, bool>> ReadOutlierFlags(const std::string& path) {
  std::ifstream f(path);
  if (!f) return NotFound("cannot read " + path);
  std::string line;
  std::getline(f, line);  // header
  std::map<size_t, bool> out;
  for (int n = 2; std::getline(f, line); ++n) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    if (cols.size() < 7) return ParseError(path + ":" + std::to_string(n) + ": expected 9 columns");
    try {
      out[std::stoul(cols[0])] = cols[6] == "1";
    } catch (const std::exception&) {
      return ParseError(path + ":" + std::to_string(n) + ": bad measurement index");
    }
  }
  return out;
}

PoseGraph Subset(const PoseGraph& g, const std::set<RobotId>& robots) {
  PoseGraph out;
  for (const auto& [id, node] : g.poses)
    if (robots.count(id.robot)) out.poses[id] = node;
  return out;
}

Result<eval::AteResult> Ate(const PoseGraph& est, const eval::TeamTrajectory& gt) {
  eval::AteOptions o;
  o.alignment = AlignmentType::kSE3;
  o.association.type = eval::AssociationType::kId;
  o.association.require_all_robots = false;
  return eval::ComputeAte(eval::FromPoseGraph(est, "estimate"), gt, o);
}

// ATE over `in_frame`, and every robot's RMSE under robot 0's own alignment.
Result<json> Score(const PoseGraph& est, const std::set<RobotId>& in_frame,
                   const eval::TeamTrajectory& gt) {
  json j;
  json robots = json::array();
  for (RobotId r : in_frame) robots.push_back(r.value());
  j["in_frame"] = robots;
  CHORUS_ASSIGN_OR_RETURN(eval::AteResult team, Ate(Subset(est, in_frame), gt));
  j["ate_m"] = team.team.rmse;
  CHORUS_ASSIGN_OR_RETURN(eval::AteResult zero, Ate(Subset(est, {RobotId(0)}), gt));
  json per_robot = json::object();
  for (RobotId r : est.Robots()) {
    double sum = 0.0;
    size_t n = 0;
    for (const GlobalPoseId& id : est.PosesOf(r)) {
      const eval::TrajectorySample* s = gt.Find(id);
      if (!s) continue;
      sum += (zero.team_alignment.Apply(est.pose(id).t) - s->T_world_body.t).squaredNorm();
      ++n;
    }
    per_robot[std::to_string(r.value())] = n ? std::sqrt(sum / double(n)) : -1.0;
  }
  j["rmse_in_robot0_frame_m"] = per_robot;
  return j;
}

Result<json> Distributed(const PoseGraph& team, const distributed::BackendOptions& backend,
                         const eval::TeamTrajectory& gt) {
  distributed::TeamRunOptions run;
  run.backend = backend;
  CHORUS_ASSIGN_OR_RETURN(distributed::TeamRunResult r, distributed::RunTeam(team, run));
  std::set<RobotId> in_frame;
  for (RobotId id : team.Robots()) in_frame.insert(id);
  for (RobotId id : r.not_in_global_frame) in_frame.erase(id);
  CHORUS_ASSIGN_OR_RETURN(json j, Score(r.estimate, in_frame, gt));
  j["rounds"] = r.rounds.size();
  j["compute_s"] = r.total_compute_s;
  return j;
}

int Main(int argc, char** argv) {
  if (argc < 2 || argc > 3 || (argc == 3 && !SetLogLevel(argv[2]))) {
    std::cerr << "usage: frame_init_bench MISSION_DIR [trace|debug|info|warn|error]\n";
    return 2;
  }
  const std::string dir = argv[1];
  auto graph = ReadPoseGraph(dir + "/graph.g2o");
  auto gt = eval::LoadTeamTrajectory(dir + "/gt");
  auto flags = ReadOutlierFlags(dir + "/loop_closures.csv");
  for (const Status& st : {graph.status(), gt.status(), flags.status()})
    if (!st.ok()) {
      std::cerr << "frame_init_bench: " << st.ToString() << "\n";
      return 1;
    }
  PoseGraph team = std::move(graph).value();
  for (Measurement& m : team.measurements) m.weight = 1.0;
  json out;
  out["mission"] = dir;
  out["robots"] = team.Robots().size();
  json reachable = json::array();
  for (RobotId r :
       ConnectedToZero(team, [&](size_t k) { return flags->count(k) && !flags->at(k); }))
    reachable.push_back(r.value());
  out["reachable"] = reachable;

  // Stage 1 before this change: the paper's rule (>= 3 independent, by pose spacing only), no
  // single-revisit rule, no re-check.
  distributed::BackendOptions before;
  before.frame_init.min_separation_m = 0.0;
  before.frame_init.single_revisit_min_inliers = 0;
  before.frame_init.recheck = false;
  const distributed::BackendOptions after;
  for (const auto& [name, options] : {std::pair{"before", before}, std::pair{"after", after}}) {
    auto j = Distributed(team, options, *gt);
    if (!j.ok()) {
      std::cerr << "frame_init_bench: " << name << ": " << j.status().ToString() << "\n";
      return 1;
    }
    out[name] = *j;
  }
  auto cent = SolvePoseGraph(team, distributed::CentralizedEquivalent(after));
  if (!cent.ok()) {
    std::cerr << "frame_init_bench: centralized: " << cent.status().ToString() << "\n";
    return 1;
  }
  const std::set<RobotId> cent_frame = ConnectedToZero(
      cent->graph, [&](size_t k) { return cent->graph.measurements[k].weight >= 0.5; });
  auto cj = Score(cent->graph, cent_frame, *gt);
  if (!cj.ok()) {
    std::cerr << "frame_init_bench: centralized: " << cj.status().ToString() << "\n";
    return 1;
  }
  out["cent"] = *cj;
  std::cout << out.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Main(argc, argv); }
