#pragma once
// One robot's distributed front-end (Kimera-Multi, Section III): place recognition on BoW
// vectors, geometric verification of candidates with the other robot's keyframe, and
// exactly-once delivery of the resulting loop closures to both robots.
//
// Like distributed::Agent it is a pure state machine: no sockets, threads or clocks. The robot
// feeds it its own keyframes (AddKeyframe), the peers' messages (Handle), the robots it can reach
// now (SetReachable) and the time (Tick); it returns envelopes to send (TakeOutbox, each with its
// topic class, see TopicOf) and the loop closures to add to the robot's pose graph
// (TakeLoopClosures). Given the same inputs it does the same thing.
//
// Protocol, for every pair of robots i < j (the smaller id runs the pair's front-end):
//  1. BoW vectors. Every robot publishes the BoW vector of every n_b-th keyframe, numbered
//     seq = 0, 1, 2, ..., to the reachable robots with smaller ids (they are the ones that run
//     place recognition on them), in batches (BowVectorsMsg, best effort: batches may be lost,
//     duplicated or reordered). Every message carries num_published, and a periodic empty
//     message (heartbeat) reports it too, so receivers know which seqs exist.
//  2. Gaps. Every resend_period_s a robot counts, per peer with a larger id, the seqs below that
//     peer's num_published it has not received, and sends one ResendRequestMsg (at most
//     max_resend_vectors seqs, as ranges) to the reachable peer with the most missing vectors;
//     the peer answers with BowVectorsMsg(resend = true) on the reliable control topic. Vectors
//     the owner no longer keeps (below its first_kept) are counted unrecoverable, not re-asked.
//  3. Place recognition. Robot i keeps its own keyframes' BoW vectors and each peer j's vectors
//     in separate databases. When a vector arrives, whichever of the pair came second queries
//     the other side (own keyframe vs peer j's vectors, peer vector vs own keyframes), so every
//     pair is scored once whatever the arrival order; the score is normalized by the querying
//     robot's previous vector and candidates above alpha enter a bounded queue. Own keyframes
//     are also queried against the own database (intra-robot loop closures, recent ones
//     excluded).
//  4. Verification, in order of promise (normalized score): for an inter-robot candidate robot i
//     requests keyframe (j, b) (KeyframeRequestMsg; a bounded number in flight, retried after a
//     timeout, abandoned after max_keyframe_attempts), j answers with the encoded keyframe and
//     its coarse anchor (KeyframeResponseMsg), and i verifies it against its own keyframe with
//     vision::VerifyKeyframes. Intra-robot candidates are verified locally.
//  5. Loop closures. A verified inter-robot candidate gets a unique id (verifier, counter); the
//     verifier adds it to its own graph at once and sends LoopClosureMsg to j until j acks it
//     (LoopClosureAckMsg). j adds a loop closure the first time it sees its id and acks every
//     copy, so each loop closure enters both graphs exactly once.
//
// A driver (the robot process) runs, every few hundred milliseconds:
//   agent.SetReachable(robots_reachable_now, now);
//   for (const comms::Message& m : inbox) agent.HandleBytes(m.origin, m.payload, now);
//   agent.Tick(now);  // and AddKeyframe(keyframe, T_odom_body, now) as keyframes come
//   for (LoopClosure& lc : agent.TakeLoopClosures()) { persist(lc); graph.add(lc.measurement); }
//   for (Envelope& e : agent.TakeOutbox()) publish(TopicOf(e.message), e.to, Encode(e.message));
// with the three topics of TopicOf (messages.h) declared on the transport.
//
// Persistence (the robot's job): store every loop closure from TakeLoopClosures() before sending
// the envelopes of the same step (the agent acks a loop closure in the step it is received), and
// the acks seen (stats / AckedLoopClosures). After a restart: RestoreLoopClosure() each stored
// one first, then AddKeyframe() the stored keyframes in order (seqs are a function of the
// keyframe order, so they come out the same; pairs with a restored loop closure are not verified
// again, and unacknowledged ones are resent).
//
// Relative poses are between body frames: T_from_to = T_body_sensor_a * T_sa_sb *
// T_body_sensor_b^-1, with the verification covariance carried through that composition.

#include <memory>
#include <set>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/frontend/messages.h"
#include "chorus/frontend/options.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/vocabulary.h"

namespace chorus::frontend {

// A loop closure to add to the robot's keyframe-level pose graph.
struct LoopClosure {
  LoopClosureId id;
  // from = the verifier's keyframe; T_from_to between body frames; information from the
  // verification covariance. known_inlier is false (the back-end's robust estimation decides).
  Measurement measurement;
  CoarseAnchor from_anchor;  // coarse nodes of both keyframes
  CoarseAnchor to_anchor;
  double score = 0;  // normalized BoW score
  int inliers = 0;
  bool intra_robot = false;
  double time_s = 0;  // when this robot got it (verified or received)
};

// What AbandonPeer dropped: work that needed a robot that left the team.
struct AbandonedWork {
  uint64_t candidates = 0;         // queued candidates with its keyframes
  uint64_t keyframe_requests = 0;  // requests for its keyframes in flight
  uint64_t unacked_loop_closures = 0;  // verified here, sent, never acknowledged
  uint64_t bow_missing = 0;            // its vectors known to exist, never received
  uint64_t Total() const {
    return candidates + keyframe_requests + unacked_loop_closures + bow_missing;
  }
};

class FrontendAgent {
 public:
  // `num_words`: size of the vocabulary every robot uses (bounds BoW word ids).
  static Result<FrontendAgent> Create(RobotId id, size_t num_words, const FrontendOptions& options);
  // With a vocabulary: keyframes without a BoW vector get one (and a direct index) here.
  static Result<FrontendAgent> Create(RobotId id, std::shared_ptr<const vision::Vocabulary> vocab,
                                      const FrontendOptions& options);
  ~FrontendAgent();
  FrontendAgent(FrontendAgent&&) noexcept;
  FrontendAgent& operator=(FrontendAgent&&) noexcept;

  // A new own keyframe (id.robot = this robot, pose ids increasing) and its odometry pose.
  // Must Validate(); must carry a BoW vector unless the agent has a vocabulary.
  Status AddKeyframe(vision::Keyframe keyframe, const Pose3& T_odom_body, double now_s);
  // Robots this one can reach now (itself excluded).
  void SetReachable(const std::set<RobotId>& robots, double now_s);
  // A message from a peer (already decoded). Malformed or unexpected messages are dropped and
  // counted (stats().last_drop_reason); the return value says why, for the caller's log.
  Status Handle(const Envelope& envelope, double now_s);
  // Decodes bytes (codec.h) from `from` and handles them.
  Status HandleBytes(RobotId from, std::span<const uint8_t> bytes, double now_s);
  // Restores a loop closure from durable storage (before keyframes are replayed): it is known
  // (a copy from the peer is ignored and acked), its pair is not verified again, and if this
  // robot verified it and it was not acknowledged it is sent again until acked. Not returned by
  // TakeLoopClosures. Errors: a loop closure not touching this robot, or one already known.
  Status RestoreLoopClosure(const LoopClosure& loop_closure, bool acknowledged);
  // Ids of the inter-robot loop closures this robot verified that the peer acknowledged.
  std::set<LoopClosureId> AckedLoopClosures() const;
  // `peer` left the team for good (its goodbye): drops the work that needs it (returned, for the
  // robot's counts; its unacknowledged loop closures stay in loop_closures()), and from now on
  // ignores its BoW vectors and offers no candidate with its keyframes. Idle() and bow_missing
  // no longer wait for it. A second call returns nothing.
  AbandonedWork AbandonPeer(RobotId peer);
  // How many BoW vectors `peer` (a larger id) published as far as this robot knows (0 before
  // any of its BoW messages arrived).
  uint64_t PeerPublished(RobotId peer) const;

  // Periodic work: BoW flush and heartbeats, resend requests, keyframe requests and timeouts,
  // intra-robot verifications, loop-closure resends.
  void Tick(double now_s);

  std::vector<Envelope> TakeOutbox();
  // Loop closures added since the last call (each exactly once over the agent's life).
  std::vector<LoopClosure> TakeLoopClosures();

  RobotId id() const;
  // Every loop closure this robot has added, by id.
  const std::map<LoopClosureId, LoopClosure>& loop_closures() const;
  // Coarse anchors of the own keyframes.
  const Coarsener& coarsener() const;
  // Coarse anchors of the peers' keyframes that this robot's loop closures touch (the
  // `external` argument of CoarsenGraph for this robot's keyframe graph).
  std::map<GlobalPoseId, CoarseAnchor> PeerAnchors() const;
  // Stats (current sizes and missing counts are updated by the call).
  FrontendStats stats() const;

 private:
  struct Impl;
  explicit FrontendAgent(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::frontend
