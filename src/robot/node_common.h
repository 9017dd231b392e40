#pragma once
// What RobotNode (pose-graph level) and KeyframeNode (keyframe level) share (private to the
// module): the "robot/state" broadcast and the team-done protocol (with goodbyes), back-end checkpoints, the
// restore of the back-end's graph from stored odometry and a checkpoint, the incremental
// hand-over of an odometry chain to the back-end, and the node's view of the back-end's graph.

#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "chorus/comms/transport.h"
#include "chorus/distributed/agent.h"
#include "chorus/robot/node.h"
#include "chorus/robot/store.h"

namespace chorus::robot {

inline constexpr const char* kStateTopic = "robot/state";

// What a robot tells the team in its state broadcast.
struct TeamState {
  bool complete = false;   // its mission is complete (MissionComplete)
  bool in_round = false;   // its back-end is in a round, or waits for a restart round
  uint64_t rounds_led = 0; // rounds its back-end led so far
  // Own BoW vectors published so far (keyframe missions; 0 for pose-graph ones): a robot that
  // searches them is complete only once it knows of all of them.
  uint64_t bow_published = 0;
};

// The team-done protocol. Every state_period_s a robot broadcasts (unreliable-latest, priority
// 4) its TeamState, whether it left the team, and the robots it knows left (gossip, so that a
// goodbye one robot missed still reaches it). Wire format (little-endian, 22 + 4 n bytes):
//   "CHST" | u8 version (2) | u8 flags (bit 0 complete, bit 1 in round, bit 2 left, bit 3 left
//   because the team is done: bit 2 set too) |
//   u64 rounds_led | u64 bow_published | u16 n | n x u32 ids of robots that left.
// The team is done once this robot is complete and not in a round, and every peer that has not
// left is complete and not in a round, with no robot's rounds_led changing, for settle_s; and
// every such peer's state was heard again after that quiet period began (a stale "complete"
// never ends the run); or at once when a peer says it found the team done and every peer that
// has not left is complete and not in a round (this robot too). Done is final; a done robot's
// node stops running back-end rounds (robots leaving would change the cluster, and the
// estimate, after the team was done).
//
// Leaving: a robot that is done (or is told to Leave) says so in every broadcast from then on,
// sent at once and then every state_period_s / 5. A peer that hears it (directly, or from the
// gossip of a robot that did while the one that left is unreachable) no longer waits for it:
// the node abandons the work that needs it (and counts it). Leaving is final for the life of
// this monitor: a process that left and restarts is a new member only to robots that restart.
class TeamMonitor {
 public:
  TeamMonitor(comms::Transport* transport, RobotId self, const std::vector<RobotId>& team,
              double state_period_s, double settle_s);

  // Registers the state topic.
  Status Register();
  // Starts the settle clock.
  void Start(double now_s) { quiet_since_s_ = now_s; }
  // Takes the received states; a malformed one (or one from a robot outside the team) is
  // counted in `*rejected` and described in `*last_error`.
  void HandleStates(double now_s, uint64_t* rejected, std::string* last_error);
  // Broadcasts this robot's state when due. Errors: the transport refusing.
  Status MaybeBroadcast(double now_s, const TeamState& state);
  void Update(double now_s, const TeamState& state);
  // Leaves the team (stop reason kLeft unless already done): the next broadcast says so.
  void Leave();
  NodeStopReason stop_reason() const { return stop_reason_; }
  bool left() const { return stop_reason_ != NodeStopReason::kRunning; }

  // Peers that left (final), and those that left since the last call.
  const std::set<RobotId>& departed() const { return departed_; }
  std::vector<RobotId> TakeNewlyDeparted() { return std::exchange(newly_departed_, {}); }
  // The latest state heard from `peer` (nullopt: none yet).
  std::optional<TeamState> PeerState(RobotId peer) const;

  // For tests: the bytes of a state broadcast.
  static std::vector<uint8_t> Encode(const TeamState& state, bool left, bool team_done,
                                     const std::set<RobotId>& departed);

 private:
  struct Peer {
    std::optional<TeamState> state;
    double heard_s = -1e300;  // when the latest state arrived
    bool said_team_done = false;
  };
  void Depart(RobotId r);

  comms::Transport* transport_;
  RobotId self_;
  double state_period_s_, settle_s_;
  std::map<RobotId, Peer> peers_;
  std::set<RobotId> departed_;
  std::vector<RobotId> newly_departed_;
  double next_state_s_ = 0.0;
  double quiet_since_s_ = 0.0;
  uint64_t rounds_seen_ = 0;
  std::map<RobotId, uint64_t> peer_rounds_seen_;
  NodeStopReason stop_reason_ = NodeStopReason::kRunning;
};

// The back-end's estimate of the own poses, as a checkpoint record.
CheckpointRecord MakeCheckpoint(const distributed::Agent& agent, RobotId self, double mission_s);

// The graph to start a back-end from after a restart: the own poses of `chain` (consecutive
// odometry records, in order) with their odometry edges. Poses are in the odometry frame, unless
// the robot is robot 0 (global frame) or `checkpoint` is in the global frame: then the
// checkpoint's estimates are used, poses after it chained by odometry from the previous one.
// `*global` says which frame the graph is in; `*used_checkpoint` whether the checkpoint was used;
// `*odometry` is the chain's odometry and the checkpoint's T_world_local, for Agent::SetGraph.
PoseGraph RestoredGraph(RobotId self, const std::vector<const OdometryRecord*>& chain,
                        const std::optional<CheckpointRecord>& checkpoint, bool* global,
                        bool* used_checkpoint, distributed::Agent::Odometry* odometry);

// Hands the next pose of an odometry chain to the back-end (between its rounds). `previous` is
// the chain's pose before it (null for the first pose of the chain, which starts the agent's
// graph if it has none). The back-end keeps the pose's odometry as given and places it at its
// latest estimate of the previous pose, moved by the odometry.
Status AddChainPose(distributed::Agent* agent, RobotId self, const OdometryRecord& record,
                    const OdometryRecord* previous);

// Own poses (the back-end's estimate) with every measurement that touches them; other robots'
// poses those measurements touch at the back-end's latest estimate of them, or placed by the
// measurement. Symbol keys; `fixed` (when given) is added to the fixed set.
PoseGraph NodeGraph(const distributed::Agent& agent, RobotId self,
                    std::optional<GlobalPoseId> fixed);

}  // namespace chorus::robot
