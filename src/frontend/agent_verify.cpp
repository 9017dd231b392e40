// FrontendAgent: candidates, keyframe requests, geometric verification, loop closures.

#include <Eigen/LU>
#include <algorithm>

#include "agent_impl.h"
#include "chorus/frontend/codec.h"

namespace chorus::frontend {
namespace {

// The latest non-empty vector of `robot` in `db` before `id` (the normalizer of a query).
const vision::BowVector* PreviousIn(const vision::BowDatabase& db, GlobalPoseId id) {
  std::optional<GlobalPoseId> prev = db.PreviousOf(id);
  while (prev) {
    const vision::BowVector* v = db.Find(*prev);
    if (v != nullptr && !v->empty()) return v;
    prev = db.PreviousOf(*prev);
  }
  return nullptr;
}

}  // namespace

static LoopClosureMsg ToMessage(const LoopClosure& lc);

// --- candidates ------------------------------------------------------------------------------

void FrontendAgent::Impl::Offer(const Candidate& c) {
  if (departed.count(c.other.robot)) return;  // left the team
  ++stats.candidates;
  if (!seen_pairs.insert({c.own, c.other}).second) {
    ++stats.candidates_repeated;
    return;
  }
  ++stats.candidates_queued;
  queue.insert(c);
  while (queue.size() > options.max_candidate_queue) {
    queue.erase(std::prev(queue.end()));  // the least promising
    ++stats.candidates_dropped;
  }
}

void FrontendAgent::Impl::QueryOwnKeyframe(const GlobalPoseId& kf, const vision::BowVector& bow) {
  const size_t k = options.max_candidates_per_query;
  if (options.intra_robot) {
    ++stats.place_queries;
    std::vector<vision::PlaceCandidate> found = own_db.Query(kf, bow);
    for (size_t i = 0; i < found.size() && i < k; ++i) {
      Offer({kf, found[i].id, found[i].normalized_score});
    }
  }
  if (!options.inter_robot || peers.empty()) return;
  const vision::BowVector* previous = PreviousIn(own_db.database(), kf);
  if (previous == nullptr) return;
  for (const auto& [r, p] : peers) {
    ++stats.place_queries;
    std::vector<vision::PlaceCandidate> found = p.db.Query(kf, bow, previous);
    for (size_t i = 0; i < found.size() && i < k; ++i) {
      Offer({kf, found[i].id, found[i].normalized_score});
    }
  }
}

void FrontendAgent::Impl::QueryPeerVector(const GlobalPoseId& kf, const vision::BowVector& bow,
                                          PeerBow& peer) {
  const vision::BowVector* previous = PreviousIn(peer.db.database(), kf);
  if (previous == nullptr) {
    // Out of order: query again when an earlier vector arrives (it normalizes the score).
    peer.unnormalized.insert(kf.pose.value());
    return;
  }
  ++stats.place_queries;
  std::vector<vision::PlaceCandidate> found = own_db.Query(kf, bow, previous);
  for (size_t i = 0; i < found.size() && i < options.max_candidates_per_query; ++i) {
    Offer({found[i].id, kf, found[i].normalized_score});
  }
}

// --- verification ----------------------------------------------------------------------------

void FrontendAgent::Impl::Dispatch(double now_s) {
  size_t intra_done = 0;
  for (auto it = queue.begin(); it != queue.end();) {
    const Candidate c = *it;
    auto own_it = own.find(c.own.pose.value());
    if (own_it == own.end()) {  // evicted
      ++stats.candidates_abandoned;
      it = queue.erase(it);
      continue;
    }
    if (c.intra()) {
      if (intra_done >= options.max_intra_verifications_per_tick) {
        ++it;
        continue;
      }
      auto other = own.find(c.other.pose.value());
      it = queue.erase(it);
      if (other == own.end()) {
        ++stats.candidates_abandoned;
        continue;
      }
      ++intra_done;
      Verify(c, own_it->second.keyframe, other->second.keyframe, other->second.anchor, now_s);
      continue;
    }
    if (const CachedKeyframe* hit = Cached(c.other)) {
      if (intra_done >= options.max_intra_verifications_per_tick) {
        ++it;
        continue;
      }
      it = queue.erase(it);
      ++intra_done;
      ++stats.keyframe_cache_hits;
      Verify(c, own_it->second.keyframe, hit->keyframe, hit->anchor, now_s);
      continue;
    }
    // Wait while the keyframe is already on its way (it will be cached) or the peer is away.
    const bool requested = options.peer_keyframe_cache > 0 &&
                           std::any_of(in_flight.begin(), in_flight.end(), [&](const auto& r) {
                             return r.second.candidate.other == c.other;
                           });
    if (requested || in_flight.size() >= options.max_keyframe_requests_in_flight ||
        reachable.count(c.other.robot) == 0) {
      ++it;
      continue;
    }
    const uint64_t rid = next_request_id++;
    in_flight.emplace(rid, KeyframeRequest{c, now_s, 1});
    ++stats.keyframe_requests_sent;
    Send(c.other.robot, KeyframeRequestMsg{id, rid, c.other});
    it = queue.erase(it);
  }
}

void FrontendAgent::Impl::CheckTimeouts(double now_s) {
  for (auto it = in_flight.begin(); it != in_flight.end();) {
    KeyframeRequest& r = it->second;
    if (now_s - r.sent_s < options.keyframe_request_timeout_s) {
      ++it;
      continue;
    }
    ++stats.keyframe_request_timeouts;
    const RobotId peer = r.candidate.other.robot;
    if (r.attempts >= options.max_keyframe_attempts) {
      ++stats.candidates_abandoned;
    } else if (reachable.count(peer)) {
      // Ask again under a new id (a late answer to the old one is then ignored).
      const uint64_t rid = next_request_id++;
      KeyframeRequest again{r.candidate, now_s, r.attempts + 1};
      ++stats.keyframe_requests_sent;
      Send(peer, KeyframeRequestMsg{id, rid, r.candidate.other});
      it = in_flight.erase(it);
      in_flight.emplace(rid, again);
      continue;
    } else {
      queue.insert(r.candidate);  // the peer left: wait in the queue for it to come back
    }
    it = in_flight.erase(it);
  }
}

Status FrontendAgent::Impl::OnKeyframeRequest(RobotId from, const KeyframeRequestMsg& m) {
  const std::string where =
      "front-end: keyframe request from robot " + std::to_string(from.value());
  if (m.requester != from) return Drop(InvalidArgument(where + ": requester is not the sender"));
  if (m.keyframe.robot != id) return Drop(InvalidArgument(where + ": not a keyframe of ours"));
  KeyframeResponseMsg reply;
  reply.responder = id;
  reply.request_id = m.request_id;
  reply.keyframe = m.keyframe;
  auto it = own.find(m.keyframe.pose.value());
  if (it == own.end()) {
    ++stats.keyframe_requests_unavailable;
  } else {
    reply.available = true;
    reply.anchor = it->second.anchor;
    reply.keyframe_bytes = vision::EncodeKeyframe(it->second.keyframe);
  }
  ++stats.keyframe_responses_sent;
  Send(from, std::move(reply));
  return Status::Ok();
}

Status FrontendAgent::Impl::OnKeyframeResponse(RobotId from, const KeyframeResponseMsg& m,
                                               double now_s) {
  const std::string where =
      "front-end: keyframe response from robot " + std::to_string(from.value());
  if (m.responder != from) return Drop(InvalidArgument(where + ": responder is not the sender"));
  auto it = in_flight.find(m.request_id);
  if (it == in_flight.end()) return Status::Ok();  // late answer to a request asked again
  if (it->second.candidate.other != m.keyframe) {
    return Drop(InvalidArgument(where + ": answers request " + std::to_string(m.request_id) +
                                " with keyframe " + m.keyframe.ToString()));
  }
  const Candidate c = it->second.candidate;
  in_flight.erase(it);
  if (!m.available) {
    ++stats.candidates_abandoned;
    return Status::Ok();
  }
  Result<vision::Keyframe> kf = vision::DecodeKeyframe(m.keyframe_bytes, where);
  if (!kf.ok()) {
    ++stats.candidates_abandoned;
    return Drop(kf.status());
  }
  if (kf->id != c.other) {
    ++stats.candidates_abandoned;
    return Drop(InvalidArgument(where + ": keyframe bytes hold " + kf->id.ToString()));
  }
  auto own_it = own.find(c.own.pose.value());
  if (own_it == own.end()) {
    ++stats.candidates_abandoned;
    return Status::Ok();
  }
  Verify(c, own_it->second.keyframe, *kf, m.anchor, now_s);
  Cache(std::move(kf).value(), m.anchor);
  return Status::Ok();
}

const FrontendAgent::Impl::CachedKeyframe* FrontendAgent::Impl::Cached(
    const GlobalPoseId& kf) const {
  for (const CachedKeyframe& c : peer_cache) {
    if (c.keyframe.id == kf) return &c;
  }
  return nullptr;
}

void FrontendAgent::Impl::Cache(vision::Keyframe keyframe, const CoarseAnchor& anchor) {
  if (options.peer_keyframe_cache == 0 || Cached(keyframe.id) != nullptr) return;
  peer_cache.insert(peer_cache.begin(), CachedKeyframe{std::move(keyframe), anchor});
  if (peer_cache.size() > options.peer_keyframe_cache) peer_cache.pop_back();
}

void FrontendAgent::Impl::Verify(const Candidate& c, const vision::Keyframe& a,
                                 const vision::Keyframe& b, const CoarseAnchor& b_anchor,
                                 double now_s) {
  ++stats.verifications;
  Result<vision::VerificationResult> r = vision::VerifyKeyframes(a, b, options.verification);
  if (!r.ok() || !r->verified() || !r->metric) {
    ++stats.rejected;
    return;
  }
  // Body-frame relative pose and its information (the extrinsics are constants).
  const Pose3& X = a.T_body_sensor;
  const Pose3& Y = b.T_body_sensor;
  // vision's covariance is over the decoupled perturbation (t + dt, R Exp(w)) of T_a_b; a
  // measurement's information weighs Between(Z, Z_hat) = [R^T dt; w]: rotate the translation
  // block into the measurement's frame first.
  Matrix6d P = Matrix6d::Identity();
  P.topLeftCorner<3, 3>() = r->T_a_b.R().transpose();
  const Matrix6d info_sensor = (P * r->covariance * P.transpose()).inverse();
  Measurement meas;
  meas.from = a.id;
  meas.to = b.id;
  meas.T_from_to = X * r->T_a_b * Y.Inverse();
  meas.information = ComposeInformation(Y, info_sensor);
  std::string why;
  if (!meas.T_from_to.AllFinite() || !IsValidInformation(meas.information, &why)) {
    ++stats.rejected;
    return;
  }
  ++stats.verified;
  LoopClosure lc;
  lc.id = {id, next_loop_closure++};
  lc.measurement = meas;
  lc.from_anchor = *coarsener.Find(a.id.pose);
  lc.to_anchor = b_anchor;
  lc.score = c.score;
  lc.inliers = r->stereo_inliers;
  lc.intra_robot = c.intra();
  lc.time_s = now_s;
  loop_closures.emplace(lc.id, lc);
  fresh.push_back(lc);
  if (lc.intra_robot) {
    ++stats.loop_closures_intra;
    return;
  }
  ++stats.loop_closures_sent;
  unacked.emplace(lc.id, UnackedLoopClosure{ToMessage(lc)});
  ResendLoopClosures(now_s);
}

// --- peers that left --------------------------------------------------------------------------

AbandonedWork FrontendAgent::AbandonPeer(RobotId peer) {
  Impl& d = *impl_;
  AbandonedWork w;
  if (peer == d.id || !d.departed.insert(peer).second) return w;
  w.candidates = std::erase_if(d.queue, [&](const Candidate& c) { return c.other.robot == peer; });
  w.keyframe_requests = std::erase_if(
      d.in_flight, [&](const auto& r) { return r.second.candidate.other.robot == peer; });
  w.unacked_loop_closures = std::erase_if(
      d.unacked, [&](const auto& u) { return u.second.message.to.robot == peer; });
  auto it = d.peers.find(peer);
  if (it != d.peers.end()) {
    w.bow_missing = it->second.Missing();
    it->second.departed = true;
  }
  d.stats.candidates_abandoned += w.candidates + w.keyframe_requests;
  d.reachable.erase(peer);
  return w;
}

uint64_t FrontendAgent::PeerPublished(RobotId peer) const {
  auto it = impl_->peers.find(peer);
  return it == impl_->peers.end() ? 0 : it->second.num_published;
}

// --- loop closures ---------------------------------------------------------------------------

void FrontendAgent::Impl::ResendLoopClosures(double now_s) {
  for (auto& [lid, u] : unacked) {
    if (reachable.count(u.message.to.robot) == 0) continue;
    if (now_s - u.last_sent_s < options.loop_closure_resend_s) continue;
    u.last_sent_s = now_s;
    ++stats.loop_closure_transmissions;
    Send(u.message.to.robot, u.message);
  }
}

Status FrontendAgent::Impl::OnLoopClosure(RobotId from, const LoopClosureMsg& m, double now_s) {
  const std::string where = "front-end: loop closure from robot " + std::to_string(from.value());
  if (m.id.verifier != from) return Drop(InvalidArgument(where + ": verifier is not the sender"));
  if (m.to.robot != id) return Drop(InvalidArgument(where + ": not a keyframe of ours"));
  // Our own anchor of our keyframe is authoritative (it is what we sent with the keyframe).
  const CoarseAnchor* mine = coarsener.Find(m.to.pose);
  if (mine == nullptr) {
    return Drop(InvalidArgument(where + ": keyframe " + m.to.ToString() + " unknown here"));
  }
  if (loop_closures.count(m.id)) {
    ++stats.loop_closure_duplicates;
  } else {
    LoopClosure lc;
    lc.id = m.id;
    lc.measurement.from = m.from;
    lc.measurement.to = m.to;
    lc.measurement.T_from_to = m.T_from_to;
    lc.measurement.information = m.information;
    lc.from_anchor = m.from_anchor;
    lc.to_anchor = *mine;
    lc.score = m.score;
    lc.inliers = static_cast<int>(std::min<uint32_t>(m.inliers, INT32_MAX));
    lc.time_s = now_s;
    loop_closures.emplace(lc.id, lc);
    fresh.push_back(lc);
    ++stats.loop_closures_received;
  }
  Send(from, LoopClosureAckMsg{id, m.id});
  return Status::Ok();
}

Status FrontendAgent::Impl::OnAck(RobotId from, const LoopClosureAckMsg& m) {
  const std::string where =
      "front-end: loop-closure ack from robot " + std::to_string(from.value());
  if (m.acker != from) return Drop(InvalidArgument(where + ": acker is not the sender"));
  if (m.id.verifier != id) return Drop(InvalidArgument(where + ": acks another robot's"));
  auto it = unacked.find(m.id);
  if (it == unacked.end()) return Status::Ok();  // a repeated ack
  if (it->second.message.to.robot != from) {
    return Drop(InvalidArgument(where + ": acks a loop closure sent to another robot"));
  }
  unacked.erase(it);
  acked.insert(m.id);
  ++stats.loop_closures_acked;
  return Status::Ok();
}

static LoopClosureMsg ToMessage(const LoopClosure& lc) {
  LoopClosureMsg msg;
  msg.id = lc.id;
  msg.from = lc.measurement.from;
  msg.to = lc.measurement.to;
  msg.T_from_to = lc.measurement.T_from_to;
  msg.information = lc.measurement.information;
  msg.from_anchor = lc.from_anchor;
  msg.to_anchor = lc.to_anchor;
  msg.score = lc.score;
  msg.inliers = static_cast<uint32_t>(std::max(0, lc.inliers));
  return msg;
}

Status FrontendAgent::RestoreLoopClosure(const LoopClosure& lc, bool acknowledged) {
  Impl& d = *impl_;
  const Measurement& m = lc.measurement;
  const std::string where = "front-end: restoring loop closure " +
                            std::to_string(lc.id.verifier.value()) + ":" +
                            std::to_string(lc.id.seq);
  if (m.from.robot != d.id && m.to.robot != d.id) {
    return InvalidArgument(where + ": touches neither keyframe of this robot");
  }
  if (lc.id.verifier != m.from.robot) return InvalidArgument(where + ": verifier is not 'from'");
  if (m.from == m.to) return InvalidArgument(where + ": joins a keyframe to itself");
  std::string why;
  if (!m.T_from_to.AllFinite() || !IsValidInformation(m.information, &why)) {
    return InvalidArgument(where + ": bad relative pose or information " + why);
  }
  if (d.loop_closures.count(lc.id)) return InvalidArgument(where + ": already known");
  d.loop_closures.emplace(lc.id, lc);
  if (m.from.robot == d.id) {
    d.seen_pairs.insert({m.from, m.to});
    d.next_loop_closure = std::max(d.next_loop_closure, lc.id.seq + 1);
    if (m.to.robot != d.id) {
      if (acknowledged) {
        d.acked.insert(lc.id);
      } else {
        d.unacked.emplace(lc.id, UnackedLoopClosure{ToMessage(lc)});
      }
    }
  }
  return Status::Ok();
}

std::set<LoopClosureId> FrontendAgent::AckedLoopClosures() const { return impl_->acked; }

}  // namespace chorus::frontend
