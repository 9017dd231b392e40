// TransportCore: the optional state file (outbox, acknowledgements, delivered marks).
#include "chorus/common/log.h"
#include "core.h"

namespace chorus::comms::internal {
namespace {

wire::StateRecord MessageRecord(RobotId dest, uint32_t topic_id, uint64_t index, uint64_t first_seq,
                                uint32_t chunk_count, uint32_t version, int64_t sent_ns,
                                const std::vector<uint8_t>& payload) {
  wire::StateRecord r;
  auto* sm = r.mutable_message();
  sm->set_topic_id(topic_id);
  sm->set_destination(dest.value());
  sm->set_message_index(index);
  sm->set_first_seq(first_seq);
  sm->set_chunk_count(chunk_count);
  sm->set_payload_version(version);
  sm->set_sent_time_ns(sent_ns);
  sm->set_payload(payload.data(), payload.size());
  return r;
}

wire::StateRecord AckRecord(RobotId dest, uint32_t topic_id, uint64_t acked_seq, uint64_t acked_index) {
  wire::StateRecord r;
  auto* a = r.mutable_ack();
  a->set_topic_id(topic_id);
  a->set_destination(dest.value());
  a->set_acked_seq(acked_seq);
  a->set_acked_index(acked_index);
  return r;
}

wire::StateRecord ReceiveRecord(RobotId origin, uint32_t topic_id, uint64_t epoch, uint64_t seq,
                                uint64_t index) {
  wire::StateRecord r;
  auto* rc = r.mutable_receive();
  rc->set_origin(origin.value());
  rc->set_topic_id(topic_id);
  rc->set_stream_epoch(epoch);
  rc->set_delivered_seq(seq);
  rc->set_delivered_index(index);
  return r;
}

}  // namespace

Status TransportCore::RestoreState(const LoadedState& st) {
  const std::string where = "state file " + options_.state_file + ": ";
  for (const auto& [key, msgs] : st.messages) {
    const RobotId dest(key.second);
    if (!options_.roster.Find(dest) || dest == options_.self)
      return ParseError(where + "outbox for robot " + std::to_string(dest.value()) + ", not in the roster");
    OutStream& s = out_[{dest, key.first}];
    s.dest = dest;
    s.topic_id = key.first;
    auto ack = st.acks.find(key);
    if (ack != st.acks.end()) {
      s.acked_seq = ack->second.acked_seq();
      s.acked_index = ack->second.acked_index();
    }
    for (const wire::StoredMessage& m : msgs) {
      if (!s.messages.empty() && m.message_index() != s.messages.back().index + 1)
        return ParseError(where + "messages of topic#" + std::to_string(key.first) + " to robot " +
                        std::to_string(dest.value()) + " are not consecutive at index " +
                        std::to_string(m.message_index()));
      OutMessage om;
      om.index = m.message_index();
      om.first_seq = m.first_seq();
      om.chunk_count = std::max<uint32_t>(1, m.chunk_count());
      om.version = m.payload_version();
      om.sent_time_ns = m.sent_time_ns();
      om.payload = std::make_shared<const std::vector<uint8_t>>(m.payload().begin(), m.payload().end());
      om.chunks.assign(om.chunk_count, ChunkTx{});
      om.pending = om.chunk_count;
      s.pending_chunks += om.chunk_count;
      s.bytes += om.payload->size();
      s.next_seq = std::max(s.next_seq, om.first_seq + om.chunk_count);
      s.next_index = std::max(s.next_index, om.index + 1);
      s.messages.push_back(std::move(om));
    }
    s.next_seq = std::max(s.next_seq, s.acked_seq + 1);
    s.next_index = std::max(s.next_index, s.acked_index + 1);
  }
  for (const auto& [key, a] : st.acks) {
    const RobotId dest(key.second);
    OutStream& s = out_[{dest, key.first}];
    s.dest = dest;
    s.topic_id = key.first;
    s.acked_seq = std::max(s.acked_seq, a.acked_seq());
    s.acked_index = std::max(s.acked_index, a.acked_index());
    s.next_seq = std::max(s.next_seq, s.acked_seq + 1);
    s.next_index = std::max(s.next_index, s.acked_index + 1);
  }
  for (const auto& [key, r] : st.receives) {
    InStream& s = in_[{RobotId(key.first), key.second}];
    s.epoch = r.stream_epoch();
    s.delivered_seq = s.assembled_seq = r.delivered_seq();
    s.delivered_index = r.delivered_index();
  }
  return Status::Ok();
}

Status TransportCore::PersistMessage(const OutStream& s, const OutMessage& m) {
  return store_->Append(MessageRecord(s.dest, s.topic_id, m.index, m.first_seq, m.chunk_count,
                                      m.version, m.sent_time_ns, *m.payload));
}

void TransportCore::PersistAck(const OutStream& s) {
  if (!store_) return;
  if (Status st = store_->Append(AckRecord(s.dest, s.topic_id, s.acked_seq, s.acked_index)); !st.ok())
    Log().error("comms: {}", st.ToString());
}

Status TransportCore::PersistReceive(RobotId origin, uint32_t topic_id, const InStream& s) {
  return store_->Append(ReceiveRecord(origin, topic_id, s.epoch, s.delivered_seq, s.delivered_index));
}

void TransportCore::MaybeCompact() {
  uint64_t live = 0;
  for (const auto& [k, s] : out_) live += s.bytes + 64 * s.messages.size();
  if (store_->file_bytes() < options_.state_compact_bytes || store_->file_bytes() < 2 * live) return;
  std::vector<wire::StateRecord> records;
  wire::StateRecord meta;
  meta.mutable_meta()->set_robot(options_.self.value());
  meta.mutable_meta()->set_last_incarnation(incarnation_);
  meta.mutable_meta()->set_stream_epoch(stream_epoch_);
  meta.mutable_meta()->set_chunk_bytes(static_cast<uint32_t>(options_.chunk_bytes));
  records.push_back(meta);
  for (const auto& [k, s] : out_) {
    records.push_back(AckRecord(s.dest, s.topic_id, s.acked_seq, s.acked_index));
    for (const OutMessage& m : s.messages)
      records.push_back(MessageRecord(s.dest, s.topic_id, m.index, m.first_seq, m.chunk_count,
                                      m.version, m.sent_time_ns, *m.payload));
  }
  for (const auto& [key, s] : in_)
    records.push_back(ReceiveRecord(key.first, key.second, s.epoch, s.delivered_seq, s.delivered_index));
  if (Status st = store_->Rewrite(records); !st.ok()) Log().error("comms: {}", st.ToString());
}

}  // namespace chorus::comms::internal
