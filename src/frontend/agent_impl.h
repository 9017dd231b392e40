#pragma once
// Private state of FrontendAgent (agent.cpp: keyframes, BoW exchange, dispatch;
// agent_verify.cpp: candidates, keyframe requests, verification, loop closures).

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "chorus/frontend/agent.h"
#include "chorus/vision/place_recognition.h"

namespace chorus::frontend {

struct Candidate {
  GlobalPoseId own;    // this robot's keyframe
  GlobalPoseId other;  // the matched keyframe (own robot for intra-robot candidates)
  double score = 0;    // normalized score (the queue's order)
  bool intra() const { return own.robot == other.robot; }
};
// Best score first; ties by ids (deterministic).
struct CandidateOrder {
  bool operator()(const Candidate& a, const Candidate& b) const {
    if (a.score != b.score) return a.score > b.score;
    if (a.own != b.own) return a.own < b.own;
    return a.other < b.other;
  }
};

// A peer with a larger id: its BoW vectors, searched by this robot.
struct PeerBow {
  explicit PeerBow(size_t num_words, const vision::PlaceRecognitionOptions& o) : db(num_words, o) {}
  uint64_t num_published = 0;
  uint64_t first_kept = 0;
  bool departed = false;  // left the team: nothing is missing any more
  std::set<uint64_t> received;  // seqs
  vision::PlaceRecognizer db;
  std::set<uint64_t> poses;         // keyframes of the vectors in db
  std::set<uint64_t> unnormalized;  // queried before any earlier vector had arrived
  // Missing seqs in [first_kept, num_published) and received seqs below first_kept.
  uint64_t Missing() const;
  uint64_t Unrecoverable() const;
};

struct OwnKeyframe {
  vision::Keyframe keyframe;
  CoarseAnchor anchor;
};

struct KeyframeRequest {
  Candidate candidate;
  double sent_s = 0;
  int attempts = 0;
};

struct UnackedLoopClosure {
  LoopClosureMsg message;
  double last_sent_s = -1e300;
};

struct FrontendAgent::Impl {
  Impl(RobotId id_in, size_t num_words_in, const FrontendOptions& o)
      : id(id_in),
        options(o),
        num_words(num_words_in),
        own_db(num_words_in, o.place),
        coarsener(id_in, o.coarsening) {}

  RobotId id;
  FrontendOptions options;
  size_t num_words;
  std::shared_ptr<const vision::Vocabulary> vocabulary;
  std::set<RobotId> reachable;
  std::set<RobotId> departed;  // AbandonPeer: left the team for good

  // Own keyframes and their BoW database (intra-robot queries, peers' vectors query it).
  vision::PlaceRecognizer own_db;
  std::map<uint64_t, OwnKeyframe> own;  // pose -> keyframe (oldest evicted)
  std::optional<uint64_t> last_pose;
  Coarsener coarsener;

  // Publishing.
  std::map<uint64_t, PublishedBow> published;  // seq -> vector (oldest evicted)
  uint64_t num_published = 0;
  std::vector<uint64_t> pending_live;  // seqs not flushed yet
  double last_flush_s = 0, last_heartbeat_s = 0, last_resend_s = 0;
  bool started = false;

  std::map<RobotId, PeerBow> peers;  // larger ids only

  // Candidates and verification.
  std::set<Candidate, CandidateOrder> queue;
  std::set<std::pair<GlobalPoseId, GlobalPoseId>> seen_pairs;
  std::map<uint64_t, KeyframeRequest> in_flight;  // request id -> request
  // Recently received peer keyframes with their anchors (front = most recent).
  struct CachedKeyframe {
    vision::Keyframe keyframe;
    CoarseAnchor anchor;
  };
  std::vector<CachedKeyframe> peer_cache;
  std::set<LoopClosureId> acked;
  uint64_t next_request_id = 1;

  // Loop closures.
  uint64_t next_loop_closure = 0;
  std::map<LoopClosureId, LoopClosure> loop_closures;
  std::map<LoopClosureId, UnackedLoopClosure> unacked;
  std::vector<LoopClosure> fresh;

  std::vector<Envelope> outbox;
  FrontendStats stats;

  // agent.cpp
  void Send(RobotId to, Message message);
  Status Drop(Status why);
  void FlushBow(double now_s, bool force);
  void Heartbeat(RobotId to);
  void RequestResend(double now_s);
  Status OnBow(RobotId from, const BowVectorsMsg& m, double now_s);
  Status OnResendRequest(RobotId from, const ResendRequestMsg& m);
  // agent_verify.cpp
  void Offer(const Candidate& c);
  void QueryOwnKeyframe(const GlobalPoseId& id, const vision::BowVector& bow);
  void QueryPeerVector(const GlobalPoseId& id, const vision::BowVector& bow, PeerBow& peer);
  void Dispatch(double now_s);
  const CachedKeyframe* Cached(const GlobalPoseId& id) const;
  void Cache(vision::Keyframe keyframe, const CoarseAnchor& anchor);
  void CheckTimeouts(double now_s);
  void ResendLoopClosures(double now_s);
  Status OnKeyframeRequest(RobotId from, const KeyframeRequestMsg& m);
  Status OnKeyframeResponse(RobotId from, const KeyframeResponseMsg& m, double now_s);
  Status OnLoopClosure(RobotId from, const LoopClosureMsg& m, double now_s);
  Status OnAck(RobotId from, const LoopClosureAckMsg& m);
  // Verifies own keyframe `a` against `b` and records the loop closure if it passes.
  void Verify(const Candidate& c, const vision::Keyframe& a, const vision::Keyframe& b,
              const CoarseAnchor& b_anchor, double now_s);
};

}  // namespace chorus::frontend
