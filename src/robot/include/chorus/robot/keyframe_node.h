#pragma once
// One robot of the team at the keyframe level, as the paper's Fig. 2 runs it: keyframes in, loop
// closures found with the peers by the distributed front-end (frontend::FrontendAgent: BoW
// exchange, place recognition, keyframe requests, geometric verification, exactly-once loop
// closures), the coarsened pose graph handed to the distributed back-end (distributed::Agent over
// BackendLink) incrementally, and the optimized trajectory out (coarse nodes, and every keyframe
// recovered from its node).
//
// Driving contract (the same as RobotNode's): the application polls the transport, then calls
// Step(mission_s, now_s); the node never sleeps and never reads a clock. Keyframes whose
// timestamp is <= mission_s are added in order.
//
// Topics: the front-end's three (frontend::TopicOf: "frontend/bow" unreliable-latest priority 2,
// "frontend/control" reliable priority 3, "frontend/keyframe" reliable priority 1, each with an
// optional per-link byte budget from the options), "robot/state" (unreliable-latest, priority 4:
// mission complete / in a round, for the team-done protocol shared with RobotNode) and the
// back-end's topic (priority 7, BackendLink). Every front-end priority is below the back-end's,
// so keyframe traffic never delays back-end messages on a congested link.
//
// Coarse graph (what Graph() returns and `graph.g2o` holds): own coarse node k is
// GlobalPoseId(robot, k) (frontend/coarsening.h), posed at its anchor keyframe's odometry pose
// (continued from the back-end's estimate once the robot is in the global frame). The odometry
// edge into node k is the keyframe-level odometry edge that crosses into it (from the keyframe
// before node k's anchor to the anchor, information from `odometry`), mapped with
// frontend::MapMeasurement. Every loop closure from the front-end is mapped to coarse nodes with
// its two anchors; one inside a single node is dropped (counted in
// stats().loop_closures_internal). Nodes and loop closures enter the back-end between its rounds.
//
// Persistence (Store, see store.h):
//   - own keyframes: kKeyframe (pose = keyframe index, bytes = vision::EncodeKeyframe with its
//     BoW vector) and kOdometry (keyframe index, t_ns, T_odom_body, keyframe-level odometry edge
//     from the previous keyframe);
//   - every loop closure from FrontendAgent::TakeLoopClosures, stored BEFORE that step's
//     envelopes are published (the front-end acks a received one in the same step): kPeerData
//     with topic kLoopClosureDataTopic, peer = verifier, key = the verifier's sequence number,
//     bytes = EncodeFrontendLoopClosure (ids, keyframe-level measurement, both anchors, score,
//     inliers, intra flag, time); fsync'ed;
//   - acknowledgements the front-end received for loop closures this robot verified: kPeerData
//     with topic kLoopClosureAckDataTopic, peer = the acker, key = sequence number, no bytes;
//   - back-end checkpoints (kCheckpoint: coarse node estimates), every checkpoint_period_s
//     between rounds.
// After kill -9 and restart (a new node on the same Store): every stored loop closure is
// restored into the front-end (RestoreLoopClosure, acknowledged or not), the stored keyframes
// are replayed into the front-end (AddKeyframe) and the coarse graph, the back-end starts from
// the latest checkpoint (poses after it chained by odometry) with every stored loop closure, and
// the stream continues from the next keyframe. Nothing acknowledged is lost or duplicated: a
// peer's copy of a restored loop closure is acked and ignored, a restored unacknowledged one is
// resent until acked.
//
// A peer whose process restarted (the transport's kRestarted event, seen by BackendLink) is held
// out of the front-end's reachable set for peer_restart_hold_s: the transport first redelivers
// what the old process had not acknowledged (and the restarted peer's acks of those come back),
// so the front-end's own loop-closure resends and keyframe requests do not duplicate that burst.
//
// Bad bytes from peers never crash the node: the front-end drops and counts them (with origin
// and topic, stats().rejected_messages / last_error), BackendLink does the same for its topic.

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "chorus/comms/transport.h"
#include "chorus/distributed/agent.h"
#include "chorus/frontend/agent.h"
#include "chorus/graph/trajectory.h"
#include "chorus/robot/backend_link.h"
#include "chorus/robot/keyframe_mission.h"
#include "chorus/robot/node.h"
#include "chorus/robot/store.h"

namespace chorus::robot {

// kPeerData topics of the node's front-end records (see the header comment).
inline constexpr const char* kLoopClosureDataTopic = "robot/frontend_loop_closure";
inline constexpr const char* kLoopClosureAckDataTopic = "robot/frontend_loop_closure_ack";

// Record bytes of a front-end loop closure (little-endian, versioned):
//   u8 version (1) | u32 verifier | u64 seq | measurement (from, to, T, information, known_inlier,
//   weight as the store's records) | anchor from | anchor to (node id, T_node_keyframe) |
//   f64 score | i32 inliers | u8 intra | f64 time_s
std::vector<uint8_t> EncodeFrontendLoopClosure(const frontend::LoopClosure& loop_closure);
// Checks everything RestoreLoopClosure relies on (finite poses, valid information, anchors of the
// measurement's robots, the intra flag consistent with the robots); `source` names the record in
// errors.
Result<frontend::LoopClosure> DecodeFrontendLoopClosure(const std::vector<uint8_t>& bytes,
                                                        const std::string& source);

// Information of a keyframe-level odometry step, the same noise model as the simulator's
// keyframe-rate odometry (sim::KeyframeSimOptions::KeyframeRateOdometry): translation sigma
// max(min_translation_sigma_m, translation_sigma_fraction * length) per axis, rotation sigma
// max(min_rotation_sigma_rad, sqrt(yaw_sigma_rad_per_sqrt_m^2 * length +
// (rotation_sigma_per_rad * angle)^2)) per axis.
struct KeyframeOdometryNoise {
  double translation_sigma_fraction = 0.01;  // >= 0
  double min_translation_sigma_m = 0.0016;   // > 0
  double yaw_sigma_rad_per_sqrt_m = 2.0e-3;  // >= 0
  double rotation_sigma_per_rad = 0.01;      // >= 0
  double min_rotation_sigma_rad = 6.3e-5;    // > 0

  Matrix6d Information(const Pose3& T_from_to) const;
  bool IsValid(std::string* why) const;
};

struct KeyframeNodeOptions {
  // The front-end (place recognition, verification, BoW exchange, coarsening at d = 2 m, ...).
  // frontend.place.recent_keyframes_excluded is replaced at Start, see below.
  frontend::FrontendOptions frontend;
  // Intra-robot place recognition ignores the own keyframes of the last this many metres of
  // travel: ceil(recent_excluded_distance_m / mission.MedianSpacingM()) keyframes (>= 0; a
  // negative value keeps frontend.place.recent_keyframes_excluded as given). Default 10 m.
  //
  // Why: Kimera-Distributed excludes the last dist_local = 10 keyframes, at Kimera-VIO's keyframe
  // rate (~5 Hz at ~1 m/s) about 2 m of travel; the vision default of 10 keyframes assumes that
  // rate. Simulated keyframes are 0.2 m apart, and a forward camera that sees up to max_depth
  // (12 m) shares most landmarks with the keyframes of the last ~10 m it drove through: those
  // verify, but they are odometry neighbours, not revisits (and at 2 m they would flood the
  // candidate queue with pairs inside one coarse node or adjacent ones). 10 m (50 keyframes
  // here) keeps the paper's "not the keyframes just passed" meaning for any keyframe spacing.
  double recent_excluded_distance_m = 10.0;
  // Per-link byte budgets of the front-end topics, bytes/s (0 = unlimited): fresh BoW vectors,
  // protocol control (resend requests and answers, keyframe requests, loop closures, acks) and
  // keyframes (the bulk of the traffic).
  double bow_budget_bytes_per_s = 0.0;
  double control_budget_bytes_per_s = 0.0;
  double keyframe_budget_bytes_per_s = 0.0;
  // Largest front-end message accepted on each topic, bytes (a keyframe response carries one
  // encoded keyframe: 300 features are ~30 kB).
  size_t max_frontend_message_bytes = 4u << 20;
  // ...except on the unreliable BoW topic, whose messages travel as one frame each (not
  // chunked), so they must fit the transport's max_frame_body_bytes: a batch of 16 vectors of
  // 300 words is ~60 kB. Default 256 KiB.
  size_t max_bow_message_bytes = 256u << 10;
  // Noise model of the keyframe-level odometry edges.
  KeyframeOdometryNoise odometry;
  // The distributed back-end and its link (topic priority 7).
  distributed::BackendOptions backend;
  BackendLinkOptions link;
  // The base station of the centralized baseline (`chorus base`, base_messages.h): when set,
  // every own keyframe (with its BoW vector) is also published to it on kBaseKeyframeTopic as
  // it enters the front-end (stored keyframes again after a restart: the base ignores
  // duplicates), and a BaseEndOfStreamMsg once the whole stream was added. It is kept out of
  // the front-end's and the back-end's reachable sets. Unset: no traffic to a base.
  std::optional<RobotId> base_station;
  // With a base station: once this robot is otherwise done (the team is done, it left, or the
  // application called StartBaseDrain, as `chorus robot` does on SIGTERM) the node keeps running
  // (stop_reason() stays kRunning while the team is done) until the base acknowledged every
  // message of its base/keyframe stream (every keyframe and the end of stream), for at most
  // this many seconds on the transport clock (wall time in `chorus robot`), >= 0 (0: no wait).
  // The wait ends at once while the base is unreachable (the transport declares a peer down
  // link_timeout_s after its last heartbeat: a dead base is not waited for). What the base never
  // acknowledged is counted (stats().base_keyframes_unacked). Default 60 s: a starved link to
  // the base carries a few hundred keyframes more, and a run is not held for minutes.
  double base_drain_timeout_s = 60.0;
  // Period of back-end checkpoints in the store (only between rounds), seconds > 0.
  double checkpoint_period_s = 5.0;
  // Period of the "robot/state" broadcast, seconds > 0.
  double state_period_s = 0.5;
  // The team is done once every robot finished its mission and no robot was in a back-end round
  // (nor did one end) for this long, seconds >= 0.
  double settle_s = 3.0;
  // A peer that restarted is kept out of the front-end's reachable set this long, seconds >= 0
  // (default: the front-end's loop-closure resend period).
  double peer_restart_hold_s = 3.0;
  // Experiments only (`chorus robot` priorities.equal): accept a back-end link priority at or
  // below the front-end's (3 and below), to measure what the priority scheme buys.
  bool allow_backend_priority_below_frontend = false;

  bool IsValid(std::string* why) const;
};

// The wait for the base station's acknowledgements (KeyframeNodeOptions::base_drain_timeout_s).
enum class BaseDrain {
  kNotStarted,       // this robot is not done yet
  kDraining,         // done, waiting for the base's acknowledgements
  kAcked,            // the base acknowledged every message that was queued for it
  kBaseUnreachable,  // the base was unreachable (dead or out of range): not waited for
  kTimeout,          // base_drain_timeout_s passed with messages unacknowledged
  kNoBase,           // no base station configured
};
const char* ToString(BaseDrain drain);

struct KeyframeNodeStats {
  // frontend.place.recent_keyframes_excluded in effect (from recent_excluded_distance_m).
  uint64_t recent_keyframes_excluded = 0;
  uint64_t keyframes = 0;     // own keyframes added (restored ones included)
  uint64_t coarse_nodes = 0;  // own coarse nodes (restored ones included)
  uint64_t coarse_nodes_in_backend = 0;
  // Distinct loop closures the front-end produced (restored ones included).
  uint64_t loop_closures_intra = 0;
  uint64_t loop_closures_inter = 0;     // verified here or received, either way
  uint64_t loop_closures_internal = 0;  // both anchors in one coarse node: not in the graph
  uint64_t loop_closures_in_backend = 0;
  uint64_t checkpoints = 0;
  // Restored from the store at Start.
  uint64_t restored_keyframes = 0, restored_loop_closures = 0, restored_acks = 0;
  bool restored_checkpoint = false;
  uint64_t peer_restarts = 0;        // kRestarted events seen
  uint64_t rejected_messages = 0;    // front-end drops (malformed, inconsistent, ...)
  uint64_t rejected_states = 0;      // malformed "robot/state" messages
  uint64_t publish_failures = 0;     // front-end envelopes the transport refused
  uint64_t frontend_bytes_sent = 0;  // encoded front-end envelopes published
  uint64_t base_keyframes_sent = 0;    // keyframes published to the base station
  uint64_t base_publish_failures = 0;  // base messages the transport refused
  bool base_end_sent = false;          // the end-of-stream message went out
  // Own keyframes the base has not acknowledged (refused by the transport, or queued and not
  // acknowledged yet), updated every Step; once the drain is over: never acknowledged.
  uint64_t base_keyframes_unacked = 0;
  BaseDrain base_drain = BaseDrain::kNotStarted;
  double base_drain_s = 0.0;  // time spent in the drain so far (transport clock)
  // Peers that left the team (their goodbye, node_common.h) while this robot still ran, and the
  // front-end work that needed them, abandoned (frontend::AbandonedWork): candidates, keyframe
  // requests, own loop closures they never acknowledged (in this robot's graph, perhaps not in
  // theirs), their BoW vectors never received.
  uint64_t departed_peers = 0;
  frontend::AbandonedWork abandoned;
  std::string last_error;            // the last rejected message: why, origin and topic
  frontend::FrontendStats frontend;  // the front-end's stats at the last Step
};

// Something to log (JSON lines in the app).
struct KeyframeNodeEvent {
  enum class Kind {
    kLoopClosure,       // a new loop closure (verified here or received from its verifier)
    kLoopClosureAcked,  // the peer acknowledged one this robot verified
    kRoundEnded,        // a back-end round this robot led ended
  };
  Kind kind = Kind::kLoopClosure;
  double t_s = 0.0;                    // mission time
  frontend::LoopClosure loop_closure;  // kLoopClosure / kLoopClosureAcked
  bool internal = false;               // kLoopClosure: inside one coarse node (not in the graph)
  Measurement coarse;                  // kLoopClosure, not internal: the coarse measurement
  distributed::RoundSummary round;     // kRoundEnded
};
const char* ToString(KeyframeNodeEvent::Kind kind);

class TeamMonitor;  // node_common.h (private)

class KeyframeNode {
 public:
  // The transport and store must outlive the node.
  KeyframeNode(KeyframeMission mission, comms::Transport* transport, Store* store,
               KeyframeNodeOptions options);
  ~KeyframeNode();

  // Validates the options and the mission, registers the topics and restores from the store
  // (see the header comment). Errors: invalid options or mission, a store whose contents do not
  // belong to this mission (keyframes not a prefix of the stream, corrupt loop-closure records,
  // named by store path and key), a refusing transport.
  Status Start(double now_s);
  // Adds the keyframes due by mission time `mission_s`, runs the front-end (messages, timers),
  // stores its loop closures, publishes its envelopes, feeds the coarse graph to the back-end,
  // runs the back-end, checkpoints and broadcasts the state. Timers run on `now_s`, the
  // transport's clock in seconds. Errors only for a failing store or transport.
  Status Step(double mission_s, double now_s);

  // Every keyframe added, the front-end idle (nothing queued, in flight or unacknowledged, no
  // BoW vector missing, and every BoW vector the peers' states say they published known of)
  // and every coarse node and loop closure handed to the back-end.
  bool MissionComplete() const;
  // The team's stop reason (kRunning until the team is done or this robot left), held at
  // kRunning while the node waits for the base station (base_drain_timeout_s).
  NodeStopReason stop_reason() const;
  // Starts the wait for the base station's acknowledgements now, if it has not started (the
  // node starts it itself once the team is done or it left): for an application that stops
  // the robot (SIGTERM) and keeps calling Step until base_drain_over().
  void StartBaseDrain(double now_s);
  // The wait started and ended (acknowledged, base unreachable, timeout, or no base).
  bool base_drain_over() const;
  // Stops taking part before the team is done (SIGTERM): the following Steps say goodbye, so
  // that the peers abandon (and count) the work that needs this robot instead of waiting for it.
  void Leave();

  // The coarse graph: own nodes (the back-end's estimate, global frame once aligned) with every
  // measurement that touches them; peer nodes touched by inter-robot loop closures at the
  // back-end's latest estimate of them (or placed by the measurement). Symbol keys; robot 0's
  // first node fixed.
  PoseGraph Graph() const;
  // Own coarse nodes as the back-end estimates them (timestamps of their anchor keyframes).
  Trajectory OwnTrajectory() const;
  // Every own keyframe added so far, recovered from the back-end's estimate of its coarse node
  // (frontend::RecoverKeyframePoses), with its timestamp, in keyframe order.
  Result<Trajectory> KeyframeTrajectory() const;

  const KeyframeMission& mission() const { return mission_; }
  const distributed::Agent& agent() const { return *agent_; }
  const frontend::FrontendAgent& frontend() const { return *frontend_; }
  const BackendLink& link() const { return *link_; }
  const KeyframeNodeStats& stats() const { return stats_; }
  // Every loop closure of the front-end (restored ones included), by id.
  const std::map<frontend::LoopClosureId, frontend::LoopClosure>& loop_closures() const;
  // Ids of the loop closures whose coarse measurement is in the back-end's graph.
  const std::set<frontend::LoopClosureId>& loop_closures_in_backend() const { return in_backend_; }
  std::vector<KeyframeNodeEvent> TakeEvents();

 private:
  Status Restore(double now_s);
  Status AddDue(double mission_s, double now_s);
  // An own keyframe into the front-end and the coarse graph (`edge`: keyframe-level odometry
  // from the previous keyframe).
  Status AddKeyframe(vision::Keyframe keyframe, const Pose3& T_odom_body,
                     const std::optional<Measurement>& edge, double now_s);
  void OnLoopClosure(const frontend::LoopClosure& lc, double mission_s, bool restored);
  Status HandleFrontendMessages(double now_s);
  Status StoreLoopClosures(double mission_s);
  Status PublishFrontend();
  void UpdateReachable(double now_s);
  Status FlushToAgent();
  Status MaybeCheckpoint(double now_s, double mission_s);
  // Drops the front-end work that needs peers that left (goodbyes seen by the team monitor).
  void AbandonDeparted();
  // The centralized baseline's copies (options_.base_station set).
  void PublishToBase(const vision::Keyframe& keyframe, const Pose3& T_odom_body);
  void MaybeEndToBase();
  // Counts the base's unacknowledged keyframes and ends the drain when it is due.
  void UpdateBaseDrain(double now_s);

  KeyframeMission mission_;
  comms::Transport* transport_;
  Store* store_;
  KeyframeNodeOptions options_;
  std::optional<frontend::FrontendAgent> frontend_;
  std::unique_ptr<distributed::Agent> agent_;
  std::unique_ptr<BackendLink> link_;
  std::unique_ptr<TeamMonitor> team_;
  size_t next_keyframe_ = 0;           // index into mission_.keyframes
  std::vector<OdometryRecord> nodes_;  // own coarse nodes (pose = node index)
  size_t agent_nodes_ = 0;             // nodes_ handed to the agent
  std::vector<std::pair<frontend::LoopClosureId, Measurement>> pending_;  // not yet in the agent
  std::set<frontend::LoopClosureId> in_backend_;
  std::set<frontend::LoopClosureId> acked_;  // acknowledgements stored
  uint64_t acks_seen_ = 0;                   // front-end's loop_closures_acked at the last scan
  std::map<RobotId, double> held_until_s_;   // restarted peers kept out of the front-end
  std::set<RobotId> frontend_reachable_;
  double next_checkpoint_s_ = 0.0;
  std::optional<double> drain_since_s_;  // when the wait for the base began
  KeyframeNodeStats stats_;
  std::vector<KeyframeNodeEvent> events_;
};

}  // namespace chorus::robot
