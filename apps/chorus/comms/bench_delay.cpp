// Delays of `chorus comms-bench` counted from when a message could travel: for every reliable
// delivery in the robots' receive logs, the time from max(published, the start of the period
// during which origin and destination were in one connected component of the scenario's links,
// neither killed, that ends with the delivery) to its delivery. The plain delay includes the waits the scenario
// imposes (a 90 s Random disconnection holds messages for up to 90 s by design); this one
// shows what the transport adds once a path exists.
#include <algorithm>
#include <fstream>
#include <sstream>

#include "comms/bench_common.h"

namespace chorus::app::comms_bench {
namespace {

constexpr double kStepS = 0.1;

}  // namespace

Result<ConnectedDelay> ComputeConnectedDelay(const NetFlags& net, int robots,
                                             const std::vector<KillWindow>& kills,
                                             const std::string& workdir, double horizon_s) {
  comms::TransportOptions o;
  o.self = RobotId(0);
  for (int i = 0; i < robots; ++i)
    o.roster.robots.push_back({RobotId(static_cast<uint32_t>(i)), "127.0.0.1", 0, false});
  std::string why;
  if (!ApplyNetFlags(net, 0, std::max(net.workload.duration_s, 1.0), &o, &why))
    return InvalidArgument("connected delay: " + why);
  comms::ConnectivityScenario scenario(o.scenario);
  if (!net.positions.empty()) {
    CHORUS_ASSIGN_OR_RETURN(auto pos, LoadPositions(net.positions));
    for (const auto& p : pos)
      scenario.SetPosition(RobotId(p.robot), comms::SecondsToNs(p.t_s), {p.x, p.y, p.z});
  }
  const size_t steps = static_cast<size_t>(std::max(horizon_s, 1.0) / kStepS) + 2;
  const size_t n = static_cast<size_t>(robots);
  // reach[t][a * n + b]: a and b in one component at step t.
  std::vector<std::vector<uint8_t>> reach(steps, std::vector<uint8_t>(n * n, 0));
  for (size_t k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * kStepS;
    std::vector<bool> dead(n, false);
    for (const KillWindow& w : kills)
      if (w.robot < n && t >= w.at_s && t < w.at_s + w.down_s) dead[w.robot] = true;
    std::vector<int> comp(n);
    for (size_t i = 0; i < n; ++i) comp[i] = static_cast<int>(i);
    auto find = [&](int x) {
      while (comp[x] != x) x = comp[x] = comp[comp[x]];
      return x;
    };
    for (size_t a = 0; a < n; ++a)
      for (size_t b = a + 1; b < n; ++b)
        if (!dead[a] && !dead[b] &&
            scenario.LinkUp(RobotId(static_cast<uint32_t>(a)), RobotId(static_cast<uint32_t>(b)),
                            comms::SecondsToNs(t)))
          comp[find(static_cast<int>(a))] = find(static_cast<int>(b));
    for (size_t a = 0; a < n; ++a)
      for (size_t b = 0; b < n; ++b)
        reach[k][a * n + b] = a != b && !dead[a] && !dead[b] &&
                              find(static_cast<int>(a)) == find(static_cast<int>(b));
  }
  // last_down[t][pair]: last step <= t at which the pair was not reachable (-1 if none).
  std::vector<std::vector<int32_t>> last_down(steps, std::vector<int32_t>(n * n, -1));
  for (size_t k = 0; k < steps; ++k)
    for (size_t p = 0; p < n * n; ++p)
      last_down[k][p] = !reach[k][p] ? static_cast<int32_t>(k) : (k > 0 ? last_down[k - 1][p] : -1);

  ConnectedDelay out;
  for (int d = 0; d < robots; ++d) {
    const std::string path = workdir + "/robot" + std::to_string(d) + ".recv";
    std::ifstream in(path);
    if (!in) return IoError("connected delay: cannot open " + path);
    std::string line;
    int ln = 0;
    while (std::getline(in, line)) {
      ++ln;
      std::istringstream ls(line);
      uint32_t origin, tag, hops;
      uint64_t idx;
      double rx_s, tx_s;
      if (!(ls >> origin >> tag >> idx >> rx_s >> tx_s >> hops) || origin >= n)
        return ParseError("connected delay: " + path + ":" + std::to_string(ln) +
                          ": expected 'origin tag index received_s sent_s hops'");
      const size_t pair = origin * n + static_cast<size_t>(d);
      const size_t kt = std::min(steps - 1, static_cast<size_t>(std::max(0.0, tx_s) / kStepS));
      const size_t kr = std::min(steps - 1, static_cast<size_t>(std::max(0.0, rx_s) / kStepS));
      if (!reach[kt][pair]) ++out.waited;
      // The connected period in which the message was delivered began after last_down.
      const double from = std::max(tx_s, static_cast<double>(last_down[kr][pair] + 1) * kStepS);
      const double delay = std::max(0.0, rx_s - from);
      ++out.messages;
      out.sum_s += delay;
      out.max_s = std::max(out.max_s, delay);
    }
  }
  return out;
}

}  // namespace chorus::app::comms_bench
