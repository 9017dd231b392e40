#pragma once
// One robot of the team, as a process runs it: replays its mission (odometry poses and the loop
// closures it detects, each when it becomes available), exchanges inter-robot loop closures with
// the other robot (sent until acknowledged; stored durably before the acknowledgement), runs the
// distributed back-end over the comms transport (BackendLink) and keeps everything in its Store,
// from which a restarted process resumes (the back-end starts from the latest checkpoint).
//
// Topics (reliable): "robot/loop_closure" (priority 5), "robot/loop_closure_ack" (priority 5),
// the back-end's (priority 7); and "robot/state" (unreliable-latest, priority 4): whether the
// robot finished its mission, so that the team knows when everyone is done, and goodbyes (a
// robot that left is not waited for: the work that needed it is abandoned and counted in
// NodeStats; see node_common.h for the protocol).
//
// The node never sleeps and never reads a clock: the application calls Step(now) with the
// mission time, after polling the transport.

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "chorus/comms/transport.h"
#include "chorus/distributed/agent.h"
#include "chorus/graph/trajectory.h"
#include "chorus/robot/backend_link.h"
#include "chorus/robot/mission.h"
#include "chorus/robot/store.h"

namespace chorus::robot {

struct NodeOptions {
  distributed::BackendOptions backend;
  BackendLinkOptions link;
  // An inter-robot loop closure not acknowledged this long after it was sent is sent again
  // (the receiver stores each id once and acknowledges every copy), seconds > 0.
  double resend_period_s = 2.0;
  // Period of back-end checkpoints in the store (only between rounds), seconds > 0.
  double checkpoint_period_s = 5.0;
  // Period of the "robot/state" broadcast, seconds > 0.
  double state_period_s = 0.5;
  // The team is done once every robot finished its mission and no robot was in a back-end round
  // (nor did one end) for this long, seconds >= 0.
  double settle_s = 3.0;

  bool IsValid(std::string* why) const;
};

enum class NodeStopReason {
  kRunning,
  kTeamDone,  // every robot finished and the back-end settled
  kLeft,      // told to leave before the team was done (Leave); the peers were told
};
const char* ToString(NodeStopReason reason);

struct NodeStats {
  uint64_t poses = 0;                  // own poses in the graph
  uint64_t loop_closures_detected = 0; // found by this robot (intra and inter)
  uint64_t loop_closures_received = 0; // inter-robot ones received from their detector
  uint64_t duplicates_received = 0;    // copies of loop closures already stored (re-acked)
  uint64_t acks_received = 0, duplicate_acks = 0;
  uint64_t resends = 0;
  uint64_t rejected_messages = 0;      // malformed or inconsistent loop-closure / ack messages
  uint64_t checkpoints = 0;
  // Restored from the store at start: poses, loop closures, whether a checkpoint was used.
  uint64_t restored_poses = 0, restored_loop_closures = 0;
  bool restored_checkpoint = false;
  std::string last_error;  // the last rejected message: why, origin and topic
  // Peers that left the team (their goodbye, see node_common.h) while this robot still ran, and
  // the work that needed them, abandoned: own inter-robot loop closures they never acknowledged
  // or that were detected after they left (in this robot's graph, perhaps not in theirs), and
  // expected ones they never sent.
  uint64_t departed_peers = 0;
  uint64_t abandoned_unacked_loop_closures = 0;
  uint64_t abandoned_expected_loop_closures = 0;
};

// Something to log (JSON lines in the app).
struct NodeEvent {
  enum class Kind { kLoopClosureDetected, kLoopClosureReceived, kLoopClosureAcked, kRoundEnded };
  Kind kind;
  double t_s = 0.0;   // mission time
  uint64_t id = 0;    // loop closure id
  RobotId peer;       // the other robot
  Measurement measurement;
  distributed::RoundSummary round;  // kRoundEnded
};
const char* ToString(NodeEvent::Kind kind);

class TeamMonitor;  // node_common.h (private)

class RobotNode {
 public:
  // The transport and store must outlive the node.
  RobotNode(RobotMission mission, comms::Transport* transport, Store* store, NodeOptions options);
  ~RobotNode();

  // Restores the graph from the store and registers the topics. Errors: invalid options, a
  // store whose contents do not belong to this robot's mission, a refusing transport.
  Status Start(double now_s);
  // Adds what became available by mission time `mission_s`, handles received messages, resends,
  // checkpoints and runs the back-end, whose timers (and the resend, checkpoint and settle
  // periods) run on `now_s`, the transport's clock in seconds. Errors only for a failing store
  // or transport.
  Status Step(double mission_s, double now_s);

  // Every own pose and own loop closure added and acknowledged, every expected loop closure
  // received.
  bool MissionComplete() const;
  NodeStopReason stop_reason() const;
  // Stops taking part before the team is done (SIGTERM): the following Steps say goodbye, so
  // that the peers abandon (and count) the work that needs this robot instead of waiting for it.
  void Leave();

  // Own poses (the back-end's estimate, global frame once aligned) with every measurement that
  // touches them; other robots' poses that inter-robot loop closures touch are included at the
  // back-end's latest estimate of them. Symbol keys.
  PoseGraph Graph() const;
  Trajectory OwnTrajectory() const;
  const distributed::Agent& agent() const { return *agent_; }
  const BackendLink& link() const { return *link_; }
  const NodeStats& stats() const { return stats_; }
  std::vector<NodeEvent> TakeEvents();

 private:
  Status Restore(double now_s);
  Status AddDue(double mission_s);
  // Hands stored poses and measurements to the agent (between its rounds).
  Status FlushToAgent();
  Status HandleLoopClosures(double mission_s);
  Status HandleAcks(double mission_s);
  Status MaybeCheckpoint(double now_s, double mission_s);
  // Drops the work that needs peers that left (goodbyes seen by the team monitor).
  void AbandonDeparted();

  RobotMission mission_;
  comms::Transport* transport_;
  Store* store_;
  NodeOptions options_;
  std::unique_ptr<distributed::Agent> agent_;
  std::unique_ptr<BackendLink> link_;
  size_t next_pose_ = 0;        // index into mission_.poses
  size_t next_detect_ = 0;      // index into mission_.detects
  size_t agent_poses_ = 0;      // mission_.poses handed to the agent
  std::vector<Measurement> pending_;  // stored, not yet handed to the agent
  std::map<uint64_t, double> last_sent_s_;  // unacked inter-robot loop closures
  std::set<uint64_t> expected_;  // mission_.receives not yet stored
  std::set<RobotId> was_reachable_;  // the back-end link's reachable set at the last Step
  std::unique_ptr<TeamMonitor> team_;  // state broadcast and team-done (node_common.h)
  double next_checkpoint_s_ = 0.0;
  NodeStats stats_;
  std::vector<NodeEvent> events_;
};

}  // namespace chorus::robot
