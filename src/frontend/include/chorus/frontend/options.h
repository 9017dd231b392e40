#pragma once
// Options and statistics of the front-end agent (agent.h).

#include <array>
#include <cstdint>
#include <string>

#include "chorus/frontend/coarsening.h"
#include "chorus/frontend/messages.h"
#include "chorus/vision/place_recognition.h"
#include "chorus/vision/verification.h"

namespace chorus::frontend {

struct FrontendOptions {
  // Publish every n_b-th keyframe's BoW vector (paper: n_b = 3; 1 publishes all).
  uint32_t bow_every_n = 3;
  // Vectors per BoW message: fresh vectors are batched until this many are waiting or
  // bow_flush_period_s passed; resend answers are split into messages of at most this many.
  size_t max_bow_per_message = 16;
  double bow_flush_period_s = 1.0;
  // Every this many seconds a robot tells the reachable robots that need its vectors how many
  // it has published (an empty BoW message), so that gaps at the end of a stream are seen.
  double bow_heartbeat_period_s = 5.0;
  // Every this many seconds a robot looks for gaps in the BoW vectors it received and asks the
  // reachable robot with the most missing vectors to resend up to max_resend_vectors of them.
  double resend_period_s = 5.0;
  size_t max_resend_vectors = 256;
  // Place recognition on BoW vectors (alpha = 0.5 as the paper, Kimera-Multi's 50 database
  // results, the querying robot's last 10 keyframes excluded).
  vision::PlaceRecognitionOptions place;
  // Candidates kept per query, best normalized score first (Kimera-Multi-LCD: the best match).
  size_t max_candidates_per_query = 1;
  // Geometric verification (vision defaults: mono then stereo RANSAC, Kimera's thresholds).
  vision::VerificationOptions verification;
  // Which loop closures to look for.
  bool intra_robot = true;
  bool inter_robot = true;
  // Candidate queue (verified best score first); beyond this the lowest-scoring are dropped.
  size_t max_candidate_queue = 2000;
  // Keyframe requests in flight at once (keyframes are the bulk of the traffic), and how long to
  // wait for an answer before asking again (at most max_keyframe_attempts times in total).
  size_t max_keyframe_requests_in_flight = 2;
  double keyframe_request_timeout_s = 10.0;
  int max_keyframe_attempts = 3;
  // Peer keyframes kept after verification (most recent first), so that further candidates with
  // the same peer keyframe are verified without asking for it again (0: none).
  size_t peer_keyframe_cache = 16;
  // Verifications run per Tick without a request (intra-robot candidates and cached peer
  // keyframes; bounds the compute of one Tick).
  size_t max_intra_verifications_per_tick = 4;
  // A loop closure not acknowledged after this long is sent again (while the peer is reachable).
  double loop_closure_resend_s = 3.0;
  // Own keyframes kept to verify and to answer keyframe requests (oldest evicted beyond).
  size_t max_own_keyframes = 20000;
  // Published BoW vectors kept to answer resend requests (oldest evicted beyond).
  size_t max_published_kept = 100000;
  // Peer BoW vectors kept per peer in the place-recognition database (new ones refused beyond).
  size_t max_peer_vectors = 100000;
  // Coarse nodes of own keyframes (their anchors travel with keyframes and loop closures).
  CoarseningOptions coarsening;

  bool IsValid(std::string* why) const;
};

struct MessageCounter {
  uint64_t messages = 0;
  uint64_t bytes = 0;
};

struct FrontendStats {
  uint64_t keyframes_added = 0;
  uint64_t keyframes_evicted = 0;
  // BoW exchange.
  uint64_t bow_published = 0;      // own vectors selected for publication (every n_b-th)
  uint64_t bow_received = 0;       // distinct peer vectors stored
  uint64_t bow_duplicates = 0;     // peer vectors received again
  uint64_t bow_recovered = 0;      // distinct peer vectors that came in resend answers
  uint64_t bow_missing = 0;        // peer vectors known to exist, not received (now)
  uint64_t bow_unrecoverable = 0;  // peer vectors the owner had evicted before we got them
  uint64_t bow_refused = 0;        // peer vectors beyond max_peer_vectors
  uint64_t resend_requests_sent = 0;
  uint64_t resend_requests_received = 0;
  uint64_t resend_vectors_sent = 0;
  // Place recognition and verification.
  uint64_t place_queries = 0;
  uint64_t candidates = 0;              // above alpha
  uint64_t candidates_queued = 0;       // new pairs entering the queue
  uint64_t candidates_repeated = 0;     // pairs already queued or verified
  uint64_t candidates_dropped = 0;      // pushed out of a full queue
  uint64_t candidates_abandoned = 0;    // keyframe unavailable or no answer after all attempts
  uint64_t keyframe_requests_sent = 0;  // including repeats after a timeout
  uint64_t keyframe_request_timeouts = 0;
  uint64_t keyframe_responses_sent = 0;
  uint64_t keyframe_requests_unavailable = 0;  // answered "not kept"
  uint64_t keyframe_cache_hits = 0;            // candidates verified with a cached peer keyframe
  uint64_t verifications = 0;
  uint64_t verified = 0;
  uint64_t rejected = 0;
  // Loop closures.
  uint64_t loop_closures_intra = 0;
  uint64_t loop_closures_sent = 0;          // distinct inter-robot ones this robot verified
  uint64_t loop_closure_transmissions = 0;  // including resends
  uint64_t loop_closures_acked = 0;
  uint64_t loop_closures_received = 0;   // distinct, from peers
  uint64_t loop_closure_duplicates = 0;  // received again (ignored, acked again)
  // Bad or unexpected messages (dropped; last_drop_reason says why).
  uint64_t messages_dropped = 0;
  std::string last_drop_reason;
  // Traffic by message type (indexed like Message; MessageName gives the name).
  std::array<MessageCounter, kNumMessageTypes> sent{};
  std::array<MessageCounter, kNumMessageTypes> received{};
  // Current sizes.
  size_t candidate_queue = 0;
  size_t own_keyframes_kept = 0;
  size_t unacked_loop_closures = 0;
  size_t keyframe_requests_in_flight = 0;
  // Nothing queued, in flight or unacknowledged.
  bool Idle() const {
    return candidate_queue == 0 && unacked_loop_closures == 0 && keyframe_requests_in_flight == 0;
  }

  uint64_t BytesSent() const;
  // "sent: bow 40 msgs 12.1 kB, resend_request 3 msgs 0.2 kB, ...; received: ..." (types with
  // traffic only).
  std::string TrafficReport() const;
  // "kf 120, bow rx 80 (missing 0, recovered 12), cand 9, verified 5/9, lc sent 3 acked 3 rx 2"
  std::string BriefReport() const;
};

}  // namespace chorus::frontend
