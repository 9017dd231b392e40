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

FrameDriftModel Drift(const RobustInitOptions& o) {
  return {o.translation_floor_m, o.translation_drift, o.rotation_floor_rad,
          o.rotation_drift_rad_per_m};
}

FrameHypothesisRules Rules(const RobustInitOptions& o) {
  FrameHypothesisRules r;
  r.min_inliers = o.min_inliers;
  r.min_separation_poses = o.min_separation_poses;
  r.min_separation_m = o.min_separation_m;
  r.single_revisit_min_inliers = o.single_revisit_min_inliers;
  r.single_revisit_max_competitor_ratio = o.single_revisit_max_competitor_ratio;
  return r;
}

}  // namespace

std::string RobustInitReport::Describe() const {
  std::ostringstream os;
  for (size_t i = 0; i < robots.size(); ++i) {
    const Robot& r = robots[i];
    if (i) os << ", ";
    os << "robot " << r.robot.value();
    if (i == 0) os << " (reference)";
    else if (r.aligned)
      os << ": " << r.inliers << "/" << r.candidates << " (" << r.independent << " independent"
         << (r.acceptance == FrameAcceptance::kSingleRevisit ? ", single revisit)" : ")");
    else os << ": not aligned (" << r.inliers << "/" << r.candidates << ")";
  }
  return os.str();
}

Status RobustInitialize(PoseGraph* graph, const RobustInitOptions& options,
                        RobustInitReport* report) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("RobustInitOptions: " + why);
  CHORUS_RETURN_IF_ERROR(graph->Validate());
  std::map<GlobalPoseId, Pose3> local;
  std::map<GlobalPoseId, double> path_length;
  CHORUS_RETURN_IF_ERROR(OwnFrames(*graph, &local, &path_length));
  const std::vector<RobotId> robots = graph->Robots();
  RobustInitReport rep;
  std::map<RobotId, Pose3> T_world_local;  // aligned robots
  // The reference robot keeps its own frame: the one with a fixed pose, else the smallest id.
  const RobotId reference = graph->fixed.empty() ? robots.front() : graph->fixed.begin()->robot;
  // ...so its first pose keeps its value in the graph.
  T_world_local[reference] = graph->pose(graph->PosesOf(reference).front());
  rep.robots.push_back({reference, 0, 0, true, 0, FrameAcceptance::kRejected});
  if (graph->fixed.size() > 1)
    Log().debug("robust init: {} fixed poses; robot {} is the reference", graph->fixed.size(),
                reference.value());

  PoseAveragingOptions avg;
  avg.kernel = options.alignment == FrameAlignment::kAveraging ? RobustKernel::kTls
                                                                 : RobustKernel::kNone;
  avg.noise_bound_probability = options.noise_bound_probability;
  const FrameHypothesisRules rules = Rules(options);
  std::map<GlobalPoseId, int64_t> order;  // index of each pose along its robot's trajectory
  for (RobotId r : robots) {
    int64_t i = 0;
    for (const GlobalPoseId& id : graph->PosesOf(r)) order[id] = i++;
  }
  std::set<RobotId> pending(robots.begin(), robots.end());
  pending.erase(reference);
  // The frame of robot r from its loop closures with the robots in `frames`.
  struct Estimate {
    PoseAverage average;
    size_t candidates = 0;
    size_t support = 0;     // independent inliers: what ranks the robots
    FrameAcceptance acceptance = FrameAcceptance::kRejected;
    std::set<RobotId> support_robots;  // robots whose loop closures are among the inliers
  };
  auto estimate = [&](RobotId r, const std::map<RobotId, Pose3>& frames) -> Result<Estimate> {
    std::vector<Pose3> candidates;
    std::vector<Matrix6d> information;
    std::vector<ConsensusCandidate> consensus;
    std::vector<RobotId> other_robot;  // per candidate
    for (const Measurement& m : graph->measurements) {
      if (!m.IsInterRobot()) continue;
      const bool mine_is_from = m.from.robot == r;
      if (!mine_is_from && m.to.robot != r) continue;
      const GlobalPoseId& mine = mine_is_from ? m.from : m.to;
      const GlobalPoseId& other = mine_is_from ? m.to : m.from;
      auto aligned = frames.find(other.robot);
      if (aligned == frames.end()) continue;
      const Pose3 T_world_other = aligned->second * local.at(other);
      const Pose3& T_local_mine = local.at(mine);
      const Pose3 T0 = FrameCandidate(m, mine_is_from, T_world_other, T_local_mine);
      Matrix6d info;
      // The drift of both robots' odometry up to the poses involved.
      if (!FrameCandidateInformation(m, mine_is_from, T_world_other, T_local_mine,
                                     path_length.at(mine) + path_length.at(other),
                                     Drift(options), T0, &info))
        continue;
      candidates.push_back(T0);
      information.push_back(info);
      consensus.push_back({T0, T_local_mine, path_length.at(mine), order.at(mine), info});
      other_robot.push_back(other.robot);
    }
    if (candidates.empty()) return Estimate{};
    Estimate e;
    e.candidates = candidates.size();
    if (options.alignment == FrameAlignment::kAveraging) {
      CHORUS_ASSIGN_OR_RETURN(e.average, AveragePoses(candidates, information, avg));
      e.support = e.average.inliers.size();
      e.acceptance = AcceptFrame(e.average.inliers.size(), e.support, 0, rules, false);
    } else {
      // The hypotheses and acceptance rules of the distributed back-end's stage 1.
      CHORUS_ASSIGN_OR_RETURN(FrameConsensus fc,
                              EvaluateFrameHypotheses(consensus, Drift(options), rules, avg));
      e.average.T = fc.T_world_local;
      e.average.inliers = fc.best.members;
      e.support = fc.best.independent;
      e.acceptance = fc.acceptance;
    }
    for (size_t k : e.average.inliers) e.support_robots.insert(other_robot[k]);
    return e;
  };
  std::map<RobotId, Estimate> accepted;  // how each aligned robot (not the reference) was
  auto set_frame = [&](RobotId r, const Estimate& e) {
    Pose3 T = e.average.T;
    if (graph->planar) T = Pose3::FromXYYaw(T.t.x(), T.t.y(), T.Yaw());
    T_world_local[r] = T;
    accepted[r] = e;
  };
  auto accept = [&](RobotId r, const Estimate& e) {
    set_frame(r, e);
    rep.robots.push_back(
        {r, e.candidates, e.average.inliers.size(), true, e.support, e.acceptance});
    pending.erase(r);
  };
  // Stage 1 re-checks a frame accepted on a single revisit as evidence arrives and re-aligns
  // (or re-estimates) it once the best hypothesis has min_inliers independent members; its
  // waves see only the robots aligned before. This one-shot counterpart, on the final graph:
  // each robot accepted on a single revisit, and each robot whose frame was derived from one
  // that moved, is estimated again against every aligned robot except those aligned through
  // it, and takes that frame when it is accepted on independent evidence (a moved robot's
  // dependants: on either rule). A few passes, until nothing moves.
  auto Recheck = [&]() -> Status {
    auto through = [&](RobotId r) {  // robots aligned through r, transitively
      std::set<RobotId> out{r};
      for (bool grew = true; grew;) {
        grew = false;
        for (const auto& [q, e] : accepted)
          if (!out.count(q))
            for (RobotId s : e.support_robots)
              if (out.count(s)) {
                out.insert(q);
                grew = true;
                break;
              }
      }
      return out;
    };
    std::set<RobotId> moved_from;  // robots whose frame depends on one that moved
    for (int pass = 0; pass < 3; ++pass) {
      bool moved = false;
      for (const RobustInitReport::Robot& robot : rep.robots) {
        const RobotId r = robot.robot;
        auto it = accepted.find(r);
        if (it == accepted.end()) continue;
        const bool dependant = moved_from.count(r) > 0;
        if (it->second.acceptance != FrameAcceptance::kSingleRevisit && !dependant) continue;
        const std::set<RobotId> excluded = through(r);
        std::map<RobotId, Pose3> frames;
        for (const auto& [q, T] : T_world_local)
          if (!excluded.count(q)) frames[q] = T;
        CHORUS_ASSIGN_OR_RETURN(Estimate e, estimate(r, frames));
        moved_from.erase(r);
        if (!(e.acceptance == FrameAcceptance::kIndependent ||
              (dependant && e.acceptance != FrameAcceptance::kRejected)))
          continue;
        const Pose3 old = T_world_local.at(r);
        set_frame(r, e);
        const Pose3& now = T_world_local.at(r);
        const bool far = (old.t - now.t).norm() > options.translation_floor_m ||
                         Eigen::AngleAxisd(old.q.inverse() * now.q).angle() >
                             options.rotation_floor_rad;
        if (!far) continue;
        Log().debug("robust init: robot {} re-aligned ({} independent)", r.value(), e.support);
        moved = true;
        for (RobotId q : excluded)
          if (q != r) moved_from.insert(q);
      }
      if (!moved) break;
    }
    return Status::Ok();
  };
  while (!pending.empty()) {
    // kWaves: every pending robot against the robots aligned in earlier waves (what the
    // distributed back-end's stage 1 does when the whole team is connected); kGreedy: only
    // the best supported robot, against every robot aligned so far.
    const std::map<RobotId, Pose3> frames = T_world_local;
    std::vector<std::pair<RobotId, Estimate>> ok;
    for (RobotId r : pending) {
      CHORUS_ASSIGN_OR_RETURN(Estimate e, estimate(r, frames));
      if (e.candidates == 0 || e.acceptance == FrameAcceptance::kRejected) continue;
      ok.emplace_back(r, std::move(e));
    }
    if (ok.empty()) break;
    if (options.order == AlignmentOrder::kWaves) {
      for (const auto& [r, e] : ok) accept(r, e);
      continue;
    }
    size_t best = 0;
    for (size_t i = 1; i < ok.size(); ++i)
      if (ok[i].second.support > ok[best].second.support ||
          (ok[i].second.support == ok[best].second.support &&
           ok[i].second.average.inliers.size() > ok[best].second.average.inliers.size()))
        best = i;
    accept(ok[best].first, ok[best].second);
  }
  CHORUS_RETURN_IF_ERROR(Recheck());
  for (auto& robot : rep.robots) {
    auto it = accepted.find(robot.robot);
    if (it == accepted.end()) continue;
    robot = {robot.robot, it->second.candidates, it->second.average.inliers.size(), true,
             it->second.support, it->second.acceptance};
    rep.num_rejected_candidates += it->second.candidates - it->second.average.inliers.size();
  }
  for (RobotId r : pending) {
    rep.robots.push_back({r, 0, 0, false, 0, FrameAcceptance::kRejected});
    T_world_local[r] = graph->pose(graph->PosesOf(r).front());  // stays in its own frame
  }
  for (auto& [id, node] : graph->poses)
    node.T_world_body = T_world_local.at(id.robot) * local.at(id);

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
