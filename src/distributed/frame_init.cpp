#include "frame_init.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus::distributed {
namespace {

struct Candidate {
  size_t measurement = 0;
  GlobalPoseId mine, other;
  Pose3 T_world_local;
  Matrix6d information;
  Pose3 T_local_mine;
  double path_length_m = 0.0;  // own odometry path length up to `mine`
  int64_t pose_index = 0;      // of `mine` along the trajectory
};

// The pairwise rule of frame_consensus.h (LargestConsistentSet), for candidates j and k: k's
// frame maps j's own pose to where j's frame does, within 3 sigma of the drift over the path
// between their poses plus the distance between the two places.
bool Agree(const Candidate& k, const Candidate& j, const FrameDriftModel& drift) {
  const Pose3 a = k.T_world_local * j.T_local_mine, b = j.T_world_local * j.T_local_mine;
  const double place = (b.t - (k.T_world_local * k.T_local_mine).t).norm();
  const double ds = std::abs(j.path_length_m - k.path_length_m) + place;
  const double dt = (a.t - b.t).norm();
  const double dr = Eigen::AngleAxisd(a.q.inverse() * b.q).angle();
  return dt <= 3.0 * drift.SigmaTranslation(ds, ds) && dr <= 3.0 * drift.SigmaRotation(ds);
}

// Members at least min_separation_poses poses and min_separation_m metres apart along the own
// trajectory, counted greedily over their order.
size_t Independent(const std::vector<size_t>& set, const std::vector<Candidate>& c,
                   const FrameInitOptions& o) {
  std::vector<std::pair<int64_t, double>> s;
  s.reserve(set.size());
  for (size_t k : set) s.emplace_back(c[k].pose_index, c[k].path_length_m);
  std::sort(s.begin(), s.end());
  size_t count = 0;
  std::pair<int64_t, double> last{0, 0.0};
  for (const auto& v : s)
    if (count == 0 || (v.first - last.first >= o.min_separation_poses &&
                       std::abs(v.second - last.second) >= o.min_separation_m)) {
      ++count;
      last = v;
    }
  return count;
}

struct Hypothesis {
  std::vector<size_t> members;
  size_t independent = 0;
  bool Beats(const Hypothesis& h) const {
    return independent > h.independent ||
           (independent == h.independent && members.size() > h.members.size());
  }
};

Result<Pose3> LeastSquaresFrame(const std::vector<Candidate>& c, const std::vector<size_t>& set,
                                const PoseAveragingOptions& averaging) {
  std::vector<Pose3> T;
  std::vector<Matrix6d> w;
  for (size_t k : set) {
    T.push_back(c[k].T_world_local);
    w.push_back(c[k].information);
  }
  PoseAveragingOptions ls = averaging;
  ls.kernel = RobustKernel::kNone;
  CHORUS_ASSIGN_OR_RETURN(PoseAverage avg, AveragePoses(T, w, ls));
  return avg.T;
}

std::string Count(size_t inliers, size_t independent) {
  return std::to_string(inliers) + " (" + std::to_string(independent) + " independent)";
}

}  // namespace

FrameDriftModel Drift(const FrameInitOptions& o) {
  return {o.translation_floor_m, o.translation_drift, o.rotation_floor_rad,
          o.rotation_drift_rad_per_m};
}

const char* ToString(FrameAcceptance a) {
  switch (a) {
    case FrameAcceptance::kRejected:
      return "rejected";
    case FrameAcceptance::kIndependent:
      return "independent";
    case FrameAcceptance::kSingleRevisit:
      return "single_revisit";
  }
  return "?";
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
    cand.T_local_mine = *local(mine);
    cand.T_world_local = FrameCandidate(m, mine_is_from, it->second, cand.T_local_mine);
    cand.path_length_m = path_length[mine];
    cand.pose_index = order[mine];
    auto other_odometry = neighbor_odometry.find(other);
    const double s_other =
        other_odometry == neighbor_odometry.end() ? 0.0 : other_odometry->second.path_length_m;
    if (!FrameCandidateInformation(m, mine_is_from, it->second, cand.T_local_mine,
                                   cand.path_length_m + s_other, drift, cand.T_world_local,
                                   &cand.information))
      continue;
    c.push_back(std::move(cand));
  }
  FrameEstimate out;
  out.candidates = c.size();
  if (c.empty()) {
    out.message = "no inter-robot loop closure with a robot in the global frame";
    return out;
  }
  Hypothesis best;
  if (options.method == FrameInitMethod::kAveraging) {
    std::vector<Pose3> T;
    std::vector<Matrix6d> w;
    for (const Candidate& k : c) {
      T.push_back(k.T_world_local);
      w.push_back(k.information);
    }
    CHORUS_ASSIGN_OR_RETURN(PoseAverage avg, AveragePoses(T, w, options.averaging));
    best.members = avg.inliers;
    best.independent = best.members.size();
    out.T_world_local = avg.T;
  } else {
    // Every candidate seeds a hypothesis: the candidates that agree with it.
    std::vector<Hypothesis> h(c.size());
    for (size_t k = 0; k < c.size(); ++k) {
      for (size_t j = 0; j < c.size(); ++j)
        if (j == k || Agree(c[k], c[j], drift)) h[k].members.push_back(j);
      h[k].independent = Independent(h[k].members, c, options);
      if (k == 0 || h[k].Beats(best)) best = h[k];
    }
    CHORUS_ASSIGN_OR_RETURN(out.T_world_local,
                            LeastSquaresFrame(c, best.members, options.averaging));
    // The strongest competitor: a hypothesis whose seed the best frame does not explain and
    // that shares at most half its members with the best (not the same evidence seen from a
    // slightly different frame).
    Candidate frame_of_best = c[best.members.front()];
    frame_of_best.T_world_local = out.T_world_local;
    std::vector<bool> in_best(c.size(), false);
    for (size_t k : best.members) in_best[k] = true;
    Hypothesis competitor;
    for (size_t k = 0; k < c.size(); ++k) {
      if (Agree(frame_of_best, c[k], drift)) continue;
      size_t shared = 0;
      for (size_t j : h[k].members) shared += in_best[j];
      if (2 * shared > h[k].members.size()) continue;
      if (h[k].Beats(competitor)) competitor = h[k];
    }
    out.competitor_inliers = competitor.members.size();
    out.competitor_independent = competitor.independent;
  }
  out.inliers = best.members.size();
  out.independent = best.independent;
  for (size_t k : best.members) out.support_robots.insert(c[k].other.robot);
  if (int(out.independent) >= options.min_inliers) {
    out.acceptance = FrameAcceptance::kIndependent;
  } else if (options.method == FrameInitMethod::kConsensus &&
             options.single_revisit_min_inliers > 0 &&
             int(out.inliers) >= options.single_revisit_min_inliers &&
             double(out.competitor_inliers) <=
                 options.single_revisit_max_competitor_ratio * double(out.inliers)) {
    out.acceptance = FrameAcceptance::kSingleRevisit;
  }
  out.accepted = out.acceptance != FrameAcceptance::kRejected;
  if (out.acceptance == FrameAcceptance::kSingleRevisit) {
    out.critical_robots = out.support_robots;
  } else if (out.accepted) {
    for (RobotId r : out.support_robots) {
      std::vector<size_t> without;
      for (size_t k : best.members)
        if (c[k].other.robot != r) without.push_back(k);
      if (int(Independent(without, c, options)) < options.min_inliers)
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
    Hypothesis current;
    for (size_t k = 0; k < c.size(); ++k) {
      auto own = context.current->find(c[k].mine);
      if (own == context.current->end())
        return NotFound("frame re-check: no current estimate of " + c[k].mine.ToString());
      Candidate seed = c[k];
      seed.T_world_local = own->second * c[k].T_local_mine.Inverse();
      Hypothesis h;
      for (size_t j = 0; j < c.size(); ++j)
        if (Agree(seed, c[j], drift)) h.members.push_back(j);
      h.independent = Independent(h.members, c, options);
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
