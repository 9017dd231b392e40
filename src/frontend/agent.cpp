#include "chorus/frontend/agent.h"

#include <algorithm>

#include "agent_impl.h"
#include "chorus/frontend/codec.h"

namespace chorus::frontend {

uint64_t PeerBow::Missing() const {
  if (departed || num_published <= first_kept) return 0;
  const auto lo = received.lower_bound(first_kept);
  const uint64_t have = static_cast<uint64_t>(std::distance(lo, received.end()));
  return num_published - first_kept - std::min(have, num_published - first_kept);
}

uint64_t PeerBow::Unrecoverable() const {
  const auto lo = received.lower_bound(first_kept);
  return first_kept - static_cast<uint64_t>(std::distance(received.begin(), lo));
}

// --- construction ----------------------------------------------------------------------------

FrontendAgent::FrontendAgent(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FrontendAgent::~FrontendAgent() = default;
FrontendAgent::FrontendAgent(FrontendAgent&&) noexcept = default;
FrontendAgent& FrontendAgent::operator=(FrontendAgent&&) noexcept = default;

Result<FrontendAgent> FrontendAgent::Create(RobotId id, size_t num_words,
                                            const FrontendOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("front-end options: " + why);
  if (num_words == 0) return InvalidArgument("front-end: vocabulary has no words");
  if (id.value() > kMaxRobotId) return InvalidArgument("front-end: robot id out of range");
  return FrontendAgent(std::make_unique<Impl>(id, num_words, options));
}

Result<FrontendAgent> FrontendAgent::Create(RobotId id,
                                            std::shared_ptr<const vision::Vocabulary> vocab,
                                            const FrontendOptions& options) {
  if (!vocab) return InvalidArgument("front-end: null vocabulary");
  CHORUS_ASSIGN_OR_RETURN(FrontendAgent agent, Create(id, vocab->num_words(), options));
  agent.impl_->vocabulary = std::move(vocab);
  return agent;
}

RobotId FrontendAgent::id() const { return impl_->id; }
const std::map<LoopClosureId, LoopClosure>& FrontendAgent::loop_closures() const {
  return impl_->loop_closures;
}
const Coarsener& FrontendAgent::coarsener() const { return impl_->coarsener; }

std::map<GlobalPoseId, CoarseAnchor> FrontendAgent::PeerAnchors() const {
  std::map<GlobalPoseId, CoarseAnchor> out;
  for (const auto& [id, lc] : impl_->loop_closures) {
    if (lc.measurement.from.robot != impl_->id) out[lc.measurement.from] = lc.from_anchor;
    if (lc.measurement.to.robot != impl_->id) out[lc.measurement.to] = lc.to_anchor;
  }
  return out;
}

std::vector<Envelope> FrontendAgent::TakeOutbox() { return std::exchange(impl_->outbox, {}); }
std::vector<LoopClosure> FrontendAgent::TakeLoopClosures() {
  return std::exchange(impl_->fresh, {});
}

FrontendStats FrontendAgent::stats() const {
  FrontendStats s = impl_->stats;
  s.bow_missing = 0;
  s.bow_unrecoverable = 0;
  for (const auto& [r, p] : impl_->peers) {
    s.bow_missing += p.Missing();
    s.bow_unrecoverable += p.Unrecoverable();
  }
  s.candidate_queue = impl_->queue.size();
  s.own_keyframes_kept = impl_->own.size();
  s.unacked_loop_closures = impl_->unacked.size();
  s.keyframe_requests_in_flight = impl_->in_flight.size();
  return s;
}

// --- own keyframes ---------------------------------------------------------------------------

Status FrontendAgent::AddKeyframe(vision::Keyframe keyframe, const Pose3& T_odom_body,
                                  double now_s) {
  Impl& d = *impl_;
  const std::string where = "front-end: keyframe " + keyframe.id.ToString();
  if (keyframe.id.robot != d.id) return InvalidArgument(where + ": not a keyframe of this robot");
  if (d.last_pose && keyframe.id.pose.value() <= *d.last_pose) {
    return InvalidArgument(where + ": pose ids must increase (last " +
                           std::to_string(*d.last_pose) + ")");
  }
  if (keyframe.bow.empty() && d.vocabulary && !keyframe.descriptors.empty()) {
    keyframe.bow = d.vocabulary->Transform(keyframe.descriptors, &keyframe.direct_index,
                                           d.vocabulary->DefaultDirectIndexLevel());
  }
  CHORUS_RETURN_IF_ERROR(keyframe.Validate(where));
  CHORUS_RETURN_IF_ERROR(keyframe.bow.Validate(d.num_words, where + " BoW"));
  CHORUS_ASSIGN_OR_RETURN(CoarseAnchor anchor, d.coarsener.Add(keyframe.id.pose, T_odom_body));
  d.last_pose = keyframe.id.pose.value();
  ++d.stats.keyframes_added;

  // Query before adding (the keyframe is not its own candidate).
  d.QueryOwnKeyframe(keyframe.id, keyframe.bow);
  CHORUS_RETURN_IF_ERROR(d.own_db.Add(keyframe.id, keyframe.bow).status());

  if ((d.stats.keyframes_added - 1) % d.options.bow_every_n == 0) {
    PublishedBow p{d.num_published, keyframe.id.pose, keyframe.bow};
    d.published.emplace(p.seq, std::move(p));
    d.pending_live.push_back(d.num_published);
    ++d.num_published;
    ++d.stats.bow_published;
    while (d.published.size() > d.options.max_published_kept)
      d.published.erase(d.published.begin());
  }
  const uint64_t pose = keyframe.id.pose.value();
  d.own.emplace(pose, OwnKeyframe{std::move(keyframe), anchor});
  while (d.own.size() > d.options.max_own_keyframes) {
    d.own.erase(d.own.begin());
    ++d.stats.keyframes_evicted;
  }
  d.FlushBow(now_s, false);
  return Status::Ok();
}

// --- sending ---------------------------------------------------------------------------------

void FrontendAgent::Impl::Send(RobotId to, Message message) {
  MessageCounter& c = stats.sent[message.index()];
  ++c.messages;
  c.bytes += EncodedSize(message);
  outbox.push_back({id, to, std::move(message)});
}

Status FrontendAgent::Impl::Drop(Status why) {
  ++stats.messages_dropped;
  stats.last_drop_reason = why.message();
  return why;
}

void FrontendAgent::Impl::FlushBow(double now_s, bool force) {
  if (pending_live.empty()) return;
  const bool due = force || pending_live.size() >= options.max_bow_per_message ||
                   now_s - last_flush_s >= options.bow_flush_period_s;
  if (!due) return;
  last_flush_s = now_s;
  BowVectorsMsg m;
  m.owner = id;
  m.num_published = num_published;
  m.first_kept = published.empty() ? num_published : published.begin()->first;
  for (uint64_t seq : pending_live) {
    auto it = published.find(seq);
    if (it != published.end()) m.vectors.push_back(it->second);
  }
  pending_live.clear();
  // Only robots with smaller ids search this robot's vectors; unreachable ones miss the batch
  // and recover it through resend requests.
  for (RobotId r : reachable) {
    if (r < id) Send(r, m);
  }
}

void FrontendAgent::Impl::Heartbeat(RobotId to) {
  BowVectorsMsg m;
  m.owner = id;
  m.num_published = num_published;
  m.first_kept = published.empty() ? num_published : published.begin()->first;
  Send(to, std::move(m));
}

void FrontendAgent::SetReachable(const std::set<RobotId>& robots, double now_s) {
  Impl& d = *impl_;
  std::set<RobotId> next = robots;
  next.erase(d.id);
  // A robot that searches our vectors and just came back learns at once how many exist.
  for (RobotId r : next) {
    if (r < d.id && d.reachable.count(r) == 0) d.Heartbeat(r);
  }
  d.reachable = std::move(next);
  (void)now_s;
}

void FrontendAgent::Impl::RequestResend(double now_s) {
  last_resend_s = now_s;
  RobotId best;
  uint64_t most = 0;
  for (const auto& [r, p] : peers) {
    if (reachable.count(r) == 0) continue;
    const uint64_t missing = p.Missing();
    if (missing > most) {
      most = missing;
      best = r;
    }
  }
  if (most == 0) return;
  const PeerBow& p = peers.at(best);
  ResendRequestMsg m;
  m.requester = id;
  m.owner = best;
  size_t asked = 0;
  uint64_t seq = p.first_kept;
  auto it = p.received.lower_bound(seq);
  while (seq < p.num_published && asked < options.max_resend_vectors &&
         m.missing.size() < kMaxSeqRanges) {
    if (it != p.received.end() && *it == seq) {
      ++seq;
      ++it;
      continue;
    }
    // A gap [seq, end) up to the next received seq or the end of the stream.
    uint64_t end = it == p.received.end() ? p.num_published : *it;
    end = std::min<uint64_t>(end, seq + (options.max_resend_vectors - asked));
    m.missing.push_back({seq, end});
    asked += end - seq;
    seq = end;
  }
  ++stats.resend_requests_sent;
  Send(best, std::move(m));
}

// --- receiving -------------------------------------------------------------------------------

Status FrontendAgent::HandleBytes(RobotId from, std::span<const uint8_t> bytes, double now_s) {
  Result<Message> m = Decode(bytes, "robot " + std::to_string(from.value()));
  if (!m.ok()) return impl_->Drop(m.status());
  return Handle({from, impl_->id, std::move(m).value()}, now_s);
}

Status FrontendAgent::Handle(const Envelope& e, double now_s) {
  Impl& d = *impl_;
  MessageCounter& c = d.stats.received[e.message.index()];
  ++c.messages;
  c.bytes += EncodedSize(e.message);
  const std::string where = std::string("front-end: ") + MessageName(e.message) + " from robot " +
                            std::to_string(e.from.value());
  if (e.to != d.id) return d.Drop(InvalidArgument(where + ": addressed to another robot"));
  if (e.from == d.id) return d.Drop(InvalidArgument(where + ": from this robot itself"));
  return std::visit(
      [&](const auto& m) -> Status {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, BowVectorsMsg>) return d.OnBow(e.from, m, now_s);
        if constexpr (std::is_same_v<T, ResendRequestMsg>) return d.OnResendRequest(e.from, m);
        if constexpr (std::is_same_v<T, KeyframeRequestMsg>) return d.OnKeyframeRequest(e.from, m);
        if constexpr (std::is_same_v<T, KeyframeResponseMsg>) {
          return d.OnKeyframeResponse(e.from, m, now_s);
        }
        if constexpr (std::is_same_v<T, LoopClosureMsg>) return d.OnLoopClosure(e.from, m, now_s);
        if constexpr (std::is_same_v<T, LoopClosureAckMsg>) return d.OnAck(e.from, m);
      },
      e.message);
}

Status FrontendAgent::Impl::OnBow(RobotId from, const BowVectorsMsg& m, double now_s) {
  (void)now_s;
  const std::string where = "front-end: bow from robot " + std::to_string(from.value());
  if (m.owner != from) return Drop(InvalidArgument(where + ": vectors of another robot"));
  if (from < id) {
    return Drop(InvalidArgument(where + ": a robot with a smaller id runs this pair itself"));
  }
  if (!options.inter_robot || departed.count(from)) return Status::Ok();
  for (const PublishedBow& v : m.vectors) {
    Status st = v.bow.Validate(num_words, where + " seq " + std::to_string(v.seq));
    if (!st.ok()) return Drop(st);
  }
  PeerBow& p = peers.try_emplace(from, num_words, options.place).first->second;
  p.num_published = std::max(p.num_published, m.num_published);
  p.first_kept = std::max(p.first_kept, m.first_kept);
  Status first_error;
  for (const PublishedBow& v : m.vectors) {
    if (p.received.count(v.seq)) {
      ++stats.bow_duplicates;
      continue;
    }
    if (p.received.size() >= options.max_peer_vectors) {
      ++stats.bow_refused;
      continue;
    }
    const GlobalPoseId kf(from, v.keyframe);
    Result<vision::BowDatabase::AddOutcome> added = p.db.Add(kf, v.bow);
    if (!added.ok()) {
      // The same keyframe under another seq with a different vector: the peer is inconsistent.
      if (first_error.ok()) first_error = added.status();
      continue;
    }
    p.received.insert(v.seq);
    ++stats.bow_received;
    if (m.resend) ++stats.bow_recovered;
    if (*added == vision::BowDatabase::AddOutcome::kAdded) {
      p.poses.insert(v.keyframe.value());
      QueryPeerVector(kf, v.bow, p);
      // A later vector that arrived first and had nothing to normalize with is queried now.
      auto next = p.poses.upper_bound(v.keyframe.value());
      if (next != p.poses.end() && p.unnormalized.erase(*next)) {
        const GlobalPoseId later(from, PoseId(*next));
        QueryPeerVector(later, *p.db.database().Find(later), p);
      }
    }
  }
  if (!first_error.ok()) return Drop(InvalidArgument(where + ": " + first_error.message()));
  return Status::Ok();
}

Status FrontendAgent::Impl::OnResendRequest(RobotId from, const ResendRequestMsg& m) {
  const std::string where = "front-end: resend request from robot " + std::to_string(from.value());
  if (m.requester != from) return Drop(InvalidArgument(where + ": requester is not the sender"));
  if (m.owner != id) return Drop(InvalidArgument(where + ": asks for another robot's vectors"));
  ++stats.resend_requests_received;
  BowVectorsMsg reply;
  reply.owner = id;
  reply.num_published = num_published;
  reply.first_kept = published.empty() ? num_published : published.begin()->first;
  reply.resend = true;
  size_t total = 0;
  for (const SeqRange& r : m.missing) {
    for (auto it = published.lower_bound(r.begin);
         it != published.end() && it->first < r.end && total < options.max_resend_vectors;
         ++it, ++total) {
      reply.vectors.push_back(it->second);
      if (reply.vectors.size() >= options.max_bow_per_message) {
        stats.resend_vectors_sent += reply.vectors.size();
        Send(from, reply);
        reply.vectors.clear();
      }
    }
  }
  // The last (possibly empty) answer still tells the requester what is kept.
  stats.resend_vectors_sent += reply.vectors.size();
  Send(from, std::move(reply));
  return Status::Ok();
}

// --- periodic work ---------------------------------------------------------------------------

void FrontendAgent::Tick(double now_s) {
  Impl& d = *impl_;
  if (!d.started) {
    d.started = true;
    d.last_heartbeat_s = d.last_resend_s = now_s;
  }
  d.FlushBow(now_s, false);
  if (now_s - d.last_heartbeat_s >= d.options.bow_heartbeat_period_s) {
    d.last_heartbeat_s = now_s;
    d.FlushBow(now_s, true);
    for (RobotId r : d.reachable) {
      if (r < d.id) d.Heartbeat(r);
    }
  }
  if (now_s - d.last_resend_s >= d.options.resend_period_s) d.RequestResend(now_s);
  d.CheckTimeouts(now_s);
  d.Dispatch(now_s);
  d.ResendLoopClosures(now_s);
}

}  // namespace chorus::frontend
