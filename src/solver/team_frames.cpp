#include "chorus/solver/team_frames.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <functional>
#include <limits>
#include <sstream>

#include "chorus/common/log.h"
#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus {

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

std::string TeamFrames::Describe() const {
  std::ostringstream os;
  for (size_t i = 0; i < robots.size(); ++i) {
    const TeamFrameRobot& r = robots[i];
    if (i) os << ", ";
    os << "robot " << r.robot.value();
    if (i == 0)
      os << " (reference)";
    else if (r.aligned)
      os << ": " << r.inliers << "/" << r.candidates << " (" << r.independent << " independent"
         << (r.acceptance == FrameAcceptance::kSingleRevisit ? ", single revisit)" : ")");
    else
      os << ": not aligned (" << r.inliers << "/" << r.candidates << ")";
  }
  return os.str();
}

namespace {

constexpr size_t kStrongest = std::numeric_limits<size_t>::max();

// The frame of one robot from its loop closures with the robots of a set of frames.
struct Estimate {
  PoseAverage average;
  size_t candidates = 0;
  size_t support = 0;  // independent inliers: what ranks the robots
  FrameAcceptance acceptance = FrameAcceptance::kRejected;
  std::set<RobotId> support_robots;
  std::vector<size_t> inlier_loops;  // indices into TeamFrameInput::loops
};

class Aligner {
 public:
  Aligner(const TeamFrameInput& in, const RobustInitOptions& o) : in_(in), o_(o) {
    avg_.kernel =
        o.alignment == FrameAlignment::kAveraging ? RobustKernel::kTls : RobustKernel::kNone;
    avg_.noise_bound_probability = o.noise_bound_probability;
    rules_ = Rules(o);
    for (size_t k = 0; k < in.loops.size(); ++k) {
      const Measurement& m = in.loops[k];
      if (!m.IsInterRobot()) continue;
      by_robot_[m.from.robot].push_back(k);
      by_robot_[m.to.robot].push_back(k);
    }
  }

  Result<Estimate> Run(RobotId r, const std::map<RobotId, Pose3>& frames) const {
    std::vector<Pose3> candidates;
    std::vector<Matrix6d> information;
    std::vector<ConsensusCandidate> consensus;
    std::vector<RobotId> other_robot;  // per candidate
    std::vector<size_t> loop_index;    // per candidate: into in_.loops
    auto loops = by_robot_.find(r);
    if (loops == by_robot_.end()) return Estimate{};
    for (size_t k : loops->second) {
      const Measurement& m = in_.loops[k];
      const bool mine_is_from = m.from.robot == r;
      const GlobalPoseId& mine = mine_is_from ? m.from : m.to;
      const GlobalPoseId& other = mine_is_from ? m.to : m.from;
      auto aligned = frames.find(other.robot);
      if (aligned == frames.end()) continue;
      const Pose3 T_world_other = aligned->second * in_.local.at(other);
      const Pose3& T_local_mine = in_.local.at(mine);
      const Pose3 T0 = FrameCandidate(m, mine_is_from, T_world_other, T_local_mine);
      Matrix6d info;
      // The drift of both robots' odometry up to the poses involved.
      if (!FrameCandidateInformation(m, mine_is_from, T_world_other, T_local_mine,
                                     in_.path_length.at(mine) + in_.path_length.at(other),
                                     Drift(o_), T0, &info))
        continue;
      candidates.push_back(T0);
      information.push_back(info);
      consensus.push_back({T0, T_local_mine, in_.path_length.at(mine), in_.order.at(mine), info});
      other_robot.push_back(other.robot);
      loop_index.push_back(k);
    }
    if (candidates.empty()) return Estimate{};
    Estimate e;
    e.candidates = candidates.size();
    if (o_.alignment == FrameAlignment::kAveraging) {
      CHORUS_ASSIGN_OR_RETURN(e.average, AveragePoses(candidates, information, avg_));
      e.support = e.average.inliers.size();
      e.acceptance = AcceptFrame(e.average.inliers.size(), e.support, 0, rules_, false);
    } else {
      // The hypotheses and acceptance rules of the distributed back-end's stage 1.
      CHORUS_ASSIGN_OR_RETURN(FrameConsensus fc,
                              EvaluateFrameHypotheses(consensus, Drift(o_), rules_, avg_));
      e.average.T = fc.T_world_local;
      e.average.inliers = fc.best.members;
      e.support = fc.best.independent;
      e.acceptance = fc.acceptance;
    }
    for (size_t k : e.average.inliers) {
      e.support_robots.insert(other_robot[k]);
      e.inlier_loops.push_back(loop_index[k]);
    }
    return e;
  }

 private:
  const TeamFrameInput& in_;
  const RobustInitOptions& o_;
  PoseAveragingOptions avg_;
  FrameHypothesisRules rules_;
  std::map<RobotId, std::vector<size_t>> by_robot_;  // loop closures touching each robot
};

}  // namespace

Result<TeamFrames> AlignTeamFrames(const TeamFrameInput& in, const RobustInitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("RobustInitOptions: " + why);
  const std::set<RobotId> robots(in.robots.begin(), in.robots.end());
  if (!robots.count(in.reference))
    return InvalidArgument("reference robot " + std::to_string(in.reference.value()) +
                           " is not among the robots to align");
  for (const Measurement& m : in.loops)
    for (const GlobalPoseId& id : {m.from, m.to})
      if (!in.local.count(id) || !in.path_length.count(id) || !in.order.count(id))
        return NotFound("loop closure " + m.from.ToString() + " -> " + m.to.ToString() +
                        ": no odometry pose, path length or index for " + id.ToString());
  const Aligner aligner(in, options);
  TeamFrames out;
  std::map<RobotId, Pose3>& T_world_local = out.T_world_local;
  T_world_local[in.reference] = in.T_world_reference;
  out.robots.push_back({in.reference, 0, 0, true, 0, FrameAcceptance::kRejected, {}, {}});
  std::set<RobotId> pending = robots;
  pending.erase(in.reference);

  std::map<RobotId, Estimate> accepted;  // how each aligned robot (not the reference) was
  auto set_frame = [&](RobotId r, const Estimate& e) {
    Pose3 T = e.average.T;
    if (in.planar) T = Pose3::FromXYYaw(T.t.x(), T.t.y(), T.Yaw());
    T_world_local[r] = T;
    accepted[r] = e;
  };
  auto accept = [&](RobotId r, const Estimate& e) {
    set_frame(r, e);
    out.robots.push_back({r, e.candidates, e.average.inliers.size(), true, e.support, e.acceptance,
                          e.support_robots, e.inlier_loops});
    pending.erase(r);
  };
  // Either order judges a robot against the robots aligned before it only. This one-shot re-check
  // (the counterpart of stage 1's re-check as evidence arrives): each robot accepted on a single
  // revisit, and each robot whose frame was derived from one that moved, is estimated again
  // against every aligned robot except those aligned through it, and takes that frame when it
  // is accepted on independent evidence (a moved robot's dependants: on either rule). A few
  // passes, until nothing moves.
  auto recheck = [&]() -> Status {
    auto through = [&](RobotId r) {  // robots aligned through r, transitively
      std::set<RobotId> result{r};
      for (bool grew = true; grew;) {
        grew = false;
        for (const auto& [q, e] : accepted)
          if (!result.count(q))
            for (RobotId s : e.support_robots)
              if (result.count(s)) {
                result.insert(q);
                grew = true;
                break;
              }
      }
      return result;
    };
    // The weakest link of a robot's frame (stage 1's frame root): the members of the single
    // revisit it hangs on, or kStrongest when every link back to the reference had independent
    // evidence; redundant support hangs on the strongest supporter.
    std::set<RobotId> visiting;
    std::function<size_t(RobotId)> root = [&](RobotId q) -> size_t {
      if (q == in.reference) return kStrongest;
      auto it = accepted.find(q);
      if (it == accepted.end() || visiting.count(q)) return 0;
      visiting.insert(q);
      size_t best = 0;
      for (RobotId s : it->second.support_robots) best = std::max(best, root(s));
      if (it->second.acceptance == FrameAcceptance::kSingleRevisit)
        best = std::min(best, it->second.average.inliers.size());
      visiting.erase(q);
      return best;
    };
    std::set<RobotId> moved_from;  // robots whose frame depends on one that moved
    for (int pass = 0; pass < 3; ++pass) {
      bool moved = false;
      for (const TeamFrameRobot& robot : out.robots) {
        const RobotId r = robot.robot;
        auto it = accepted.find(r);
        if (it == accepted.end()) continue;
        const bool dependant = moved_from.count(r) > 0;
        if (it->second.acceptance != FrameAcceptance::kSingleRevisit && !dependant) continue;
        const std::set<RobotId> excluded = through(r);
        // A robot hanging on a revisit counts only robots on stronger roots: two robots on
        // rival revisits (one of them aliased) would otherwise pull each other into their frames.
        const size_t own_root = root(r);
        std::map<RobotId, Pose3> frames;
        for (const auto& [q, T] : T_world_local)
          if (!excluded.count(q) && (own_root == kStrongest || root(q) > own_root)) frames[q] = T;
        CHORUS_ASSIGN_OR_RETURN(Estimate e, aligner.Run(r, frames));
        moved_from.erase(r);
        if (!(e.acceptance == FrameAcceptance::kIndependent ||
              (dependant && e.acceptance != FrameAcceptance::kRejected)))
          continue;
        const Pose3 old = T_world_local.at(r);
        set_frame(r, e);
        const Pose3& now = T_world_local.at(r);
        const bool far =
            (old.t - now.t).norm() > options.translation_floor_m ||
            Eigen::AngleAxisd(old.q.inverse() * now.q).angle() > options.rotation_floor_rad;
        if (!far) continue;
        Log().debug("team frames: robot {} re-aligned ({} independent)", r.value(), e.support);
        moved = true;
        for (RobotId q : excluded)
          if (q != r) moved_from.insert(q);
      }
      if (!moved) break;
    }
    return Status::Ok();
  };
  while (!pending.empty()) {
    // kGreedy (the default): only the best supported robot, against every robot aligned so
    // far; kWaves: every pending robot against the robots aligned in earlier waves.
    const std::map<RobotId, Pose3> frames = T_world_local;
    std::vector<std::pair<RobotId, Estimate>> ok;
    for (RobotId r : pending) {
      CHORUS_ASSIGN_OR_RETURN(Estimate e, aligner.Run(r, frames));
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
  CHORUS_RETURN_IF_ERROR(recheck());
  for (TeamFrameRobot& robot : out.robots) {
    auto it = accepted.find(robot.robot);
    if (it == accepted.end()) continue;
    const Estimate& e = it->second;
    robot = {robot.robot, e.candidates, e.average.inliers.size(), true, e.support,
             e.acceptance, e.support_robots, e.inlier_loops};
    out.num_rejected_candidates += e.candidates - e.average.inliers.size();
  }
  for (RobotId r : pending)
    out.robots.push_back({r, 0, 0, false, 0, FrameAcceptance::kRejected, {}, {}});
  return out;
}

}  // namespace chorus
