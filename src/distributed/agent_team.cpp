// Stage 1 by team alignment (FrameInitOptions::team): the evidence is gossiped across the team
// and every robot aligns the whole team from it with the centralized robust initialization's
// code (solver/team_frames.h), keeping its own frame from the result.
#include <algorithm>

#include "agent_impl.h"
#include "chorus/common/log.h"
#include "chorus/common/timer.h"
#include "chorus/solver/team_frames.h"
#include "chorus/solver/team_solve.h"

namespace chorus::distributed {
namespace {

// Items per evidence message (each loop closure ~250 bytes, each anchor ~80): a backlog goes
// out over a few status periods instead of one message that holds the stream.
constexpr size_t kMaxLoopsPerMessage = 256;
constexpr size_t kMaxAnchorsPerMessage = 512;

EdgeKey KeyOf(const Measurement& m) { return {m.from, m.to, 0}; }

}  // namespace

void Agent::Impl::AddTeamEvidence(const Measurement& m) {
  if (!options.frame_init.team || !m.IsInterRobot()) return;
  Measurement loop = m;
  loop.weight = 1.0;
  team_loops.insert_or_assign(KeyOf(m), loop);
  const GlobalPoseId& own = m.from.robot == self ? m.from : m.to;
  auto local = local_poses.find(own);
  auto odo = odometry.find(own);
  if (local != local_poses.end() && odo != odometry.end())
    team_anchors[own] = {own, local->second, odo->second.path_length_m};
  team_changed = true;
}

void Agent::Impl::SendTeamEvidence() {
  for (RobotId p : reachable) {
    FrameEvidenceMsg msg;
    msg.robot = self;
    std::set<EdgeKey>& loops = peer_loops[p];
    for (const auto& [key, m] : team_loops) {
      if (msg.loops.size() >= kMaxLoopsPerMessage) break;
      if (loops.insert(key).second) msg.loops.push_back(m);
    }
    std::set<GlobalPoseId>& anchors = peer_anchors[p];
    for (const auto& [id, a] : team_anchors) {
      if (msg.anchors.size() >= kMaxAnchorsPerMessage) break;
      if (anchors.insert(id).second) msg.anchors.push_back(a);
    }
    if (!msg.loops.empty() || !msg.anchors.empty()) Send(p, std::move(msg));
  }
}

void Agent::Impl::OnFrameEvidence(const FrameEvidenceMsg& m) {
  if (!options.frame_init.team)
    return Drop("frame evidence from robot " + std::to_string(m.robot.value()) +
                ", but this robot's stage 1 is per robot (frame_init.team is false)");
  for (const Measurement& l : m.loops) {
    std::string why;
    if (!l.IsInterRobot() || !l.T_from_to.AllFinite() || !IsValidInformation(l.information, &why))
      return Drop("frame evidence from robot " + std::to_string(m.robot.value()) +
                  ": loop closure " + l.from.ToString() + " -> " + l.to.ToString() +
                  " is not a valid inter-robot measurement" + (why.empty() ? "" : ": " + why));
  }
  for (const auto& a : m.anchors) {
    if (a.id.robot == self)
      return Drop("frame evidence from robot " + std::to_string(m.robot.value()) +
                  " carries this robot's own pose " + a.id.ToString());
    if (!a.T_local.AllFinite() || !(a.path_length_m >= 0.0))
      return Drop("frame evidence from robot " + std::to_string(m.robot.value()) + ": anchor " +
                  a.id.ToString() + " is not finite");
  }
  std::set<EdgeKey>& loops = peer_loops[m.robot];
  for (const Measurement& l : m.loops) {
    const EdgeKey key = KeyOf(l);
    loops.insert(key);
    if (team_loops.emplace(key, l).second) team_changed = true;
  }
  std::set<GlobalPoseId>& anchors = peer_anchors[m.robot];
  for (const auto& a : m.anchors) {
    anchors.insert(a.id);
    if (team_anchors.emplace(a.id, a).second) team_changed = true;
  }
}

void Agent::Impl::AlignTeam(double now) {
  team_changed = false;
  last_team_s = now;
  TeamFrameInput in;
  in.reference = RobotId(0);
  in.T_world_reference = Pose3::Identity();
  in.planar = graph.planar;
  std::set<RobotId> robots{RobotId(0), self};
  for (const auto& [key, m] : team_loops) {
    if (unsupported_loops.count(key)) continue;  // a whole-team solve rejected them (CheckSupport)
    auto a = team_anchors.find(m.from), b = team_anchors.find(m.to);
    if (a == team_anchors.end() || b == team_anchors.end()) continue;  // odometry not here yet
    in.loops.push_back(m);
    for (const auto& anchor : {a->second, b->second}) {
      in.local[anchor.id] = anchor.T_local;
      in.path_length[anchor.id] = anchor.path_length_m;
      in.order[anchor.id] = static_cast<int64_t>(anchor.id.pose.value());
      robots.insert(anchor.id.robot);
    }
  }
  in.robots.assign(robots.begin(), robots.end());
  Timer timer;
  const SolverOptions cent = CentralizedEquivalent(options);
  auto frames = AlignTeamFrames(in, cent.robust_init);
  if (!frames.ok()) {
    Log().warn("robot {}: team alignment failed: {}", self.value(), frames.status().ToString());
    return;
  }
  last_team_compute_s = timer.ElapsedSeconds();
  const std::string solve_note = SolveTeam(in, &*frames, cent, now);
  auto mine = std::find_if(frames->robots.begin(), frames->robots.end(),
                           [&](const TeamFrameRobot& r) { return r.robot == self; });
  auto T = frames->T_world_local.find(self);
  Log().debug("robot {}: team alignment of {} loop closures in {:.3f} s: {}", self.value(),
              in.loops.size(), last_team_compute_s, frames->Describe());
  if (T == frames->T_world_local.end()) {
    if (in_global) LeaveFrame("the team's evidence no longer places it");
    return;
  }
  const std::string how = std::to_string(mine->inliers) + "/" + std::to_string(mine->candidates) +
                          " candidates, " + std::to_string(mine->independent) + " independent, " +
                          ToString(mine->acceptance) + ", " + std::to_string(in.loops.size()) +
                          " loop closures of " + std::to_string(robots.size()) + " robots" +
                          solve_note;
  if (!in_global) return TakeFrame(T->second, "in the global frame (" + how + ")");
  const double moved = FarthestMove(T->second, T_world_local);
  const bool far = moved > options.frame_init.team_realign_m;
  const std::string what = "moved up to " + std::to_string(moved) + " m; " + how;
  if (restart_solved) {  // (only restart rounds set it)
    // A solve of the whole frame is a better estimate than the frame applied to the odometry
    // (a frame wrong by 100 m at the end of a tunnels mission overwrote a restart round's
    // solution, which had the base station's ATE): only the next restart round's start moves.
    // No estimate shows that start, so it follows the evidence exactly, as the base station's
    // robust initialization does (one kept within team_realign_m of an older alignment led
    // GNC to another minimum). A move of more than a tenth of team_realign_m also asks for that
    // round, once the team may hold one (Tick: RestartWanted): asking at once got a round from
    // the current estimate, the same problem as the last one's (Kimera tunnels: rounds 2-6 of 7
    // ended at round 1's cost), and no restart round at all when nothing else changed later;
    // asking only on far moves left the last restart round on frames a smaller move changed
    // (Kimera: 519 loop closures kept against the centralized 527).
    T_world_local = T->second;
    if (moved > 0.1 * options.frame_init.team_realign_m) {
      ++restart_moves;
      restart_asks = 0;
    }
    if (!far) return;
    Log().info("robot {}: the stage 1 frame moved ({}); the next restart round starts from it",
               self.value(), what);
    return;
  }
  if (!far) return;
  TakeFrame(T->second, "re-aligned in the global frame (" + what + ")");
}

double Agent::Impl::FarthestMove(const Pose3& a, const Pose3& b) const {
  double moved = 0.0;
  for (const auto& [id, P] : local_poses) moved = std::max(moved, ((a * P).t - (b * P).t).norm());
  return moved;
}

double Agent::Impl::SolvePeriod() const {
  // As often as it costs at most 5 % of the robot's time, every team_period_s at the most.
  return std::max(options.frame_init.team_period_s, 20.0 * last_solve_compute_s);
}

std::string Agent::Impl::SolveTeam(const TeamFrameInput& in, TeamFrames* frames,
                                   const SolverOptions& cent, double now) {
  auto T = frames->T_world_local.find(self);
  if (!cent.robust_init.solve_frames || T == frames->T_world_local.end()) {
    have_solve_correction = false;
    solve_skipped = false;  // nothing to solve for this robot until an alignment places it
    return "";
  }
  // An alignment that moved the frame far from the one the last solve started from (another
  // hypothesis) makes its correction meaningless: solve again at once.
  const double moved = have_solve_correction ? FarthestMove(T->second, solve_aligned) : 0.0;
  std::string note;
  solve_skipped = false;
  if (now - last_solve_s >= SolvePeriod() || moved > options.frame_init.team_realign_m) {
    Timer timer;
    auto solved = SolveTeamFrames(in, *frames, cent);
    last_solve_compute_s = timer.ElapsedSeconds();
    last_solve_s = now;
    if (!solved.ok()) {
      Log().warn("robot {}: team solve failed (the aligned frame stays): {}", self.value(),
                 solved.status().ToString());
      have_solve_correction = false;
      return "";
    }
    auto mine = solved->frames.T_world_local.find(self);
    std::string note_fit;
    have_solve_correction = solved->solved.count(self) != 0;
    if (have_solve_correction) {
      note_fit = ", fit " + std::to_string(solved->fit_rms_m.at(self)) + " m RMS";
      solve_aligned = T->second;
      solve_correction = T->second.Inverse() * mine->second;
    }
    auto share = solved->alignment_inliers_kept.find(self);
    if (share != solved->alignment_inliers_kept.end())
      note_fit += ", " + std::to_string(share->second.first) + " of the alignment's " +
                  std::to_string(share->second.second) + " kept";
    note = std::string(have_solve_correction                 ? "; solved"
                       : solved->too_few_places.count(self)  ? "; too few places kept by the solve"
                       : solved->left_hypothesis.count(self) ? "; the solve left the alignment's "
                                                               "hypothesis"
                                                             : "; not joined by the solve") +
           " (" + std::to_string(solved->num_anchors) + " anchors, " +
           std::to_string(solved->num_kept_loops) + " of " +
           std::to_string(solved->num_within_gate) + " loop closures kept, " +
           std::to_string(last_solve_compute_s) + " s" + note_fit + ")";
  } else {
    solve_skipped = true;  // Tick aligns again once the period is over
    note = "; the solve of " + std::to_string(now - last_solve_s) + " s ago " +
           (have_solve_correction ? "corrects it" : "left it as aligned");
  }
  if (have_solve_correction) T->second = T->second * solve_correction;
  return note;
}

void Agent::Impl::ArmSupportCheck(
    const std::map<RobotId, std::vector<std::pair<EdgeKey, double>>>& owned, double now) {
  if (support.round_id != round.id) support = SupportCheck{};
  support.round_id = round.id;
  support.ended = true;
  support.end_s = now;
  for (const auto& [other, weights] : owned)
    for (const auto& [key, w] : weights) support.weights[key] = w;
  // The owners of the others (the smaller id) among the members: those this robot held loop
  // closures with when the round started. One whose loop closures with this robot the round
  // skipped sends none; the verdict then waits peer_timeout_s.
  for (size_t k = 0; k < round.replaced_weights.size() && k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (!m.IsInterRobot()) continue;
    const RobotId other = m.from.robot == self ? m.to.robot : m.from.robot;
    if (other < self && round.members.count(other) && !support.reported.count(other))
      support.awaiting.insert(other);
  }
}

void Agent::Impl::NoteRoundWeights(const WeightsMsg& m) {
  // Weights of the last restart round, also when they come before its end here.
  const bool current = role == Role::kMember && round.from_initial && m.round_id == round.id;
  if (m.round_id == 0 || (m.round_id != support.round_id && !current)) return;
  if (support.round_id != m.round_id) support = SupportCheck{};
  support.round_id = m.round_id;
  support.reported.insert(m.owner);
  support.awaiting.erase(m.owner);
  for (const auto& [key, w] : m.weights) support.weights[key] = w;
}

void Agent::Impl::CheckSupport(double now) {
  if (!support.awaiting.empty() && now - support.end_s <= options.peer_timeout_s) return;
  support.ended = false;
  if (!options.frame_init.team || self == RobotId(0) || placed || support.weights.empty()) return;
  size_t kept = 0;
  for (const auto& [key, w] : support.weights) {
    if (w < kKeptLoopWeight) continue;
    ++kept;
    unsupported_loops.erase({key.from, key.to, 0});
  }
  Log().info("robot {}: restart round {} kept {} of its {} inter-robot loop closures{}", self.value(),
             support.round_id & 0xffffffffu, kept, support.weights.size(),
             support.awaiting.empty() ? "" : " (weights missing from some owners)");
  if (kept >= kMinKeptLoopsToJoin || !in_global) return;
  for (const auto& [key, w] : support.weights)
    if (w < kKeptLoopWeight) unsupported_loops.insert({key.from, key.to, 0});
  std::string why = "restart round " + std::to_string(support.round_id & 0xffffffffu) + " kept " +
                    std::to_string(kept) + " of its " + std::to_string(support.weights.size()) +
                    " inter-robot loop closures, fewer than " +
                    std::to_string(kMinKeptLoopsToJoin) + " confirm a frame";
  if (!support.awaiting.empty()) {
    why += "; no weights came from:";
    for (RobotId r : support.awaiting) why.append(" ").append(std::to_string(r.value()));
  }
  LeaveFrame(why);
  team_changed = true;  // align again, without the rejected loop closures
}

void Agent::Impl::TakeFrame(const Pose3& T, const std::string& how) {
  const bool realign = in_global;
  T_world_local = T;
  restart_solved = false;
  PlaceFromOdometry();
  in_global = true;
  ClearFrameState();  // the per-robot stage 1's bookkeeping: unused here
  if (realign) VoidEstimate();
  ++graph_version;
  ++poses_version;
  Log().info("robot {}: {}", self.value(), how);
}

}  // namespace chorus::distributed
