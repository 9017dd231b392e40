// Centralized robust PGO on simulated multi-robot missions (chorus::sim), scored like
// `chorus eval --loops --rejected`: loop closures are classified against ground truth with the
// paper's rule (10 cm, 10 deg), the solver's inlier decisions get precision and recall (all loop
// closures and inter-robot only), and the ATE (SE(3) alignment, by pose id) is compared with
// the outlier-free solve (the same graph with only the true inlier loop closures, no robust
// kernel). Prints one JSON object.
//
//   pgo_mission (--preset tunnels|hybrid|outdoor --robots N --seed S | --mission DIR)
//               [--robust tls|gm] [--init chordal|odometry] [--noise-bound P]
//               [--noise-bound-chi2 C2] [--dump-r2 1]
#include <algorithm>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "chorus/common/log.h"
#include "chorus/eval/ate.h"
#include "chorus/eval/loop_closures.h"
#include "chorus/eval/team_trajectory.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/io.h"
#include "chorus/sim/simulator.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus {
namespace {

using nlohmann::json;

[[noreturn]] void Die(const std::string& why) {
  std::cerr << "pgo_mission: " << why << std::endl;
  std::exit(1);
}

std::map<std::string, std::string> ParseFlags(int argc, char** argv) {
  std::map<std::string, std::string> f;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) != 0 || i + 1 >= argc) Die("expected --name value, got '" + a + "'");
    f[a.substr(2)] = argv[++i];
  }
  return f;
}

std::string Get(const std::map<std::string, std::string>& f, const std::string& k,
                const std::string& def) {
  auto it = f.find(k);
  return it == f.end() ? def : it->second;
}

double Ate(const PoseGraph& est, const eval::TeamTrajectory& gt) {
  eval::AteOptions o;
  o.association.type = eval::AssociationType::kId;
  o.per_robot_alignment = false;
  auto r = eval::ComputeAte(eval::FromPoseGraph(est, "estimate"), gt, o);
  if (!r.ok()) Die("ATE: " + r.status().ToString());
  return r->team.rmse;
}

double SquaredResidual(const Measurement& m, const PoseGraph& at) {
  const Vector6d e = Between(m.T_from_to, at.pose(m.from).Inverse() * at.pose(m.to));
  return e.dot(m.information * e);
}

json Score(const eval::LoopClosureClassification& truth, const std::vector<bool>& accepted,
           bool inter_only) {
  size_t tp = 0, fp = 0, fn = 0, tn = 0;
  for (size_t v = 0; v < truth.verdicts.size(); ++v) {
    const eval::LoopClosureVerdict& d = truth.verdicts[v];
    if (inter_only && !d.inter_robot) continue;
    const bool a = accepted[d.measurement_index];
    if (a && d.inlier) ++tp;
    else if (a) ++fp;
    else if (d.inlier) ++fn;
    else ++tn;
  }
  const double precision = tp + fp ? double(tp) / double(tp + fp) : 1.0;
  const double recall = tp + fn ? double(tp) / double(tp + fn) : 1.0;
  return {{"tp", tp}, {"fp", fp}, {"fn", fn}, {"tn", tn}, {"precision", precision},
          {"recall", recall}};
}

int Main(int argc, char** argv) {
  const auto f = ParseFlags(argc, argv);
  if (!SetLogLevel(Get(f, "log", "warn"))) Die("bad --log");
  // A mission: simulated here, or read from a `chorus simulate -o DIR` directory.
  PoseGraph g;
  eval::TeamTrajectory gt;
  json desc;
  if (const std::string dir = Get(f, "mission", ""); !dir.empty()) {
    auto graph = ReadPoseGraph(dir + "/graph.g2o");
    if (!graph.ok()) Die(graph.status().ToString());
    g = std::move(graph).value();
    auto truth_traj = eval::LoadTeamTrajectory(dir + "/gt");
    if (!truth_traj.ok()) Die(truth_traj.status().ToString());
    gt = std::move(truth_traj).value();
    desc["mission"] = dir;
  } else {
    sim::Preset preset;
    if (!sim::FromString(Get(f, "preset", "tunnels"), &preset)) Die("bad --preset");
    sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(preset);
    so.num_robots = std::stoi(Get(f, "robots", "4"));
    so.seed = std::stoull(Get(f, "seed", "1"));
    auto mission = sim::Simulate(so);
    if (!mission.ok()) Die(mission.status().ToString());
    g = mission->graph;
    gt = eval::FromPoseGraph(mission->ground_truth, "ground truth");
    desc = {{"preset", sim::ToString(preset)}, {"robots", so.num_robots}, {"seed", so.seed}};
  }
  auto truth = eval::ClassifyLoopClosures(g, gt);
  if (!truth.ok()) Die(truth.status().ToString());

  SolverOptions o;
  if (!FromString(Get(f, "robust", "tls"), &o.robust)) Die("bad --robust");
  if (!FromString(Get(f, "init", "chordal"), &o.init)) Die("bad --init");
  o.gnc.noise_bound_probability = std::stod(Get(f, "noise-bound", "0.99"));
  o.gnc.noise_bound_chi2 = std::stod(Get(f, "noise-bound-chi2", "0"));
  std::string why;
  if (!o.IsValid(&why)) Die(why);
  auto r = SolvePoseGraph(g, o);
  if (!r.ok()) Die(r.status().ToString());

  // The outlier-free solve: odometry plus the true inlier loop closures.
  PoseGraph clean = g;
  clean.measurements.clear();
  std::vector<bool> is_true_inlier(g.measurements.size(), false);
  for (const eval::LoopClosureVerdict& d : truth->verdicts)
    is_true_inlier[d.measurement_index] = d.inlier;
  for (size_t k = 0; k < g.measurements.size(); ++k)
    if (g.measurements[k].IsOdometry() || is_true_inlier[k])
      clean.measurements.push_back(g.measurements[k]);
  SolverOptions plain = o;
  plain.robust = RobustKernel::kNone;
  auto rc = SolvePoseGraph(clean, plain);
  if (!rc.ok()) Die("outlier-free solve: " + rc.status().ToString());

  // How well the true inliers fit the outlier-free solution, against the noise bound.
  const double c2 = r->summary.noise_bound_chi2;
  std::vector<double> r2_inliers;
  for (size_t k = 0; k < g.measurements.size(); ++k)
    if (is_true_inlier[k]) r2_inliers.push_back(SquaredResidual(g.measurements[k], rc->graph));
  std::sort(r2_inliers.begin(), r2_inliers.end());
  const size_t above = static_cast<size_t>(
      r2_inliers.end() - std::upper_bound(r2_inliers.begin(), r2_inliers.end(), c2));

  const double ate = Ate(r->graph, gt), ate_clean = Ate(rc->graph, gt);
  json j = {{"poses", g.poses.size()},
            {"loop_closures", truth->verdicts.size()},
            {"true_inliers", truth->num_inliers},
            {"inter_robot", truth->num_inter_robot},
            {"inter_robot_true_inliers", truth->num_inter_robot_inliers},
            {"init", ToString(o.init)},
            {"robust", ToString(o.robust)},
            {"noise_bound_chi2", c2},
            {"all", Score(*truth, r->inliers, false)},
            {"inter", Score(*truth, r->inliers, true)},
            {"ate_m", ate},
            {"ate_clean_m", ate_clean},
            {"ate_ratio", ate_clean > 0.0 ? ate / ate_clean : 0.0},
            {"final_cost", r->summary.final_cost},
            {"clean_cost", rc->summary.final_cost},
            {"gnc_iterations", r->summary.gnc_iterations},
            {"lm_iterations", r->summary.lm_iterations},
            {"stop_reason", ToString(r->summary.stop_reason)},
            {"init_time_s", r->summary.init_time_s},
            {"time_s", r->summary.total_time_s},
            {"clean_time_s", rc->summary.total_time_s},
            {"true_inliers_above_bound_at_clean", above},
            {"true_inlier_r2_median_at_clean",
             r2_inliers.empty() ? 0.0 : r2_inliers[r2_inliers.size() / 2]},
            {"true_inlier_r2_max_at_clean", r2_inliers.empty() ? 0.0 : r2_inliers.back()}};
  j.update(desc);
  std::cout << j.dump() << std::endl;
  return 0;
}

}  // namespace
}  // namespace chorus

int main(int argc, char** argv) { return chorus::Main(argc, argv); }
