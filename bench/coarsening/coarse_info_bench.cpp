// Coarse odometry information, side by side (frontend::CoarseInformation kCrossingStep vs
// kChain) on one simulated keyframe mission (same seed, same keyframes, same vocabulary):
//   - the base station (robot::BaseStation, in-process): loop closures verified, how many are
//     true (10 cm / 10 deg of the ground truth), how many GNC keeps (and of those how many are
//     true), team ATE of the recovered keyframes;
//   - the batch coarse graph (frontend::CoarsenGraph) of the keyframe odometry and ONLY the
//     true loop closures the base verified, solved by plain least squares from the true frames:
//     the mean chi2 of the loop closures at the optimum (6 dof: ~6 when the information is
//     honest), and of the odometry edges.
// Prints one Markdown table row per model (stdout); progress on stderr.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <vector>

#include "chorus/common/check.h"
#include "chorus/frontend/coarsening.h"
#include "chorus/geometry/align.h"
#include "chorus/robot/base_station.h"
#include "chorus/sim/keyframes.h"
#include "chorus/sim/simulator.h"
#include "chorus/solver/pose_graph_solver.h"

namespace chorus {
namespace {

struct World {
  sim::KeyframeMission kfs;
  std::shared_ptr<const vision::Vocabulary> vocabulary;
};

World MakeWorld(int robots, double path_m, uint64_t seed, double aliasing) {
  sim::SimulatorOptions so = sim::SimulatorOptions::FromPreset(sim::Preset::kTunnels);
  so.num_robots = robots;
  so.path_length_m = path_m;
  so.seed = seed;
  Result<sim::Mission> mission = sim::Simulate(so);
  CHORUS_CHECK_MSG(mission.ok(), mission.status().ToString());
  sim::KeyframeSimOptions ko = sim::KeyframeSimOptions::FromPreset(sim::Preset::kTunnels);
  if (aliasing >= 0) {
    ko.landmarks.upper.aliasing_fraction = aliasing;
    ko.landmarks.lower.aliasing_fraction = aliasing;
  }
  Result<sim::KeyframeMission> kfs = sim::SimulateKeyframes(*mission, ko);
  CHORUS_CHECK_MSG(kfs.ok(), kfs.status().ToString());
  Result<vision::Vocabulary> voc = sim::TrainSimVocabulary(*kfs, {});
  CHORUS_CHECK_MSG(voc.ok(), voc.status().ToString());
  sim::AddBow(*voc, &*kfs);
  return World{std::move(kfs).value(),
               std::make_shared<const vision::Vocabulary>(std::move(voc).value())};
}

const sim::SimKeyframe& KeyframeOf(const sim::KeyframeMission& kfs, const GlobalPoseId& id) {
  for (const sim::RobotKeyframes& r : kfs.robots)
    if (r.robot == id.robot) return r.keyframes.at(id.pose.value());
  CHORUS_CHECK_MSG(false, "no robot " + id.ToString());
  return kfs.robots.front().keyframes.front();
}

// Within 10 cm / 10 deg of the ground truth (the inlier rule of the paper's Table I).
bool IsTrue(const sim::KeyframeMission& kfs, const Measurement& m) {
  const Pose3 truth =
      KeyframeOf(kfs, m.from).T_world_body.Inverse() * KeyframeOf(kfs, m.to).T_world_body;
  return TranslationDistance(truth, m.T_from_to) <= 0.10 &&
         RotationDistance(truth, m.T_from_to) <= 10.0 * M_PI / 180.0;
}

double Chi2(const Measurement& m, const PoseGraph& g) {
  const Vector6d r = Between(m.T_from_to, g.pose(m.from).Inverse() * g.pose(m.to));
  return r.dot(m.information * r);
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double Mean(const std::vector<double>& v) {
  return v.empty() ? std::nan("") : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

struct Row {
  size_t nodes = 0, verified = 0, mapped = 0, mapped_true = 0, kept = 0, kept_true = 0;
  double ate_m = 0;
  bool all_in_global = true;
  size_t chi2_lcs = 0;
  double lc_chi2_mean = 0, lc_chi2_median = 0, odom_chi2_mean = 0;
};

robot::BaseStationOptions BaseOptions(const sim::KeyframeMission& kfs,
                                      frontend::CoarseInformation mode) {
  robot::BaseStationOptions o;  // as the base station test: defaults, robots' recent exclusion
  o.solve_period_s = 20.0;
  o.max_verifications_per_tick = 8;
  o.frontend.coarsening.information = mode;
  for (const sim::RobotKeyframes& r : kfs.robots) {
    std::vector<Pose3> odom;
    for (const sim::SimKeyframe& k : r.keyframes) odom.push_back(k.T_odom_body);
    o.recent_keyframes_excluded[r.robot] =
        robot::RecentKeyframesExcluded(10.0, odom, o.frontend.place.recent_keyframes_excluded);
  }
  return o;
}

// (a): the batch coarse graph of the odometry and the true loop closures, least squares.
void TrueLoopClosureChi2(const World& w, const robot::BaseStationOptions& o,
                         const std::vector<Measurement>& true_lcs, Row* row) {
  PoseGraph kg;
  kg.key_format = KeyFormat::kSymbol;
  for (const sim::RobotKeyframes& r : w.kfs.robots) {
    for (size_t k = 0; k < r.keyframes.size(); ++k) {
      const GlobalPoseId id(r.robot, PoseId(k));
      kg.poses[id] = PoseNode{r.keyframes[k].T_odom_body, r.keyframes[k].keyframe.t_ns};
      if (k == 0) continue;
      Measurement m;
      m.from = GlobalPoseId(r.robot, PoseId(k - 1));
      m.to = id;
      m.T_from_to = r.keyframes[k - 1].T_odom_body.Inverse() * r.keyframes[k].T_odom_body;
      m.information = o.odometry.Information(m.T_from_to);
      m.known_inlier = true;
      kg.measurements.push_back(m);
    }
  }
  for (const Measurement& m : true_lcs) kg.measurements.push_back(m);
  Result<frontend::CoarseGraph> c = frontend::CoarsenGraph(kg, o.frontend.coarsening);
  CHORUS_CHECK_MSG(c.ok(), c.status().ToString());
  PoseGraph g = c->graph;
  // Start from the true frames (each robot's odometry moved so its first keyframe is at its true
  // pose): the least-squares optimum does not depend on it, LM just starts in its basin. Robots
  // not linked to robot 0 by a loop closure keep their first node fixed (their gauge).
  std::map<RobotId, Pose3> T_world_odom;
  for (const sim::RobotKeyframes& r : w.kfs.robots)
    T_world_odom[r.robot] =
        r.keyframes.front().T_world_body * r.keyframes.front().T_odom_body.Inverse();
  for (auto& [id, node] : g.poses)
    node.T_world_body = T_world_odom.at(id.robot) * node.T_world_body;
  std::map<RobotId, RobotId> parent;
  for (const auto& [id, node] : g.poses) parent[id.robot] = id.robot;
  auto find = [&](RobotId x) {
    while (parent[x] != x) x = parent[x];
    return x;
  };
  for (const Measurement& m : g.measurements)
    if (m.IsInterRobot()) parent[find(m.from.robot)] = find(m.to.robot);
  std::set<RobotId> roots;
  for (const auto& [id, node] : g.poses) {
    if (roots.insert(find(id.robot)).second) g.fixed.insert(id);  // first node of a component
  }
  SolverOptions so;
  so.init = InitMethod::kGraph;
  so.robust = RobustKernel::kNone;
  Result<SolveResult> r = SolvePoseGraph(g, so);
  CHORUS_CHECK_MSG(r.ok(), r.status().ToString());
  std::vector<double> lc, odom;
  for (const Measurement& m : r->graph.measurements)
    (m.IsOdometry() ? odom : lc).push_back(Chi2(m, r->graph));
  row->chi2_lcs = lc.size();
  row->lc_chi2_mean = Mean(lc);
  row->lc_chi2_median = Median(lc);
  row->odom_chi2_mean = Mean(odom);
  std::fprintf(stderr, "  (a) %s\n", r->summary.BriefReport().c_str());
}

Row Run(const World& w, frontend::CoarseInformation mode) {
  const sim::KeyframeMission& kfs = w.kfs;
  std::vector<RobotId> team;
  for (const sim::RobotKeyframes& r : kfs.robots) team.push_back(r.robot);
  const robot::BaseStationOptions o = BaseOptions(kfs, mode);
  Result<robot::BaseStation> created =
      robot::BaseStation::Create(team, w.vocabulary->num_words(), o);
  CHORUS_CHECK_MSG(created.ok(), created.status().ToString());
  robot::BaseStation& base = *created;
  // Keyframes in time order, a Tick every 0.5 mission seconds (as the base station test).
  std::vector<size_t> next(kfs.robots.size(), 0);
  std::vector<robot::BaseStationEvent> events;
  double t = 0;
  for (bool more = true; more; t += 0.5) {
    more = false;
    for (size_t r = 0; r < kfs.robots.size(); ++r) {
      const auto& list = kfs.robots[r].keyframes;
      while (next[r] < list.size() && list[next[r]].keyframe.t_ns * 1e-9 <= t) {
        Status st = base.AddKeyframe(kfs.robots[r].robot, next[r], list[next[r]].T_odom_body,
                                     list[next[r]].keyframe, t);
        CHORUS_CHECK_MSG(st.ok(), st.ToString());
        if (++next[r] == list.size())
          CHORUS_CHECK(base.EndOfStream(kfs.robots[r].robot, list.size(), t).ok());
      }
      more = more || next[r] < list.size();
    }
    CHORUS_CHECK(base.Tick(t).ok());
    for (auto& e : base.TakeEvents()) events.push_back(std::move(e));
  }
  for (int i = 0; i < 100000 && !base.Idle(); ++i, t += 0.5) {
    CHORUS_CHECK(base.Tick(t).ok());
    for (auto& e : base.TakeEvents()) events.push_back(std::move(e));
  }
  CHORUS_CHECK_MSG(base.Idle(), "base station not idle");
  const robot::BaseStationStats s = base.stats();
  std::fprintf(stderr, "  %s\n", s.BriefReport().c_str());

  Row row;
  const PoseGraph g = base.Graph();
  row.nodes = g.poses.size();
  row.verified = base.loop_closures().size();
  // The graph's loop-closure edges are the mapped loop-closure events, in order.
  std::vector<const robot::BaseStationEvent*> mapped;
  for (const auto& e : events)
    if (e.kind == robot::BaseStationEvent::Kind::kLoopClosure && !e.internal) mapped.push_back(&e);
  std::vector<Measurement> true_lcs;
  size_t k = 0;
  for (const Measurement& m : g.measurements) {
    if (m.known_inlier) continue;
    CHORUS_CHECK_MSG(
        k < mapped.size() && mapped[k]->coarse.from == m.from && mapped[k]->coarse.to == m.to,
        "loop-closure edges and events out of step");
    const Measurement& kf_level = mapped[k]->loop_closure.measurement;
    const bool truth = IsTrue(kfs, kf_level);
    const bool kept = m.weight >= 0.5;
    ++row.mapped;
    row.mapped_true += truth;
    row.kept += kept;
    row.kept_true += kept && truth;
    if (truth) true_lcs.push_back(kf_level);
    ++k;
  }
  CHORUS_CHECK(k == mapped.size());
  // Team ATE: every keyframe, one SE(3) alignment of the whole team.
  std::vector<Eigen::Vector3d> est, ref;
  for (const sim::RobotKeyframes& r : kfs.robots) {
    row.all_in_global = row.all_in_global && base.InGlobalFrame(r.robot);
    Result<Trajectory> tr = base.KeyframeTrajectory(r.robot);
    CHORUS_CHECK_MSG(tr.ok(), tr.status().ToString());
    for (size_t i = 0; i < tr->size(); ++i) {
      est.push_back((*tr)[i].T_world_body.t);
      ref.push_back(r.keyframes[i].T_world_body.t);
    }
  }
  const Alignment a = Umeyama(est, ref, AlignmentType::kSE3);
  double sum = 0;
  for (size_t i = 0; i < est.size(); ++i) sum += (a.Apply(est[i]) - ref[i]).squaredNorm();
  row.ate_m = std::sqrt(sum / static_cast<double>(est.size()));
  TrueLoopClosureChi2(w, o, true_lcs, &row);
  return row;
}

}  // namespace
}  // namespace chorus

int main(int argc, char** argv) {
  using namespace chorus;
  CLI::App app{"Coarse odometry information: crossing step vs composed chain, side by side"};
  int robots = 3;
  double path_m = 60.0;
  uint64_t seed = 213;
  double aliasing = 0.3;
  app.add_option("--robots", robots, "robots of the tunnels mission")->check(CLI::Range(1, 16));
  app.add_option("--path-length", path_m, "metres per robot");
  app.add_option("--seed", seed, "simulator seed");
  app.add_option("--aliasing", aliasing, "aliasing fraction of both landmark layers (<0: preset)");
  CLI11_PARSE(app, argc, argv);
  std::fprintf(stderr, "coarse_info_bench: tunnels, %d robots, %.0f m, seed %llu, aliasing %.2f\n",
               robots, path_m, static_cast<unsigned long long>(seed), aliasing);
  const World w = MakeWorld(robots, path_m, seed, aliasing);
  for (frontend::CoarseInformation mode :
       {frontend::CoarseInformation::kCrossingStep, frontend::CoarseInformation::kChain}) {
    std::fprintf(stderr, "model %s\n", frontend::ToString(mode));
    const Row r = Run(w, mode);
    char alias[32];
    if (aliasing < 0)
      std::snprintf(alias, sizeof(alias), "preset's");
    else
      std::snprintf(alias, sizeof(alias), "%.2f", aliasing);
    std::printf(
        "| %d x %.0f m, seed %llu, aliasing %s | %s | %zu | %zu | %zu | %zu | %zu | %zu | %.3f%s | "
        "%zu | %.1f | %.1f | %.1f |\n",
        robots, path_m, static_cast<unsigned long long>(seed), alias, frontend::ToString(mode),
        r.nodes, r.verified, r.mapped, r.mapped_true, r.kept, r.kept_true, r.ate_m,
        r.all_in_global ? "" : " (not all in the global frame)", r.chi2_lcs, r.lc_chi2_mean,
        r.lc_chi2_median, r.odom_chi2_mean);
    std::fflush(stdout);
  }
  return 0;
}
