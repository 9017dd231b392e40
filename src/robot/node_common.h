#pragma once
// What RobotNode (pose-graph level) and KeyframeNode (keyframe level) share (private to the
// module): the "robot/state" broadcast and the team-done protocol, back-end checkpoints, the
// restore of the back-end's graph from stored odometry and a checkpoint, the incremental
// hand-over of an odometry chain to the back-end, and the node's view of the back-end's graph.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "chorus/comms/transport.h"
#include "chorus/distributed/agent.h"
#include "chorus/robot/node.h"
#include "chorus/robot/store.h"

namespace chorus::robot {

inline constexpr const char* kStateTopic = "robot/state";

// The team-done protocol: every state_period_s a robot broadcasts (unreliable-latest, priority
// 4) two bytes: whether its mission is complete and whether its back-end is in a round. The team
// is done once this robot and every peer are complete, no robot is in a round and no round this
// robot led ended for settle_s. Done is final.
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
  void HandleStates(uint64_t* rejected, std::string* last_error);
  // Broadcasts this robot's state when due. Errors: the transport refusing.
  Status MaybeBroadcast(double now_s, bool complete, bool in_round);
  // `rounds_led`: how many rounds this robot's back-end led so far.
  void Update(double now_s, bool complete, bool in_round, size_t rounds_led);
  NodeStopReason stop_reason() const { return stop_reason_; }

 private:
  comms::Transport* transport_;
  RobotId self_;
  double state_period_s_, settle_s_;
  std::map<RobotId, bool> peer_complete_;
  std::map<RobotId, bool> peer_in_round_;
  double next_state_s_ = 0.0;
  double quiet_since_s_ = 0.0;
  size_t rounds_seen_ = 0;
  NodeStopReason stop_reason_ = NodeStopReason::kRunning;
};

// The back-end's estimate of the own poses, as a checkpoint record.
CheckpointRecord MakeCheckpoint(const distributed::Agent& agent, RobotId self, double mission_s);

// The graph to start a back-end from after a restart: the own poses of `chain` (consecutive
// odometry records, in order) with their odometry edges. Poses are in the odometry frame, unless
// the robot is robot 0 (global frame) or `checkpoint` is in the global frame: then the
// checkpoint's estimates are used, poses after it chained by odometry from the previous one.
// `*global` says which frame the graph is in; `*used_checkpoint` whether the checkpoint was used.
PoseGraph RestoredGraph(RobotId self, const std::vector<const OdometryRecord*>& chain,
                        const std::optional<CheckpointRecord>& checkpoint, bool* global,
                        bool* used_checkpoint);

// Hands the next pose of an odometry chain to the back-end (between its rounds). `previous` is
// the chain's pose before it (null for the first pose of the chain, which starts the agent's
// graph if it has none). Once in the global frame a pose continues from the back-end's latest
// estimate of the previous one.
Status AddChainPose(distributed::Agent* agent, RobotId self, const OdometryRecord& record,
                    const OdometryRecord* previous);

// Own poses (the back-end's estimate) with every measurement that touches them; other robots'
// poses those measurements touch at the back-end's latest estimate of them, or placed by the
// measurement. Symbol keys; `fixed` (when given) is added to the fixed set.
PoseGraph NodeGraph(const distributed::Agent& agent, RobotId self,
                    std::optional<GlobalPoseId> fixed);

}  // namespace chorus::robot
