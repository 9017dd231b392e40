#include "frame_init.h"

#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/frame_consensus.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus::distributed {
namespace {

// What stage 1 needs of a candidate besides its consensus fields (kept in a parallel vector).
struct Candidate {
  size_t measurement = 0;
  GlobalPoseId mine, other;
};

std::string Count(size_t inliers, size_t independent) {
  return std::to_string(inliers) + " (" + std::to_string(independent) + " independent)";
}

}  // namespace

FrameDriftModel Drift(const FrameInitOptions& o) {
  return {o.translation_floor_m, o.translation_drift, o.rotation_floor_rad,
          o.rotation_drift_rad_per_m};
}

FrameHypothesisRules Rules(const FrameInitOptions& o) {
  FrameHypothesisRules r;
  r.min_inliers = o.min_inliers;
  r.min_separation_poses = o.min_separation_poses;
  r.min_separation_m = o.min_separation_m;
  r.single_revisit_min_inliers = o.single_revisit_min_inliers;
  r.single_revisit_max_competitor_ratio = o.single_revisit_max_competitor_ratio;
  return r;
}

Result<FrameEstimate> EstimateFrame(RobotId self, const PoseGraph& graph,
                                    const std::map<GlobalPoseId, Pose3>& neighbor_poses,
                                    const std::map<GlobalPoseId, PoseOdometry>& neighbor_odometry,
                                    const FrameInitOptions& options, const FrameContext& context) {
  auto local = [&](const GlobalPoseId& id) -> const Pose3* {
    if (!context.local_poses) return graph.HasPose(id) ? &graph.pose(id) : nullptr;
    auto it = context.local_poses->find(id);
    return it == context.local_poses->end() ? nullptr : &it->second;
  };
  // Odometry path length from the first own pose, and the index, of each own pose.
  std::map<GlobalPoseId, double> path_length;
  std::map<GlobalPoseId, int64_t> order;
  {
    double s = 0.0;
    const Pose3* prev = nullptr;
    for (const GlobalPoseId& id : graph.PosesOf(self)) {
      const Pose3* T = local(id);
      if (!T) return NotFound("frame initialization: no odometry-frame pose for " + id.ToString());
      if (context.odometry) {
        auto it = context.odometry->find(id);
        if (it == context.odometry->end())
          return NotFound("frame initialization: no odometry facts for " + id.ToString());
        s = it->second.path_length_m;
      } else if (prev) {
        s += (T->t - prev->t).norm();
      }
      path_length[id] = s;
      order[id] = int64_t(order.size());
      prev = T;
    }
  }
  const FrameDriftModel drift = Drift(options);
  std::vector<Candidate> c;
  std::vector<ConsensusCandidate> consensus;  // parallel to c
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (!m.IsInterRobot()) continue;
    const bool mine_is_from = m.from.robot == self;
    if (!mine_is_from && m.to.robot != self) continue;
    const GlobalPoseId& mine = mine_is_from ? m.from : m.to;
    const GlobalPoseId& other = mine_is_from ? m.to : m.from;
    if (context.excluded.count(other.robot)) continue;
    auto it = neighbor_poses.find(other);
    if (it == neighbor_poses.end() || !path_length.count(mine)) continue;
    Candidate cand;
    cand.measurement = k;
    cand.mine = mine;
    cand.other = other;
    ConsensusCandidate cc;
    cc.T_local_mine = *local(mine);
    cc.T_world_local = FrameCandidate(m, mine_is_from, it->second, cc.T_local_mine);
    cc.path_length_m = path_length[mine];
    cc.pose_index = order[mine];
    auto other_odometry = neighbor_odometry.find(other);
    const double s_other =
        other_odometry == neighbor_odometry.end() ? 0.0 : other_odometry->second.path_length_m;
    if (!FrameCandidateInformation(m, mine_is_from, it->second, cc.T_local_mine,
                                   cc.path_length_m + s_other, drift, cc.T_world_local,
                                   &cc.information))
      continue;
    c.push_back(cand);
    consensus.push_back(cc);
  }
  FrameEstimate out;
  out.candidates = c.size();
  if (c.empty()) {
    out.message = "no inter-robot loop closure with a robot in the global frame";
    return out;
  }
  const FrameHypothesisRules rules = Rules(options);
  FrameHypothesis best;
  if (options.method == FrameInitMethod::kAveraging) {
    std::vector<Pose3> T;
    std::vector<Matrix6d> w;
    for (const ConsensusCandidate& k : consensus) {
      T.push_back(k.T_world_local);
      w.push_back(k.information);
    }
    CHORUS_ASSIGN_OR_RETURN(PoseAverage avg, AveragePoses(T, w, options.averaging));
    best.members = avg.inliers;
    best.independent = best.members.size();
    out.T_world_local = avg.T;
    out.acceptance = AcceptFrame(best.members.size(), best.independent, 0, rules, false);
  } else {
    // The hypotheses and their rules (solver/frame_consensus.h, shared with the centralized
    // robust initialization).
    CHORUS_ASSIGN_OR_RETURN(FrameConsensus fc,
                            EvaluateFrameHypotheses(consensus, drift, rules, options.averaging));
    best = std::move(fc.best);
    out.T_world_local = fc.T_world_local;
    out.competitor_inliers = fc.competitor.members.size();
    out.competitor_independent = fc.competitor.independent;
    out.acceptance = fc.acceptance;
  }
  out.inliers = best.members.size();
  out.independent = best.independent;
  for (size_t k : best.members) out.support_robots.insert(c[k].other.robot);
  out.accepted = out.acceptance != FrameAcceptance::kRejected;
  if (out.acceptance == FrameAcceptance::kSingleRevisit) {
    out.critical_robots = out.support_robots;
  } else if (out.accepted) {
    for (RobotId r : out.support_robots) {
      std::vector<size_t> without;
      for (size_t k : best.members)
        if (c[k].other.robot != r) without.push_back(k);
      if (int(IndependentCount(without, consensus, rules)) < options.min_inliers)
        out.critical_robots.insert(r);
    }
  }
  out.message = std::to_string(out.inliers) + " of " + std::to_string(out.candidates) +
                " candidates agree, " + std::to_string(out.independent) + " independent";
  out.message += " (robots";
  for (RobotId r : out.support_robots) out.message.append(" ").append(std::to_string(r.value()));
  out.message += ")";
  if (out.competitor_inliers > 0)
    out.message += "; competitor " + Count(out.competitor_inliers, out.competitor_independent);
  if (out.acceptance == FrameAcceptance::kSingleRevisit)
    out.message += " (single revisit)";
  else if (!out.accepted)
    out.message += " (too few)";

  if (context.current && out.accepted) {
    // Re-check: the frame the current estimate implies at each candidate's own pose seeds a
    // hypothesis like the candidates do; the current frame's support is the best of those.
    FrameHypothesis current;
    for (size_t k = 0; k < c.size(); ++k) {
      auto own = context.current->find(c[k].mine);
      if (own == context.current->end())
        return NotFound("frame re-check: no current estimate of " + c[k].mine.ToString());
      ConsensusCandidate seed = consensus[k];
      seed.T_world_local = own->second * seed.T_local_mine.Inverse();
      FrameHypothesis h;
      for (size_t j = 0; j < c.size(); ++j)
        if (CandidatesAgree(seed, consensus[j], drift)) h.members.push_back(j);
      h.independent = IndependentCount(h.members, consensus, rules);
      if (h.Beats(current)) current = std::move(h);
    }
    std::vector<bool> in_best(c.size(), false);
    for (size_t k : best.members) in_best[k] = true;
    size_t shared = 0;
    for (size_t k : current.members) {
      shared += in_best[k];
      out.current_support_robots.insert(c[k].other.robot);
    }
    out.current_shared = shared;
    out.current_inliers = current.members.size();
    out.current_independent = current.independent;
    // The best hypothesis is a different frame (most of its members disagree with the current
    // estimate) and clearly better supported.
    out.realign = 2 * shared < best.members.size() &&
                  int(out.independent) >= int(out.current_independent) + options.realign_margin;
    out.message += "; current estimate: " + Count(out.current_inliers, out.current_independent) +
                   (out.realign ? " (re-align)" : "");
  }
  return out;
}

}  // namespace chorus::distributed
