#include "chorus/comms/stats.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "chorus/comms/clock.h"

namespace chorus::comms {

void DelayStats::Add(double s) {
  ++count;
  sum_s += s;
  max_s = std::max(max_s, s);
}

uint64_t DropCounters::Total() const {
  return malformed_frame + bad_mac + replayed + wrong_receiver + stale_incarnation + undecodable +
         oversized + unknown_topic + bad_version + unknown_source + no_route + hop_limit +
         relay_queue_full + out_of_window + inbox_overflow + unauthenticated_link;
}

StatsRecorder::StatsRecorder(const std::string& path) : out_(path, std::ios::trunc) {}

void StatsRecorder::Record(const StatsSnapshot& s) {
  const double dt = have_prev_ ? NsToSeconds(s.t_ns - prev_.t_ns) : 0.0;
  auto rate = [&](uint64_t now, uint64_t before) {
    return dt > 0 ? static_cast<double>(now - std::min(now, before)) / dt : 0.0;
  };
  for (const LinkStats& l : s.links) {
    const LinkStats* p = nullptr;
    if (have_prev_)
      for (const LinkStats& q : prev_.links)
        if (q.peer == l.peer) p = &q;
    nlohmann::json j;
    j["t_s"] = NsToSeconds(s.t_ns);
    j["robot"] = s.self.value();
    j["peer"] = l.peer.value();
    j["up"] = l.up;
    j["socket_bytes_sent"] = l.socket_bytes_sent;
    j["socket_bytes_received"] = l.socket_bytes_received;
    j["socket_bytes_sent_per_s"] = p ? rate(l.socket_bytes_sent, p->socket_bytes_sent) : 0.0;
    j["socket_bytes_received_per_s"] = p ? rate(l.socket_bytes_received, p->socket_bytes_received) : 0.0;
    j["frame_bytes_sent_per_s"] = p ? rate(l.frame_bytes_sent, p->frame_bytes_sent) : 0.0;
    j["rtt_ms"] = l.rtt_ms;

    j["injected_lost"] = l.injected.lost;
    j["injected_admitted"] = l.injected.admitted;
    j["queue_frames"] = l.queue_frames;
    j["queue_bytes"] = l.queue_bytes;
    j["driver_queued_bytes"] = l.driver_queued_bytes;
    for (const PathSnapshot& ps : s.paths) {
      if (ps.destination != l.peer) continue;
      j["path_srtt_s"] = ps.control.srtt_s;
      j["path_rto_s"] = ps.control.rto_s;
      j["path_window_bytes"] = ps.control.window_bytes;
      j["path_in_flight_bytes"] = ps.in_flight_bytes;
      j["path_lost_by_ack"] = ps.lost_by_ack;
      j["path_lost_by_timeout"] = ps.lost_by_timeout;
    }
    nlohmann::json topics = nlohmann::json::object();
    for (const auto& [name, ts] : l.topics) {
      const TopicLinkStats* pt = nullptr;
      if (p) {
        auto it = p->topics.find(name);
        if (it != p->topics.end()) pt = &it->second;
      }
      topics[name] = {{"bytes_sent", ts.bytes_sent},
                      {"bytes_received", ts.bytes_received},
                      {"bytes_sent_per_s", pt ? rate(ts.bytes_sent, pt->bytes_sent) : 0.0},
                      {"bytes_received_per_s", pt ? rate(ts.bytes_received, pt->bytes_received) : 0.0}};
    }
    j["topics"] = topics;
    // Delay of messages from this peer (any topic), cumulative.
    double dmax = 0, dsum = 0;
    uint64_t dn = 0;
    for (const auto& [key, rs] : s.received) {
      if (key.first != l.peer) continue;
      dmax = std::max(dmax, rs.delay.max_s);
      dsum += rs.delay.sum_s;
      dn += rs.delay.count;
    }
    j["delay_max_s"] = dmax;
    j["delay_avg_s"] = dn ? dsum / static_cast<double>(dn) : 0.0;
    out_ << j.dump() << "\n";
  }
  out_.flush();
  prev_ = s;
  have_prev_ = true;
}

}  // namespace chorus::comms
