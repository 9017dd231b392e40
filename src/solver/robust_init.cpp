#include "robust_init.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "chorus/common/log.h"
#include "chorus/graph/chaining.h"
#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/frame_consensus.h"
#include "chorus/solver/pose_averaging.h"
#include "chorus/solver/team_frames.h"
#include "chorus/solver/team_solve.h"

namespace chorus::solver_internal {
namespace {

// Each robot's poses in its own odometry frame: intra-robot known inliers chained from its first
// pose at the identity (the frame the distributed back-end's robots start in). Also the
// odometry path length up to each pose.
Status OwnFrames(const PoseGraph& graph, std::map<GlobalPoseId, Pose3>* local,
                 std::map<GlobalPoseId, double>* path_length) {
  PoseGraph own;
  own.planar = graph.planar;
  std::set<GlobalPoseId> referenced;
  for (const auto& [id, node] : graph.poses) referenced.insert(id);
  for (RobotId r : graph.Robots()) own.poses[graph.PosesOf(r).front()] = PoseNode{};
  for (const Measurement& m : graph.measurements)
    if (m.known_inlier && !m.IsInterRobot()) own.measurements.push_back(m);
  // Poses not reached from their robot's first pose are rooted at identity by the chaining.
  CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&own, referenced));
  for (const auto& [id, node] : own.poses) (*local)[id] = node.T_world_body;
  for (RobotId r : graph.Robots()) {
    double s = 0.0;
    const Pose3* prev = nullptr;
    for (const GlobalPoseId& id : graph.PosesOf(r)) {
      const Pose3& T = local->at(id);
      if (prev) s += (T.t - prev->t).norm();
      (*path_length)[id] = s;
      prev = &T;
    }
  }
  return Status::Ok();
}

}  // namespace

std::string RobustInitReport::Describe() const {
  TeamFrames t;
  t.robots = robots;
  return t.Describe();
}

Status RobustInitialize(PoseGraph* graph, const RobustInitOptions& options,
                        RobustInitReport* report, const SolverOptions* solver) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("RobustInitOptions: " + why);
  CHORUS_RETURN_IF_ERROR(graph->Validate());
  std::map<GlobalPoseId, Pose3> local;
  std::map<GlobalPoseId, double> path_length;
  CHORUS_RETURN_IF_ERROR(OwnFrames(*graph, &local, &path_length));
  TeamFrameInput in;
  in.robots = graph->Robots();
  // The reference robot keeps its own frame: the one with a fixed pose, else the smallest id...
  in.reference = graph->fixed.empty() ? in.robots.front() : graph->fixed.begin()->robot;
  // ...so its first pose keeps its value in the graph.
  in.T_world_reference = graph->pose(graph->PosesOf(in.reference).front());
  if (graph->fixed.size() > 1)
    Log().debug("robust init: {} fixed poses; robot {} is the reference", graph->fixed.size(),
                in.reference.value());
  for (RobotId r : in.robots) {
    int64_t i = 0;
    for (const GlobalPoseId& id : graph->PosesOf(r)) in.order[id] = i++;
  }
  for (const Measurement& m : graph->measurements)
    if (m.IsInterRobot()) in.loops.push_back(m);
  in.planar = graph->planar;
  in.path_length = path_length;
  for (const Measurement& m : in.loops)
    for (const GlobalPoseId& id : {m.from, m.to}) in.local[id] = local.at(id);
  CHORUS_ASSIGN_OR_RETURN(TeamFrames frames, AlignTeamFrames(in, options));
  if (options.solve_frames) {
    SolverOptions so = solver ? *solver : SolverOptions{};
    so.robust_init = options;
    CHORUS_ASSIGN_OR_RETURN(TeamSolve solved, SolveTeamFrames(in, frames, so));
    Log().debug("robust init: frames solved for {} robots ({} anchors; of {} loop closures, "
                "{} within the drift gate, {} kept): {}",
                solved.solved.size(), solved.num_anchors, solved.num_loops,
                solved.num_within_gate, solved.num_kept_loops, solved.summary.BriefReport());
    for (const auto& [robot, rms] : solved.fit_rms_m)
      Log().debug("robust init: robot {} frame fitted to its solved anchors, {:.2f} m RMS",
                  robot.value(), rms);
    frames = std::move(solved.frames);
  }
  RobustInitReport rep;
  rep.robots = frames.robots;
  rep.num_rejected_candidates = frames.num_rejected_candidates;
  std::set<RobotId> pending;
  for (const TeamFrameRobot& r : frames.robots)
    if (!r.aligned) {
      pending.insert(r.robot);
      // Stays in its own frame.
      frames.T_world_local[r.robot] = graph->pose(graph->PosesOf(r.robot).front());
    }
  for (auto& [id, node] : graph->poses)
    node.T_world_body = frames.T_world_local.at(id.robot) * local.at(id);

  // Which loop closures agree with the estimate within the drift model.
  const double gate = ChiSquareQuantile(options.gate_probability, 6);
  rep.consistent.assign(graph->measurements.size(), true);
  for (size_t k = 0; k < graph->measurements.size(); ++k) {
    const Measurement& m = graph->measurements[k];
    if (m.known_inlier) continue;
    const bool from_out = pending.count(m.from.robot), to_out = pending.count(m.to.robot);
    if (from_out && to_out) continue;  // between robots left out: nothing is known
    if (from_out || to_out) {
      // Between the frame and a robot left out of it: as in stage 1, where such a robot takes
      // no part in the optimization, its loop closures are not evidence the solve may pull it
      // in with (an aliased set the rules refused would otherwise drag it into a wrong frame).
      rep.consistent[k] = false;
      ++rep.num_inconsistent;
      continue;
    }
    const double r2 = DriftGateSquaredResidual(
        m, graph->pose(m.from), graph->pose(m.to), {path_length.at(m.from), local.at(m.from).t},
        {path_length.at(m.to), local.at(m.to).t}, Drift(options));
    if (r2 > gate) {
      rep.consistent[k] = false;
      ++rep.num_inconsistent;
    }
  }
  Log().debug("robust init: {}; {} loop closures outside the drift gate", rep.Describe(),
              rep.num_inconsistent);
  if (report) *report = std::move(rep);
  return Status::Ok();
}

}  // namespace chorus::solver_internal
