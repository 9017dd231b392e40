// BaseStation: the merged coarse graph, centralized solves, estimates and trajectories.

#include <algorithm>
#include <cmath>

#include "base_station_impl.h"
#include "chorus/common/check.h"
#include "chorus/common/log.h"
#include "chorus/solver/joined_robots.h"

namespace chorus::robot {

Status BaseStation::Impl::AddNodeEdges(RobotId robot, size_t index) {
  BaseRobot& r = robots.at(robot);
  const BaseKeyframe& kf = r.keyframes[index];
  if (index > 0 && r.keyframes[index - 1].anchor.node == kf.anchor.node) return Status::Ok();
  changed = true;
  if (index == 0) return Status::Ok();
  // The odometry edge into the new node: the keyframe steps from the previous node's anchor
  // keyframe composed with their covariance (options.frontend.coarsening.information).
  Result<Measurement> m = r.coarsener.NodeOdometry(kf.anchor.node.pose.value(),
                                                   frontend::StepsFromModel(options.odometry));
  if (!m.ok()) {
    return Status(m.status().code(), "base station: robot " + std::to_string(robot.value()) +
                                         " keyframe " + std::to_string(index) + ": " +
                                         m.status().message());
  }
  edges.push_back({*m, std::nullopt});
  return Status::Ok();
}

void BaseStation::Impl::AddLoopClosure(const frontend::LoopClosure& lc, double now_s) {
  BaseStationEvent e;
  e.kind = BaseStationEvent::Kind::kLoopClosure;
  e.t_s = now_s;
  e.loop_closure = lc;
  if (lc.from_anchor.node == lc.to_anchor.node) {
    e.internal = true;
    ++stats.loop_closures_internal;
  } else {
    // Every keyframe is here: both offsets carry their within-node chains.
    const frontend::StepSource steps = frontend::StepsFromModel(options.odometry);
    const Measurement& m = lc.measurement;
    Result<frontend::ChainedPose> a =
        robots.at(m.from.robot).coarsener.ChainInNode(m.from.pose, steps);
    Result<frontend::ChainedPose> b = robots.at(m.to.robot).coarsener.ChainInNode(m.to.pose, steps);
    CHORUS_CHECK_MSG(a.ok() && b.ok(), "base station: a verified keyframe is not coarsened");
    Result<Measurement> mapped =
        frontend::MapMeasurement(m, lc.from_anchor, a->covariance, lc.to_anchor, b->covariance);
    Measurement coarse;
    if (mapped.ok()) {
      coarse = *mapped;
    } else {  // a numerically degenerate information: exact offsets, said in the log
      Log().warn("base station: loop closure {}:{} mapped with exact offsets: {}",
                 lc.id.verifier.value(), lc.id.seq, mapped.status().message());
      coarse = frontend::MapMeasurement(m, lc.from_anchor, lc.to_anchor);
    }
    coarse.known_inlier = false;
    coarse.weight = 1.0;
    edges.push_back({coarse, lc.id});
    e.coarse = coarse;
    changed = true;
  }
  events.push_back(std::move(e));
}

PoseGraph BaseStation::Impl::BuildGraph() const {
  PoseGraph g;
  g.key_format = KeyFormat::kSymbol;
  for (const auto& [id, r] : robots) {
    const std::vector<Pose3>& nodes = r.coarsener.node_poses();
    for (size_t k = 0; k < nodes.size(); ++k)
      g.poses[GlobalPoseId(id, PoseId(k))] = PoseNode{nodes[k], r.node_t_ns[k]};
  }
  for (const BaseEdge& e : edges) {
    g.measurements.push_back(e.measurement);
    g.measurements.back().weight = 1.0;
  }
  const GlobalPoseId first(team.front(), PoseId(0));
  if (g.HasPose(first)) g.fixed.insert(first);
  return g;
}

Status BaseStation::Impl::Solve(double now_s) {
  changed = false;
  const PoseGraph g = BuildGraph();
  if (g.poses.empty()) return Status::Ok();
  Result<SolveResult> r = SolvePoseGraph(g, solver);
  if (!r.ok()) {
    return Status(r.status().code(), "base station: centralized solve at mission time " +
                                         std::to_string(now_s) + " s: " + r.status().message());
  }
  solved.clear();
  for (const auto& [id, node] : r->graph.poses) solved[id] = node.T_world_body;
  solved_weights = r->weights;
  solved_edges = g.measurements.size();

  BaseSolveRecord rec;
  for (size_t k = 0; k < edges.size() && k < r->weights.size(); ++k) {
    if (!edges[k].loop_closure) continue;
    ++rec.loop_closures;
    ++(r->weights[k] >= kKeptLoopWeight ? rec.inliers : rec.outliers);
  }
  // The global frame: the smallest robot's component through the inter-robot loop closures kept.
  in_global.clear();
  if (g.HasPose(GlobalPoseId(team.front(), PoseId(0))))
    for (RobotId id : JoinedRobots(g.measurements, r->weights, team.front(), team))
      if (robots.at(id).coarsener.num_nodes() > 0) in_global.insert(id);
  const SolverSummary& s = r->summary;
  rec.index = stats.solves.size() + 1;
  rec.mission_t_s = now_s;
  rec.poses = g.poses.size();
  rec.measurements = g.measurements.size();
  rec.lm_iterations = s.lm_iterations;
  rec.gnc_iterations = s.gnc_iterations;
  rec.time_s = s.total_time_s;
  rec.init_time_s = s.init_time_s;
  rec.stop_reason = s.stop_reason;
  rec.in_global_frame = in_global;
  rec.brief = s.BriefReport();
  stats.solves.push_back(rec);
  BaseStationEvent e;
  e.kind = BaseStationEvent::Kind::kSolve;
  e.t_s = now_s;
  e.solve = rec;
  events.push_back(std::move(e));
  return Status::Ok();
}

Pose3 BaseStation::Impl::Estimate(const GlobalPoseId& node) const {
  auto it = solved.find(node);
  if (it != solved.end()) return it->second;
  const BaseRobot& r = robots.at(node.robot);
  const std::vector<Pose3>& odom = r.coarsener.node_poses();
  // Continue from the robot's last solved node (solved nodes are a prefix of the robot's).
  for (uint64_t j = node.pose.value(); j-- > 0;) {
    auto s = solved.find(GlobalPoseId(node.robot, PoseId(j)));
    if (s != solved.end()) return s->second * (odom[j].Inverse() * odom[node.pose.value()]);
  }
  return odom[node.pose.value()];
}

PoseGraph BaseStation::Graph() const {
  const Impl& d = *impl_;
  PoseGraph g = d.BuildGraph();
  for (auto& [id, node] : g.poses) node.T_world_body = d.Estimate(id);
  for (size_t k = 0; k < g.measurements.size() && k < d.solved_edges && k < d.solved_weights.size();
       ++k)
    g.measurements[k].weight = d.solved_weights[k];
  return g;
}

Trajectory BaseStation::CoarseTrajectory(RobotId robot) const {
  const Impl& d = *impl_;
  Trajectory t;
  auto it = d.robots.find(robot);
  if (it == d.robots.end()) return t;
  for (size_t k = 0; k < it->second.coarsener.num_nodes(); ++k)
    t.push_back({it->second.node_t_ns[k], d.Estimate(GlobalPoseId(robot, PoseId(k)))});
  return t;
}

Result<Trajectory> BaseStation::KeyframeTrajectory(RobotId robot) const {
  const Impl& d = *impl_;
  auto it = d.robots.find(robot);
  if (it == d.robots.end())
    return InvalidArgument("base station: robot " + std::to_string(robot.value()) +
                           " not in the team");
  const BaseRobot& r = it->second;
  std::map<GlobalPoseId, frontend::CoarseAnchor> anchors;
  for (size_t k = 0; k < r.keyframes.size(); ++k)
    anchors[GlobalPoseId(robot, PoseId(k))] = r.keyframes[k].anchor;
  std::map<GlobalPoseId, PoseNode> nodes;
  for (size_t k = 0; k < r.coarsener.num_nodes(); ++k) {
    const GlobalPoseId id(robot, PoseId(k));
    nodes[id] = PoseNode{d.Estimate(id), r.node_t_ns[k]};
  }
  CHORUS_ASSIGN_OR_RETURN(auto poses, frontend::RecoverKeyframePoses(anchors, nodes));
  Trajectory t;
  t.reserve(r.keyframes.size());
  for (size_t k = 0; k < r.keyframes.size(); ++k)
    t.push_back({r.keyframes[k].keyframe.t_ns, poses.at(GlobalPoseId(robot, PoseId(k)))});
  return t;
}

bool BaseStation::InGlobalFrame(RobotId robot) const { return impl_->in_global.count(robot) > 0; }

}  // namespace chorus::robot
