#pragma once
// Shared by `chorus comms-bench` (the parent) and `chorus comms-node` (one robot process): the
// workload, the command-line flags that both understand, and the per-robot result file.

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "chorus/comms/transport.h"

namespace chorus::app::comms_bench {

// What every robot publishes (mission time, i.e. on the transport clock).
struct Workload {
  double pose_hz = 10.0;            // reliable, priority 6, to every robot
  size_t pose_bytes = 200;
  double keyframe_hz = 0.2;         // reliable, priority 1, to one robot (round robin)
  size_t keyframe_min_bytes = 50000;
  size_t keyframe_max_bytes = 200000;
  double state_hz = 5.0;            // unreliable-latest, priority 4, to every reachable robot
  size_t state_bytes = 100;
  double duration_s = 30.0;         // publishing stops after this (then the drain phase)
  bool equal_priorities = false;    // keyframes get the pose priority (to show what priorities buy)
};

// Flags shared by parent and child: faults, scenario and workload.
struct NetFlags {
  double loss = 0.0;
  double delay_base_s = 0.002;
  double delay_jitter_s = 0.02;
  double delay_max_s = 0.0;
  double stall_rate_per_min = 1.0;
  double duplicate = 0.0;
  double reorder = 0.0;
  double bandwidth_bytes_per_s = 0.0;
  uint64_t seed = 1;
  std::string scenario = "full";
  int random_count = 1;
  double random_duration_s = 90.0;
  double range_m = 75.0;
  std::string positions;  // CSV t_s,robot,x,y,z (Distance/Base)
  double time_scale = 1.0;
  Workload workload;
};

void AddNetFlags(CLI::App& app, NetFlags* f);
// Flags to pass the same settings on to a child.
std::vector<std::string> NetFlagsToArgs(const NetFlags& f);
// Fills faults and scenario of `o` (scenario start at start_ns); false with a reason.
bool ApplyNetFlags(const NetFlags& f, int64_t start_ns, double mission_s, comms::TransportOptions* o,
                   std::string* why);

// Positions script: rows "t_s,robot,x,y,z" (header line optional).
struct PositionSample {
  double t_s;
  uint32_t robot;
  double x, y, z;
};
Result<std::vector<PositionSample>> LoadPositions(const std::string& path);

// Payload: 24-byte header (origin, destination, index, topic tag) + deterministic filler, so the
// receiver can verify content and order.
std::vector<uint8_t> MakePayload(uint32_t origin, uint32_t dest, uint64_t index, uint32_t tag,
                                 size_t size);
bool VerifyPayload(const std::vector<uint8_t>& p, uint32_t* origin, uint32_t* dest,
                   uint64_t* index, uint32_t* tag);

// Summary of one robot process as written by comms-node (--result).
nlohmann::json StatsToJson(const comms::StatsSnapshot& s);

// A robot killed at at_s (mission time) and restarted down_s later.
struct KillWindow {
  uint32_t robot = 0;
  double at_s = 0, down_s = 0;
};

// Reliable deliveries' delay counted from max(publish, start of the connected period of origin
// and destination in which it was delivered) (scenario links, relays, killed robots; 0.1 s
// resolution), from the robots' receive logs in `workdir` (bench_delay.cpp).
struct ConnectedDelay {
  uint64_t messages = 0;
  uint64_t waited = 0;  // published while origin and destination could not reach each other
  double sum_s = 0, max_s = 0;
};
Result<ConnectedDelay> ComputeConnectedDelay(const NetFlags& net, int robots,
                                             const std::vector<KillWindow>& kills,
                                             const std::string& workdir, double horizon_s);

// Aggregates the robots' results: checks every reliable stream (delivered exactly once and in
// order), prints the per-link table (Table II) and writes the JSON summary. Returns the exit code.
struct CaptureCount {
  uint64_t bytes = 0, datagrams = 0;
};
int PrintBenchReport(const std::vector<nlohmann::json>& results, const NetFlags& net,
                     const std::vector<bool>& restarted, bool drained, double drain_s,
                     const std::map<uint16_t, CaptureCount>* capture, const std::string& capture_error,
                     const ConnectedDelay* connected, const std::string& json_path,
                     const std::string& workdir);

}  // namespace chorus::app::comms_bench
