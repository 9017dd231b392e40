#include "chorus/solver/team_solve.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "chorus/common/log.h"
#include "chorus/solver/frame_consensus.h"
#include "chorus/solver/joined_robots.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus {
namespace {

// Floors of a chain edge's standard deviations: the drift model's own floors (0.5 m, 0.02 rad)
// bound a loop closure's error, not the odometry's over a few metres (the simulator's VIO:
// 2 cm and 3 mrad per 2 m keyframe step).
constexpr double kChainFloorM = 0.02;
constexpr double kChainFloorRad = 0.003;
// GNC's mu factor per iteration at the least (GncOptions::mu_step).
constexpr double kMuStep = 2.0;
// Axis points of an anchor for the frame fit, metres from its position.
constexpr double kAxisPointM = 1.0;

// The odometry between two consecutive anchors a -> b of one robot.
Measurement Chain(const GlobalPoseId& a, const GlobalPoseId& b, const Pose3& local_a,
                  const Pose3& local_b, double path_m, const FrameDriftModel& drift) {
  Measurement m;
  m.from = a;
  m.to = b;
  m.T_from_to = local_a.Inverse() * local_b;
  m.known_inlier = true;
  const double s = std::max(path_m, 0.0);
  const double sigma_r = kChainFloorRad + drift.rotation_drift_rad_per_m * s;
  const double sigma_t = kChainFloorM + drift.translation_drift * s +
                         m.T_from_to.t.norm() * drift.rotation_drift_rad_per_m * s;
  m.information = Matrix6d::Zero();
  for (int i = 0; i < 3; ++i) {
    m.information(i, i) = 1.0 / (sigma_t * sigma_t);
    m.information(i + 3, i + 3) = 1.0 / (sigma_r * sigma_r);
  }
  return m;
}

// The rigid transform T (x, y, yaw only when planar) minimizing sum |T * local_i - world_i|^2
// over the anchors' positions and their axis points.
Pose3 FitFrame(const std::vector<Pose3>& local, const std::vector<Pose3>& world, bool planar) {
  const Eigen::Index n = static_cast<Eigen::Index>(local.size());
  Eigen::Matrix3Xd src(3, 3 * n), dst(3, 3 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Pose3& L = local[static_cast<size_t>(i)];
    const Pose3& W = world[static_cast<size_t>(i)];
    src.col(3 * i) = L.t;
    dst.col(3 * i) = W.t;
    for (int axis = 0; axis < 2; ++axis) {
      const Eigen::Vector3d e = Eigen::Vector3d::Unit(axis) * kAxisPointM;
      src.col(3 * i + 1 + axis) = L * e;
      dst.col(3 * i + 1 + axis) = W * e;
    }
  }
  const Eigen::Matrix4d M = Eigen::umeyama(src, dst, false);
  Pose3 T(Eigen::Matrix3d(M.topLeftCorner<3, 3>()), Eigen::Vector3d(M.topRightCorner<3, 1>()));
  if (planar) T = Pose3::FromXYYaw(T.t.x(), T.t.y(), T.Yaw());
  return T;
}

// The pose graph of `loops` (between aligned robots): their endpoints at `start` (else at
// their robot's aligned frame applied to their odometry-frame pose), chained per robot in
// trajectory order. `anchors`: per robot, its endpoints in that order.
PoseGraph AnchorGraph(const TeamFrameInput& in, const TeamFrames& aligned,
                      const std::vector<Measurement>& loops,
                      const std::map<GlobalPoseId, Pose3>& start, const FrameDriftModel& drift,
                      std::map<RobotId, std::vector<GlobalPoseId>>* anchors) {
  PoseGraph graph;
  graph.planar = in.planar;
  std::map<RobotId, std::vector<std::pair<int64_t, GlobalPoseId>>> ordered;
  for (const Measurement& m : loops) {
    for (const GlobalPoseId& id : {m.from, m.to}) {
      auto s = start.find(id);
      const Pose3 T = s != start.end() ? s->second
                                       : aligned.T_world_local.at(id.robot) * in.local.at(id);
      if (graph.poses.emplace(id, PoseNode{T, kNoTimestamp}).second)
        ordered[id.robot].push_back({in.order.at(id), id});
    }
    graph.measurements.push_back(m);
  }
  anchors->clear();
  for (auto& [robot, list] : ordered) {
    std::sort(list.begin(), list.end());
    std::vector<GlobalPoseId>& ids = (*anchors)[robot];
    for (const auto& [order, id] : list) ids.push_back(id);
    for (size_t i = 1; i < ids.size(); ++i)
      graph.measurements.push_back(Chain(ids[i - 1], ids[i], in.local.at(ids[i - 1]),
                                         in.local.at(ids[i]),
                                         in.path_length.at(ids[i]) - in.path_length.at(ids[i - 1]),
                                         drift));
  }
  if (anchors->count(in.reference)) graph.fixed.insert(anchors->at(in.reference).front());
  return graph;
}

// How many of `robot`'s poses in `loops` count as independent places under the alignment's
// rules (frame_consensus.h: IndependentCount).
size_t IndependentPlaces(const TeamFrameInput& in, const std::vector<Measurement>& loops,
                         RobotId robot, const RobustInitOptions& options) {
  std::vector<ConsensusCandidate> own;
  for (const Measurement& m : loops)
    for (const GlobalPoseId& id : {m.from, m.to})
      if (id.robot == robot) {
        ConsensusCandidate c;
        c.pose_index = in.order.at(id);
        c.path_length_m = in.path_length.at(id);
        own.push_back(c);
      }
  std::vector<size_t> all(own.size());
  for (size_t k = 0; k < all.size(); ++k) all[k] = k;
  return IndependentCount(all, own, Rules(options));
}

}  // namespace

Result<TeamSolve> SolveTeamFrames(const TeamFrameInput& in, const TeamFrames& aligned,
                                  const SolverOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("SolverOptions: " + why);
  if (!aligned.T_world_local.count(in.reference))
    return InvalidArgument("SolveTeamFrames: the reference robot " +
                           std::to_string(in.reference.value()) + " has no frame");
  const FrameDriftModel drift = Drift(options.robust_init);
  const double gate = ChiSquareQuantile(options.robust_init.gate_probability, 6);
  TeamSolve out;
  out.frames = aligned;

  std::vector<Measurement> gated;
  std::vector<size_t> gated_index;  // per gated loop closure: its index in in.loops
  for (size_t index = 0; index < in.loops.size(); ++index) {
    const Measurement& m = in.loops[index];
    if (!m.IsInterRobot()) continue;
    for (const GlobalPoseId& id : {m.from, m.to}) {
      auto local = in.local.find(id);
      if (local == in.local.end() || !in.order.count(id) || !in.path_length.count(id))
        return InvalidArgument("SolveTeamFrames: loop-closure endpoint " + id.ToString() +
                               " has no odometry-frame pose, order or path length");
    }
    if (!aligned.T_world_local.count(m.from.robot) || !aligned.T_world_local.count(m.to.robot))
      continue;
    ++out.num_loops;
    // The drift gate of the robust initialization: a loop closure the aligned frames place
    // beyond the drift of both robots is left out (the centralized solve starts GNC with it at
    // weight 0; here GNC's cost is what the gate saves).
    const Pose3 from = aligned.T_world_local.at(m.from.robot) * in.local.at(m.from);
    const Pose3 to = aligned.T_world_local.at(m.to.robot) * in.local.at(m.to);
    if (DriftGateSquaredResidual(m, from, to, {in.path_length.at(m.from), in.local.at(m.from).t},
                                 {in.path_length.at(m.to), in.local.at(m.to).t}, drift) > gate)
      continue;
    Measurement loop = m;
    loop.known_inlier = false;
    loop.weight = 1.0;
    gated.push_back(loop);
    gated_index.push_back(index);
  }
  out.num_within_gate = gated.size();
  if (gated.empty()) return out;

  // GNC on the loop closures within the gate.
  std::map<RobotId, std::vector<GlobalPoseId>> anchors;
  const PoseGraph graph = AnchorGraph(in, aligned, gated, {}, drift, &anchors);
  SolverOptions so = options;
  so.init = InitMethod::kGraph;
  // GNC warm-started from the aligned frames, without the chordal relaxations (a global start
  // for graphs with no initial guess), at a faster mu schedule: on the hybrid union graphs of
  // seeds 1 and 3 the frames' ATE is 4.22 / 3.99 m against 4.21 / 4.09 m with the solver's
  // schedule, in 1.64 / 0.91 s of CPU against 3.10 / 1.51 s (measured before the least-squares
  // pass below was added).
  so.gnc.chordal_each_step = false;
  so.gnc.final_chordal_restart = false;
  so.gnc.mu_step = std::max(so.gnc.mu_step, kMuStep);
  CHORUS_ASSIGN_OR_RETURN(SolveResult robust, SolvePoseGraph(graph, so));
  // Least squares on the kept ones alone, from there: the rejected loop closures' endpoints
  // would split the chains they lie on, and each split stiffens a chain (its deviation grows
  // with the path length, not its variance).
  std::vector<Measurement> kept;
  std::set<size_t> kept_index;  // into in.loops
  for (size_t k = 0; k < gated.size(); ++k)
    if (robust.weights[k] >= kKeptLoopWeight) {
      kept.push_back(gated[k]);
      kept_index.insert(gated_index[k]);
    }
  out.num_kept_loops = kept.size();
  if (kept.empty()) return out;
  std::map<GlobalPoseId, Pose3> start;
  for (const auto& [id, node] : robust.graph.poses) start[id] = node.T_world_body;
  const PoseGraph kept_graph = AnchorGraph(in, aligned, kept, start, drift, &anchors);
  out.num_anchors = kept_graph.poses.size();
  SolverOptions ls = so;
  ls.robust = RobustKernel::kNone;
  CHORUS_ASSIGN_OR_RETURN(SolveResult solved, SolvePoseGraph(kept_graph, ls));
  out.summary = robust.summary;
  out.summary.lm_iterations += solved.summary.lm_iterations;
  out.summary.total_time_s += solved.summary.total_time_s;

  // The solve holds the reference's first anchor; its other anchors move with the loop
  // closures. The reference's frame is its odometry's, so the solution is first moved by the
  // rigid transform that best maps the reference's solved anchors onto their odometry-frame
  // poses in the reference frame.
  Pose3 gauge;
  if (anchors.count(in.reference)) {
    std::vector<Pose3> solved_ref, odometry_ref;
    for (const GlobalPoseId& id : anchors.at(in.reference)) {
      solved_ref.push_back(solved.graph.pose(id));
      odometry_ref.push_back(aligned.T_world_local.at(in.reference) * in.local.at(id));
    }
    gauge = FitFrame(solved_ref, odometry_ref, in.planar);
    if (!gauge.AllFinite()) gauge = Pose3();
  }
  std::vector<RobotId> robots;
  for (const auto& [robot, T] : aligned.T_world_local) robots.push_back(robot);
  const std::set<RobotId> joined =
      JoinedRobots(solved.graph.measurements, solved.weights, in.reference, robots);
  for (const auto& [robot, list] : anchors) {
    if (robot == in.reference || !joined.count(robot)) continue;
    std::vector<Pose3> local, world;
    for (const GlobalPoseId& id : list) {
      local.push_back(in.local.at(id));
      world.push_back(gauge * solved.graph.pose(id));
    }
    const Pose3 T = FitFrame(local, world, in.planar);
    if (!T.AllFinite()) continue;
    // The frame is taken from the solve only when the robot's kept loop closures are at as
    // many independent places as the alignment accepts a frame on (RobustInitOptions::
    // min_inliers, apart by min_separation_poses and min_separation_m along its trajectory).
    if (IndependentPlaces(in, kept, robot, options.robust_init) <
        static_cast<size_t>(options.robust_init.min_inliers)) {
      out.too_few_places.insert(robot);
      continue;
    }
    // ...and only when the loop closures the alignment's frame rests on that the solve kept
    // are at min_inliers independent places too: the solve refines the alignment's hypothesis,
    // it does not replace it. (Not "half of them": the alignment's inliers agree within the
    // drift model, the solve's within the loop closures' noise; on a simulated hybrid union graph
    // the solve kept 20-37 % of them, at 33-72 % of their places, and was right.)
    auto how = std::find_if(aligned.robots.begin(), aligned.robots.end(),
                            [&](const TeamFrameRobot& r) { return r.robot == robot; });
    if (how != aligned.robots.end() && !how->inlier_loops.empty()) {
      std::vector<Measurement> still;
      for (size_t k : how->inlier_loops)
        if (kept_index.count(k)) still.push_back(in.loops[k]);
      const size_t places = IndependentPlaces(in, still, robot, options.robust_init);
      out.alignment_inliers_kept[robot] = {still.size(), how->inlier_loops.size()};
      Log().debug("team solve: robot {} kept {} of its {} alignment inliers, at {} of {} places",
                  robot.value(), still.size(), how->inlier_loops.size(), places,
                  how->independent);
      if (places < static_cast<size_t>(options.robust_init.min_inliers)) {
        out.left_hypothesis.insert(robot);
        continue;
      }
    }
    double sum = 0.0;
    for (size_t i = 0; i < local.size(); ++i) sum += (T * local[i].t - world[i].t).squaredNorm();
    out.frames.T_world_local[robot] = T;
    out.solved.insert(robot);
    out.fit_rms_m[robot] = std::sqrt(sum / static_cast<double>(local.size()));
  }
  // A robot aligned through one whose solve left its hypothesis moved with it: it keeps its
  // aligned frame too (transitively).
  for (bool grew = true; grew;) {
    grew = false;
    for (const TeamFrameRobot& r : aligned.robots) {
      if (!out.solved.count(r.robot)) continue;
      const bool through = std::any_of(r.support_robots.begin(), r.support_robots.end(),
                                       [&](RobotId s) { return out.left_hypothesis.count(s); });
      if (!through) continue;
      out.solved.erase(r.robot);
      out.fit_rms_m.erase(r.robot);
      out.frames.T_world_local[r.robot] = aligned.T_world_local.at(r.robot);
      out.left_hypothesis.insert(r.robot);
      grew = true;
    }
  }
  return out;
}

}  // namespace chorus
