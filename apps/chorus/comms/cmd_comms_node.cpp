// `chorus comms-node`: one robot process of the comms benchmark (started by comms-bench, or by
// hand on each machine with a shared roster). Publishes the benchmark workload over the ENet
// transport, verifies what it receives, and writes a result JSON when told to stop.
//
// Control (stdin, one word per line): "stop" ends the run. Status (stdout): "drained" when every
// reliable message it published has been acknowledged after the publishing time, "busy" when
// that changes again.
#include <fcntl.h>
#include <unistd.h>

#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "chorus/comms/stats.h"
#include "command.h"
#include "comms/bench_common.h"

namespace chorus::app {
namespace {

using namespace chorus::comms;
using comms_bench::NetFlags;

constexpr uint32_t kPoseTag = 1, kKeyframeTag = 2, kStateTag = 3;

struct StreamCheck {
  uint64_t last = 0, count = 0, duplicates = 0, out_of_order = 0;
  uint64_t epoch = 0;  // unreliable: the origin process whose indices `last` counts
};

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string roster, state, result, recv_log, stats_jsonl;
    uint32_t id = 0;
    int64_t start_ns = 0;
    NetFlags net;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("--roster", a->roster, "roster YAML")->required();
  sub.add_option("--id", a->id, "this robot's id")->required();
  sub.add_option("--start-ns", a->start_ns, "CLOCK_MONOTONIC ns of mission time 0 (default: now)");
  sub.add_option("--state", a->state, "transport state file (survives restarts)");
  sub.add_option("--result", a->result, "write the result JSON here on stop");
  sub.add_option("--recv-log", a->recv_log,
                 "append 'origin tag index received_s sent_s hops' per reliable delivery (survives restarts)");
  sub.add_option("--stats-jsonl", a->stats_jsonl, "per-link statistics time series (1 Hz)");
  comms_bench::AddNetFlags(sub, &a->net);
  return [a]() -> int {
    const char* cmd = "comms-node";
    auto roster = LoadRoster(a->roster);
    if (!roster.ok()) return Fail(cmd, roster.status().ToString());
    auto key = LoadTeamKey(roster->team_key_file);
    if (!key.ok()) return Fail(cmd, key.status().ToString());
    const int64_t start = a->start_ns ? a->start_ns : SteadyClock().NowNs();
    ScaledClock clock(a->net.time_scale, start, 0);
    TransportOptions o;
    o.self = RobotId(a->id);
    o.roster = *roster;
    o.key = *key;
    o.state_file = a->state;
    const auto& w = a->net.workload;
    std::string why;
    if (!comms_bench::ApplyNetFlags(a->net, 0, std::max(w.duration_s, 1.0), &o, &why))
      return Fail(cmd, why);
    auto transport = CreateEnetTransport(o, &clock);
    if (!transport.ok()) return Fail(cmd, transport.status().ToString());
    Transport& t = **transport;
    if (!a->net.positions.empty()) {
      auto pos = comms_bench::LoadPositions(a->net.positions);
      if (!pos.ok()) return Fail(cmd, pos.status().ToString());
      for (const auto& p : *pos) t.SetPosition(RobotId(p.robot), SecondsToNs(p.t_s), {p.x, p.y, p.z});
    }
    TopicOptions pose, kf, state;
    pose.priority = 6;
    kf.priority = w.equal_priorities ? pose.priority : 1;
    kf.max_message_bytes = std::max<size_t>(w.keyframe_max_bytes, 1 << 20);
    state.reliability = Reliability::kUnreliableLatest;
    state.priority = 4;
    state.max_message_bytes = 64 << 10;
    for (auto [name, opt] : {std::pair{"pose", pose}, {"keyframe", kf}, {"state", state}})
      if (Status st = t.RegisterTopic(name, opt); !st.ok()) return Fail(cmd, st.ToString());

    // Receive-side verification, restored from the log after a restart.
    std::map<std::pair<uint32_t, uint32_t>, StreamCheck> checks;  // (origin, tag)
    uint64_t corrupt = 0, state_went_back = 0;
    if (!a->recv_log.empty()) {
      // One line per reliable delivery: origin tag index received_s sent_s hops (mission time).
      std::ifstream in(a->recv_log);
      std::string line;
      int n = 0;
      while (std::getline(in, line)) {
        ++n;
        std::istringstream ls(line);
        uint32_t o_, tag;
        uint64_t idx;
        if (!(ls >> o_ >> tag >> idx)) {
          // A torn last line (killed while writing) is dropped; anything else is an error.
          if (in.peek() == std::char_traits<char>::eof()) break;
          return Fail(cmd, a->recv_log + ":" + std::to_string(n) + ": expected 'origin tag index ...'");
        }
        StreamCheck& c = checks[{o_, tag}];
        if (idx <= c.last) ++c.duplicates;
        else if (idx != c.last + 1) ++c.out_of_order;
        c.last = std::max(c.last, idx);
        ++c.count;
      }
    }
    std::FILE* log = a->recv_log.empty() ? nullptr : std::fopen(a->recv_log.c_str(), "a");
    auto on_message = [&](const Message& m) {
      uint32_t origin, dest, tag;
      uint64_t idx;
      if (!comms_bench::VerifyPayload(m.payload, &origin, &dest, &idx, &tag) ||
          origin != m.origin.value() || (tag != kStateTag && (dest != a->id || idx != m.index))) {
        ++corrupt;
        return;
      }
      StreamCheck& c = checks[{origin, tag}];
      if (tag == kStateTag) {
        if (m.epoch > c.epoch) {  // the origin restarted: its indices start again
          c.epoch = m.epoch;
          c.last = 0;
        }
        ++c.count;
        if (m.epoch < c.epoch || idx <= c.last) {
          ++state_went_back;
          return;
        }
        c.last = idx;
        return;
      }
      if (idx <= c.last) ++c.duplicates;
      else if (idx != c.last + 1) ++c.out_of_order;
      c.last = std::max(c.last, idx);
      ++c.count;
      if (log) {
        std::fprintf(log, "%u %u %llu %.3f %.3f %u\n", origin, tag, static_cast<unsigned long long>(idx),
                     NsToSeconds(m.received_time_ns), NsToSeconds(m.sent_time_ns), m.hops);
        std::fflush(log);
      }
    };
    for (const char* topic : {"pose", "keyframe", "state"})
      if (Status st = t.Subscribe(topic, on_message); !st.ok()) return Fail(cmd, st.ToString());

    std::unique_ptr<StatsRecorder> recorder;
    if (!a->stats_jsonl.empty()) {
      recorder = std::make_unique<StatsRecorder>(a->stats_jsonl);
      if (!recorder->ok()) return Fail(cmd, "cannot write " + a->stats_jsonl);
    }
    ::fcntl(0, F_SETFL, ::fcntl(0, F_GETFL) | O_NONBLOCK);
    std::vector<RobotId> others;
    for (const auto& e : roster->robots)
      if (e.id != o.self) others.push_back(e.id);
    std::mt19937_64 rng(a->net.seed * 1000003 + a->id + 17 * t.incarnation());
    std::uniform_int_distribution<size_t> kf_size(w.keyframe_min_bytes, std::max(w.keyframe_min_bytes, w.keyframe_max_bytes));
    const double now0 = NsToSeconds(clock.NowNs());
    double next_pose = std::max(0.0, now0), next_kf = std::max(0.0, now0), next_state = std::max(0.0, now0);
    double next_stats = now0;
    size_t kf_rr = a->id;
    bool drained_reported = false;
    uint64_t state_published = 0;
    std::string input;
    bool stop = false;
    while (!stop) {
      const double now = NsToSeconds(clock.NowNs());
      if (now >= 0 && now < w.duration_s) {
        if (w.pose_hz > 0 && now >= next_pose) {
          for (RobotId d : others) {
            const uint64_t idx = t.Published("pose", d) + 1;
            auto r = t.Publish("pose", d, comms_bench::MakePayload(a->id, d.value(), idx, kPoseTag, w.pose_bytes));
            if (!r.ok()) return Fail(cmd, r.status().ToString());
          }
          next_pose += 1.0 / w.pose_hz;
        }
        if (w.keyframe_hz > 0 && now >= next_kf && !others.empty()) {
          const RobotId d = others[kf_rr++ % others.size()];
          const uint64_t idx = t.Published("keyframe", d) + 1;
          auto r = t.Publish("keyframe", d, comms_bench::MakePayload(a->id, d.value(), idx, kKeyframeTag, kf_size(rng)));
          if (!r.ok()) return Fail(cmd, r.status().ToString());
          next_kf += 1.0 / w.keyframe_hz;
        }
        if (w.state_hz > 0 && now >= next_state) {
          // Our own counter (this process): the transport counts per destination, and only
          // reachable robots get unreliable messages.
          const uint64_t idx = ++state_published;
          auto r = t.Publish("state", kAllRobots, comms_bench::MakePayload(a->id, 0, idx, kStateTag, w.state_bytes));
          if (!r.ok()) return Fail(cmd, r.status().ToString());
          next_state += 1.0 / w.state_hz;
        }
      }
      if (Status st = t.Poll(0.002); !st.ok()) return Fail(cmd, st.ToString());
      if (recorder && now >= next_stats) {
        recorder->Record(t.Stats());
        next_stats += 1.0;
      }
      if (now >= w.duration_s) {
        const bool drained = t.PendingBytes() == 0;
        if (drained != drained_reported) {
          std::cout << (drained ? "drained" : "busy") << std::endl;
          drained_reported = drained;
        }
      }
      char buf[256];
      const ssize_t n = ::read(0, buf, sizeof(buf));
      if (n > 0) input.append(buf, static_cast<size_t>(n));
      if (input.find("stop") != std::string::npos) stop = true;
    }
    if (log) std::fclose(log);
    if (!a->result.empty()) {
      nlohmann::json j;
      j["robot"] = a->id;
      j["incarnation"] = t.incarnation();
      nlohmann::json pub = nlohmann::json::array();
      for (RobotId d : others)
        for (const char* topic : {"pose", "keyframe"})
          pub.push_back({{"destination", d.value()}, {"topic", topic}, {"count", t.Published(topic, d)}});
      j["published"] = pub;
      j["state_published"] = state_published;
      nlohmann::json rec = nlohmann::json::array();
      for (const auto& [k, c] : checks)
        rec.push_back({{"origin", k.first},
                       {"topic", k.second == kPoseTag ? "pose" : k.second == kKeyframeTag ? "keyframe" : "state"},
                       {"last", c.last}, {"count", c.count}, {"duplicates", c.duplicates},
                       {"out_of_order", c.out_of_order}});
      j["received"] = rec;
      j["corrupt"] = corrupt;
      j["state_went_back"] = state_went_back;
      j["stats"] = comms_bench::StatsToJson(t.Stats());
      std::ofstream out(a->result);
      out << j.dump(1) << "\n";
      if (!out) return Fail(cmd, "cannot write " + a->result);
    }
    (void)t.Close();
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kCommsNode, "comms-node",
                        "One robot process of the comms benchmark (ENet transport)", Setup);

}  // namespace
}  // namespace chorus::app
