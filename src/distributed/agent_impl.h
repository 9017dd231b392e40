#pragma once
// Private: the state behind distributed::Agent (agent.cpp: graph, status, frame
// initialization, message dispatch; agent_round.cpp: rounds).

#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

#include "chorus/distributed/agent.h"
#include "chorus/solver/joined_robots.h"
#include "chorus/solver/team_frames.h"
#include "local_problem.h"
#include "round_solver.h"

namespace chorus::distributed {

constexpr double kNever = -std::numeric_limits<double>::infinity();

struct PeerInfo {
  StatusMsg status;
  bool has_status = false;
  double last_seen_s = kNever;
};

enum class Role { kIdle, kProposing, kReserved, kMember };

struct Round {
  uint64_t id = 0;
  RobotId leader;
  std::set<RobotId> members;
  double last_activity_s = kNever;
  // Ghosts: other members' poses the measurements this robot owns touch; every other member
  // sends its (possibly none), so ghost_sources is the other members.
  std::set<RobotId> ghost_sources, ghosts_received;
  std::map<GlobalPoseId, Pose3> ghosts;
  std::optional<LocalProblem> problem;
  uint32_t iteration = 0;  // of the last report sent
  // Leader only.
  std::set<RobotId> invited, accepted, declined;
  std::unique_ptr<RoundSolver> solver;
  std::map<RobotId, ReportMsg> reports;
  RoundSummary summary;
  // A restart round (RoundStartMsg::from_initial): the estimate it replaced, restored when the
  // round ends before it converged (a from-scratch solve cut short is worse than what it
  // replaced).
  bool from_initial = false;
  std::map<GlobalPoseId, Pose3> replaced_poses;
  std::vector<double> replaced_weights;
  std::map<EdgeKey, bool> replaced_gate;
  std::optional<Pose3> replaced_anchor;
  uint64_t restart_moves_at_start = 0;  // Impl::restart_moves when the restart round began
};

struct Agent::Impl {
  RobotId self;
  BackendOptions options;
  std::unique_ptr<GncKernel> kernel;
  PoseGraph graph;
  std::map<EdgeKey, size_t> edge_index;
  bool in_global = false;
  Pose3 T_world_local;
  // Changes of structure a round can see (poses, measurements; the StatusMsg's graph_version):
  // a loop closure with a robot not (known to be) in the global frame counts once it joins.
  uint64_t graph_version = 0;
  std::set<RobotId> outside_frame_measurements;  // such robots, with loop closures waiting
  uint64_t poses_version = 0;  // changes of estimates (also after rounds)

  std::set<RobotId> reachable;
  std::map<RobotId, double> reachable_since;
  std::map<RobotId, PeerInfo> peers;
  std::map<RobotId, uint64_t> poses_sent;  // poses_version last sent to each peer
  std::map<GlobalPoseId, Pose3> global_neighbor_poses;  // other robots' poses in the world frame
  // Odometry facts (path length, position in the odometry frame) of own poses, and of other
  // robots' poses as their public-pose messages give them. They never change.
  std::map<GlobalPoseId, PoseOdometry> odometry, neighbor_odometry;
  // Drift-gate decision of each owned loop closure (true: held out), taken at the start of the
  // first round that included it, against that round's initial estimate, and kept: later rounds
  // start from optimized estimates, against which the odometry drift model means nothing.
  std::map<EdgeKey, bool> gate_decisions;
  bool frame_data_changed = false;
  // Stage 1 state: own poses in the odometry frame (what frame candidates are computed from,
  // also once aligned), the robots the accepted frame came through (directly, and with theirs),
  // how often it re-aligned, and the epochs peers announced (a change voids gate decisions).
  std::map<GlobalPoseId, Pose3> local_poses;
  // frame_support: robots with members in the accepted hypothesis; frame_parents: those it
  // could not do without; frame_revisit: its members when accepted on a single revisit (else 0).
  std::set<RobotId> frame_support, frame_parents, frame_ancestors;
  uint32_t frame_revisit = 0;
  uint32_t frame_epoch = 0;
  std::map<RobotId, uint32_t> peer_epochs;
  // Robots of frame_parents that re-aligned (a new frame_epoch) and whose new poses have not
  // arrived yet; once they have, the frame derived from their old poses is void and this robot
  // leaves the global frame at its next idle tick (leave_frame) to initialize again.
  std::set<RobotId> moved_parents;
  bool leave_frame = false;
  // Team alignment (FrameInitOptions::team; agent_team.cpp): the evidence held (own and
  // gossiped), what each peer is known to hold (it sent it, or was sent it: the stream is
  // reliable), when the team was last aligned, and whether SetGraph placed this robot in the
  // global frame (it keeps that frame).
  std::map<EdgeKey, Measurement> team_loops;
  std::map<GlobalPoseId, FrameEvidenceMsg::Anchor> team_anchors;
  std::map<RobotId, std::set<EdgeKey>> peer_loops;
  std::map<RobotId, std::set<GlobalPoseId>> peer_anchors;
  std::map<RobotId, double> unreachable_since;
  bool team_changed = false;
  double last_team_s = kNever;
  double last_team_compute_s = 0.0;  // wall time the last team alignment took
  // FrameInitOptions::team_solve: when the last solve ran and how long it took, the aligned
  // frame it started from, and the correction it made to it in this robot's odometry frame
  // (T_solved = T_aligned * solve_correction), which alignments between solves carry over.
  double last_solve_s = kNever;
  double last_solve_compute_s = 0.0;
  bool have_solve_correction = false;
  Pose3 solve_aligned, solve_correction;
  bool solve_skipped = false;  // the last alignment used the correction: evidence is unsolved
  bool placed = false;
  // Whether a restart round (a solve of the whole frame from stage 1) wrote its solution back
  // since this robot last took a frame: a re-alignment then only moves the stage 1 estimate the
  // next restart round starts from, and the solved estimate stays (agent_team.cpp). A cluster's
  // solve does not count: it saw only part of the evidence (a Distance run kept a robot 115 m
  // off on one).
  bool restart_solved = false;
  // Frame moves since then that wait for a restart round (each moves only its start), and how
  // many of them the last completed restart round started from. While they differ, the robot
  // asks for a round once a whole-team round may be a restart round again (RestartWanted).
  uint64_t restart_moves = 0, restart_moves_solved = 0;
  double last_restart_joined_s = kNever;  // start of the last restart round it was a member of
  double last_restart_ask_s = kNever;
  // Asks since the last move; after kMaxRestartAsks without a restart round the robot stops
  // asking (the leader may know of a robot this one does not, and never make it a restart).
  int restart_asks = 0;
  static constexpr int kMaxRestartAsks = 3;
  // Support of this robot's frame by the last whole-team restart round it completed
  // (agent_team.cpp: CheckSupport): the final weights of its inter-robot loop closures that
  // round solved (its own at the round's end, the others' as their owners send them) and the
  // owners still to send theirs. A robot the round kept fewer than kMinKeptLoopsToJoin of them
  // of leaves the global frame (the centralized solution and the base station leave such a
  // robot out by the same rule, joined_robots.h), and team alignment no longer takes the ones
  // the round rejected as evidence of its frame (until a later round keeps them), so that the
  // same evidence does not place it again. Simulated tunnels, seed 3: a robot with no true
  // inter-robot loop closure at all was placed by stage 1 on agreeing outliers, a restart
  // round kept 1 of its 437 (an outlier any frame satisfies), and it stayed 84 m off, claiming
  // the global frame. Left alone: new outliers can place it again (an aliasing group of 3 or 4
  // the solve keeps together), and robots joined to one another but not to robot 0's.
  struct SupportCheck {
    uint64_t round_id = 0;
    bool ended = false;  // the round ended here and the verdict is still to be taken
    double end_s = kNever;
    std::set<RobotId> awaiting, reported;
    std::map<EdgeKey, double> weights;
  };
  SupportCheck support;
  std::set<EdgeKey> unsupported_loops;  // ordinal 0: team_loops' keys
  // What Agent::graph() shows while a restart round is under way: the estimate the round
  // replaced (with the poses and measurements added since), built when one of the keys changes.
  mutable PoseGraph shown;
  mutable std::tuple<uint64_t, uint64_t, uint64_t, size_t, size_t> shown_key{};
  RobotId frame_root;  // see StatusMsg::frame_root
  uint32_t frame_root_support = 0;
  double last_status_s = kNever;

  // Rounds.
  Role role = Role::kIdle;
  Round round;
  double role_since_s = kNever;
  double last_round_end_s = kNever;
  double last_restart_s = kNever;  // of the last restart round this robot led
  // Whether a round with `members` could be a restart round (robot 0 in it, and every robot
  // known to be in the global frame that is reachable or was heard of within a restart period).
  bool WholeTeam(const std::set<RobotId>& members, double now) const;
  // A moved restart start waits for a restart round, and this robot's cluster is the whole team;
  // RestartWanted: and a restart period passed since the last restart round it was in.
  bool RestartPending(double now) const;
  bool RestartWanted(double now) const;
  uint64_t round_counter = 0;
  std::map<RobotId, uint64_t> versions_at_last_round;  // members' graph versions
  std::optional<Pose3> anchor_value;  // own first pose after the last round with robot 0
  std::vector<RoundSummary> led;

  std::vector<Envelope> outbox;
  double compute_s = 0.0;
  uint64_t dropped = 0;
  std::string last_drop;

  Impl(RobotId id, const BackendOptions& o);

  void Send(RobotId to, Message m) { outbox.push_back({self, to, std::move(m)}); }
  void Drop(const std::string& why);
  void RebuildEdgeIndex();
  // Fills `msg` with the own poses shared with `peer` and their odometry facts.
  void FillPublicPoses(RobotId peer, PublicPosesMsg* msg) const;
  // Drift-gate flags (one per measurement) of the owned loop closures of the round being built.
  std::vector<bool> DriftGate();
  double NoiseBound() const;

  // agent.cpp
  void BroadcastStatus(double now);
  void SendPublicPoses(double now, bool force);
  void TryFrameInit();
  // Leaves the global frame to initialize again; `why` is logged (default: the robots it was
  // aligned through re-aligned).
  void LeaveFrame(const std::string& why = "");
  // Stage 1 state back to "no accepted frame" (root: robot 0 in the global frame, else self).
  void ClearFrameState();
  // A new frame epoch: gate decisions and the anchor taken against the old estimate are void.
  void VoidEstimate();
  // The stage 1 estimate: every own pose at T_world_local applied to its odometry-frame pose.
  void PlaceFromOdometry();
  void UpdateAncestors();
  // The strongest (or weakest) frame root among `robots` in the global frame as their last
  // status gives it (robot 0's is itself); nullopt when none is known.
  std::optional<std::pair<RobotId, uint32_t>> Root(const std::set<RobotId>& robots,
                                                   bool strongest) const;
  // frame_root from frame_support / frame_parents / frame_revisit and the peers' roots.
  void UpdateRoot();
  void OnStatus(const StatusMsg& m, double now);
  void OnPublicPoses(const PublicPosesMsg& m, double now);
  void OnWeights(const WeightsMsg& m);

  // agent_team.cpp
  void AddTeamEvidence(const Measurement& m);
  void SendTeamEvidence();
  void OnFrameEvidence(const FrameEvidenceMsg& m);
  void AlignTeam(double now);
  // Takes frame T_world_local (and the estimate it implies), as a first alignment or a
  // re-alignment; `how` is logged.
  void TakeFrame(const Pose3& T, const std::string& how);
  // FrameInitOptions::team_solve after a team alignment: replaces this robot's frame in
  // `frames` by the solve's (or the last solve's correction applied to it); what it did, for
  // the log.
  std::string SolveTeam(const TeamFrameInput& in, TeamFrames* frames, const SolverOptions& cent,
                        double now);
  double SolvePeriod() const;
  // How far frame `a` puts one of this robot's odometry-frame poses from where `b` does, at most.
  double FarthestMove(const Pose3& a, const Pose3& b) const;
  // At the end of a completed restart round: what SupportCheck needs (`owned`: this robot's
  // final weights of the inter-robot loop closures it owns, per other robot).
  void ArmSupportCheck(const std::map<RobotId, std::vector<std::pair<EdgeKey, double>>>& owned,
                       double now);
  // Weights a loop closure's owner sent after a round (WeightsMsg).
  void NoteRoundWeights(const WeightsMsg& m);
  // The verdict, once every owner has sent its weights or peer_timeout_s has passed.
  void CheckSupport(double now);

  // agent_round.cpp
  void MaybePropose(double now);
  void OnProposal(const RoundProposalMsg& m, double now);
  void OnReply(const RoundReplyMsg& m, double now);
  void StartRound(double now);
  void OnRoundStart(const RoundStartMsg& m, double now);
  void EnterRound(uint64_t id, RobotId leader, const std::set<RobotId>& members, double now,
                  bool from_initial);
  void MaybeBuildProblem(double now);
  void OnReport(ReportMsg m, double now);
  void OnCommand(const CommandMsg& m, double now);
  std::optional<ReportMsg> ExecuteCommand(const CommandMsg& m, double now);
  void LeaderStep(double now);
  void EndRound(const CommandMsg* final_command, RoundStopReason reason, double now);
  // Puts back the estimate a restart round replaced (Round::replaced_*).
  void RestoreReplaced();
  void CheckRoundTimeouts(double now);
  bool LeaderOfCluster() const;
};

}  // namespace chorus::distributed
