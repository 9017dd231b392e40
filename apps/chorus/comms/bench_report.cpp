// The report of `chorus comms-bench`: stream checks, per-link table (Table II), JSON summary.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "command.h"
#include "comms/bench_common.h"

namespace chorus::app::comms_bench {
namespace {

const nlohmann::json* FindLink(const nlohmann::json& stats, uint32_t peer) {
  for (const auto& l : stats["links"])
    if (l["peer"].get<uint32_t>() == peer) return &l;
  return nullptr;
}

}  // namespace

int PrintBenchReport(const std::vector<nlohmann::json>& results, const NetFlags& net,
                     const std::vector<bool>& restarted, bool drained, double drain_s,
                     const std::map<uint16_t, CaptureCount>* capture, const std::string& capture_error,
                     const ConnectedDelay* connected, const std::string& json_path,
                     const std::string& workdir) {
  const int n = static_cast<int>(results.size());
  const double run_s = net.workload.duration_s / net.time_scale + drain_s;
  nlohmann::json out;
  out["robots"] = n;
  out["scenario"] = net.scenario;
  out["loss"] = net.loss;
  out["delay_max_s"] = net.delay_max_s;
  out["duration_s"] = net.workload.duration_s;
  out["time_scale"] = net.time_scale;
  out["drained"] = drained;
  out["drain_s"] = drain_s;
  out["workdir"] = workdir;
  // ---- reliable streams: exactly once, in order
  uint64_t published = 0, delivered = 0, duplicated = 0, out_of_order = 0, missing = 0;
  uint64_t delivered_bytes_est = 0;
  nlohmann::json streams = nlohmann::json::array();
  for (int o = 0; o < n; ++o) {
    for (const auto& p : results[o]["published"]) {
      const uint32_t d = p["destination"];
      const std::string topic = p["topic"];
      const uint64_t pub = p["count"];
      uint64_t count = 0, last = 0, dups = 0, ooo = 0;
      for (const auto& r : results[d]["received"]) {
        if (r["origin"].get<int>() == o && r["topic"] == topic) {
          count = r["count"];
          last = r["last"];
          dups = r["duplicates"];
          ooo = r["out_of_order"];
        }
      }
      published += pub;
      delivered += count - std::min(count, dups);
      duplicated += dups;
      out_of_order += ooo;
      missing += pub > last ? pub - last : 0;
      const double mean_size = topic == "pose" ? static_cast<double>(net.workload.pose_bytes)
                                               : 0.5 * static_cast<double>(net.workload.keyframe_min_bytes + net.workload.keyframe_max_bytes);
      delivered_bytes_est += static_cast<uint64_t>(mean_size * static_cast<double>(count));
      streams.push_back({{"origin", o}, {"destination", d}, {"topic", topic}, {"sent", pub},
                         {"delivered", count}, {"duplicated", dups}, {"out_of_order", ooo}, {"last_index", last}});
    }
  }
  const bool exact = missing == 0 && duplicated == 0 && out_of_order == 0 && delivered == published;
  out["reliable"] = {{"messages_sent", published}, {"messages_delivered", delivered},
                     {"messages_duplicated", duplicated}, {"messages_out_of_order", out_of_order},
                     {"messages_missing", missing}, {"exactly_once_in_order", exact}};
  out["streams"] = streams;
  uint64_t corrupt = 0, went_back = 0;
  for (const auto& r : results) {
    corrupt += r["corrupt"].get<uint64_t>();
    went_back += r["state_went_back"].get<uint64_t>();
  }
  out["corrupt_payloads"] = corrupt;
  out["unreliable_went_back_in_time"] = went_back;
  // ---- per-link table
  std::cout << "comms-bench: " << n << " robots, scenario " << net.scenario << ", loss " << net.loss
            << ", delays up to " << net.delay_max_s << " s, " << net.workload.duration_s
            << " s of publishing + " << std::fixed << std::setprecision(1) << drain_s << " s drain\n";
  std::cout << "link   delay_avg_s delay_max_s  socket_kB/s  pose_kB/s keyframe_kB/s state_kB/s  injected_loss  rtx_share  queue_kB\n";
  nlohmann::json links = nlohmann::json::array();
  double delay_max = 0, delay_sum = 0, lost = 0, admitted = 0;
  uint64_t delay_n = 0;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      const nlohmann::json* ab = FindLink(results[a]["stats"], b);
      const nlohmann::json* ba = FindLink(results[b]["stats"], a);
      if (!ab || !ba) continue;
      double dsum = 0, dmax = 0;
      uint64_t dn = 0;
      for (const auto& r : results[b]["stats"]["received"]) {
        if (r["origin"].get<int>() != a) continue;
        dsum += r["delay_sum_s"].get<double>();
        dn += r["delay_count"].get<uint64_t>();
        dmax = std::max(dmax, r["delay_max_s"].get<double>());
      }
      auto topic_rate = [&](const char* t) {
        const auto& topics = (*ab)["topics"];
        return topics.contains(t) ? topics[t]["bytes_sent"].get<double>() / run_s / 1e3 : 0.0;
      };
      const double inj_lost = (*ba)["injected_lost"].get<double>(), inj_adm = (*ba)["injected_admitted"].get<double>();
      const double sock_rate = (*ab)["socket_bytes_sent"].get<double>() / run_s / 1e3;
      // Reliable chunks a sent to b (all topics) and how many of them were retransmissions; what
      // is still queued for b (priority queues, driver, unacknowledged outbox).
      double chunks = 0, rtx = 0, outbox = 0;
      for (const auto& t : results[a]["stats"]["sent"]) {
        if (t["destination"].get<int>() != b) continue;
        chunks += t["chunks_sent"].get<double>();
        rtx += t["chunks_retransmitted"].get<double>();
        outbox += t["outbox_bytes"].get<double>();
      }
      const double rtx_share = chunks > 0 ? rtx / chunks : 0.0;
      const double queue_kb =
          ((*ab)["queue_bytes"].get<double>() + (*ab)["driver_queued_bytes"].get<double>() + outbox) / 1e3;
      std::cout << std::setw(2) << a << "->" << std::setw(2) << b << std::setprecision(3) << std::setw(13)
                << (dn ? dsum / static_cast<double>(dn) : 0.0) << std::setw(12) << dmax << std::setw(13)
                << std::setprecision(1) << sock_rate << std::setw(11) << topic_rate("pose") << std::setw(14)
                << topic_rate("keyframe") << std::setw(11) << topic_rate("state") << std::setw(14)
                << std::setprecision(3) << (inj_adm > 0 ? inj_lost / inj_adm : 0.0) << std::setw(11)
                << rtx_share << std::setw(10) << std::setprecision(1) << queue_kb
                << "\n";
      links.push_back({{"from", a}, {"to", b}, {"delay_avg_s", dn ? dsum / static_cast<double>(dn) : 0.0},
                       {"delay_max_s", dmax}, {"messages", dn}, {"socket_bytes_per_s", sock_rate * 1e3},
                       {"pose_bytes_per_s", topic_rate("pose") * 1e3},
                       {"keyframe_bytes_per_s", topic_rate("keyframe") * 1e3},
                       {"state_bytes_per_s", topic_rate("state") * 1e3},
                       {"injected_loss", inj_adm > 0 ? inj_lost / inj_adm : 0.0},
                       {"retransmitted_chunk_share", rtx_share}, {"queue_bytes", queue_kb * 1e3},
                       {"link_downs", (*ab)["downs"]}});
      delay_max = std::max(delay_max, dmax);
      delay_sum += dsum;
      delay_n += dn;
      lost += inj_lost;
      admitted += inj_adm;
    }
  }
  out["links"] = links;
  nlohmann::json topic_delay = nlohmann::json::object();
  for (const char* topic : {"pose", "keyframe", "state"}) {
    double sum = 0, mx = 0;
    uint64_t cnt = 0;
    for (const auto& r : results)
      for (const auto& rx : r["stats"]["received"])
        if (rx["topic"] == topic) {
          sum += rx["delay_sum_s"].get<double>();
          cnt += rx["delay_count"].get<uint64_t>();
          mx = std::max(mx, rx["delay_max_s"].get<double>());
        }
    topic_delay[topic] = {{"avg_s", cnt ? sum / static_cast<double>(cnt) : 0.0}, {"max_s", mx}, {"messages", cnt}};
    std::cout << std::setprecision(3) << topic << ": delay avg " << topic_delay[topic]["avg_s"].get<double>()
              << " s, max " << mx << " s over " << cnt << " messages\n";
  }
  out["topic_delay"] = topic_delay;
  double bw_max = 0, bw_sum = 0;
  for (const auto& r : results) {
    const double bw = r["stats"]["host_bytes_sent"].get<double>() / run_s;
    bw_max = std::max(bw_max, bw);
    bw_sum += bw;
  }
  out["table2"] = {{"delay_max_s", delay_max},
                   {"delay_avg_s", delay_n ? delay_sum / static_cast<double>(delay_n) : 0.0},
                   {"bandwidth_max_MB_per_s", bw_max / 1e6},
                   {"bandwidth_avg_MB_per_s", bw_sum / n / 1e6},
                   {"packet_drop_percent", admitted > 0 ? 100.0 * lost / admitted : 0.0}};
  out["throughput_reliable_payload_kB_per_s"] = static_cast<double>(delivered_bytes_est) / run_s / 1e3;
  std::cout << std::setprecision(3) << "Table II: delay max " << delay_max << " s, avg "
            << out["table2"]["delay_avg_s"].get<double>() << " s; bandwidth per robot max "
            << bw_max / 1e6 << " MB/s, avg " << bw_sum / n / 1e6 << " MB/s; packet drop "
            << out["table2"]["packet_drop_percent"].get<double>() << " %\n";
  if (connected && connected->messages > 0) {
    const double avg = connected->sum_s / static_cast<double>(connected->messages);
    out["reliable_delay_once_reachable"] = {{"messages", connected->messages},
                                            {"published_while_unreachable", connected->waited},
                                            {"avg_s", avg}, {"max_s", connected->max_s}};
    std::cout << std::setprecision(3) << "reliable delay counted from when the path that delivered it came up: avg " << avg
              << " s, max " << connected->max_s << " s over " << connected->messages << " messages ("
              << connected->waited << " published while origin and destination could not reach each other)\n";
  }
  std::cout << "reliable: " << published << " sent, " << delivered << " delivered, " << duplicated
            << " duplicated, " << out_of_order << " out of order, " << missing << " missing -> "
            << (exact ? "exactly once, in order" : "NOT exactly once in order") << "\n";
  // ---- statistics vs. what the sockets sent
  nlohmann::json checks = nlohmann::json::array();
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const auto& s = results[i]["stats"];
    uint64_t per_link = s["host_unattributed_bytes_sent"];
    for (const auto& l : s["links"]) per_link += l["socket_bytes_sent"].get<uint64_t>();
    nlohmann::json c = {{"robot", i}, {"restarted", static_cast<bool>(restarted[i])},
                        {"links_sum_bytes", per_link}, {"enet_total_sent_bytes", s["host_bytes_sent"]}};
    if (capture && !restarted[i]) {
      const uint16_t port = s["host_port"];
      auto it = capture->find(port);
      const double cap = it == capture->end() ? 0.0 : static_cast<double>(it->second.bytes);
      c["captured_bytes"] = cap;
      const double err = cap > 0 ? std::abs(static_cast<double>(per_link) - cap) / cap : 1.0;
      c["links_vs_capture_error"] = err;
      worst = std::max(worst, err);
    }
    checks.push_back(c);
  }
  out["socket_checks"] = checks;
  if (capture) {
    out["stats_vs_capture_max_error"] = worst;
    std::cout << "statistics vs capture: worst robot differs by " << std::setprecision(4) << 100 * worst
              << " % (robots not restarted)\n";
  } else if (!capture_error.empty()) {
    out["capture_error"] = capture_error;
    std::cout << "capture unavailable: " << capture_error << "\n";
  }
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(1) << "\n";
    if (!f) return Fail("comms-bench", "cannot write " + json_path);
  }
  return 0;
}

}  // namespace chorus::app::comms_bench
