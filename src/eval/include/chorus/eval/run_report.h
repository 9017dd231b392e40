#pragma once
// The report of one multi-process run (`chorus run`): the Kimera-Multi field paper's Table I
// (front-end and back-end figures of the distributed system and the centralized baseline) and
// Table II (per-link delay, bandwidth and packet drop), the series behind its plots (ATE over
// time, loop closures over time, bandwidth per link over time), and the mean +- std tables of a
// sweep over runs (`chorus sweep`, the paper's Fig. 7 study).
//
// Inputs are what every `chorus robot` process leaves in its output folder:
//  - log.jsonl: one JSON object a line; "event" is "start" (a process launch), "loop_closure_*"
//    ({"t_s", "id" (number, or "verifier:seq" text for keyframe missions), "peer" (optional)}),
//    "round_ended" or "round" ({"t_s", "iterations", and "duration_s", else the "brief"'s
//    trailing ", X s"}),
//    "link" ({"t_s", "links": [{"peer", "up", "socket_bytes_sent", "rtt_ms", and optionally
//    "delay_max_s", "delay_avg_s", "injected_lost", "injected_admitted"}]}), "end";
//  - trajectory_snapshots.jsonl: {"mission_t_s": T, "in_global_frame": bool,
//    "tum": [[t_s, tx, ty, tz, qx, qy, qz, qw], ...]} lines.
// A malformed line is an error naming file:line, never skipped.

#include <iosfwd>
#include <limits>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/eval/ate.h"
#include "chorus/graph/trajectory.h"

namespace chorus::eval {

inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

// One optimization: a distributed round a robot led, or one centralized solve.
struct OptimizationRecord {
  double t_s = 0.0;     // mission time it ended
  int iterations = 0;   // distributed: RBCD iterations of the round; centralized: LM iterations
  double time_s = 0.0;  // its duration (wall seconds)
};

struct OptimizationStats {
  size_t count = 0;
  int iterations_max = 0;
  double iterations_median = 0.0;
  double time_max_s = 0.0;
  double time_avg_s = 0.0;
};
OptimizationStats SummarizeOptimizations(const std::vector<OptimizationRecord>& records);

// One sample of the directed link self -> peer, as robot `self` logged it (cumulative counters
// of its current process; they restart from 0 after a restart).
struct LinkSample {
  double t_s = 0.0;  // mission time
  RobotId self, peer;
  bool up = false;
  uint64_t bytes_sent = 0;  // socket bytes self -> peer
  double rtt_ms = kNotMeasured;
  // Delivery delay of what self received from peer (kNotMeasured when the log lacks it).
  double delay_max_s = kNotMeasured, delay_avg_s = kNotMeasured;
  // Datagrams peer -> self that fault injection dropped / let through (cumulative).
  double injected_lost = kNotMeasured, injected_admitted = kNotMeasured;
};

struct LoopClosureEvent {
  double t_s = 0.0;
  std::string id;    // team-unique id as text ("12345" or "2:17")
  RobotId peer;      // the other robot (the robot itself when the log names none)
  std::string kind;  // "loop_closure", "loop_closure_detected", "loop_closure_received", ...
};

struct RobotLog {
  RobotId robot;
  size_t launches = 0;  // "start" events: 1 + restarts
  std::vector<LoopClosureEvent> loop_closures;
  std::vector<OptimizationRecord> rounds;  // rounds this robot led
  std::vector<LinkSample> links;
};
Result<RobotLog> ParseRobotLog(std::istream& in, RobotId robot, const std::string& source);
Result<RobotLog> ReadRobotLog(const std::string& path, RobotId robot);

struct TrajectorySnapshot {
  double mission_t_s = 0.0;
  bool in_global_frame = false;
  Trajectory trajectory;
};
Result<std::vector<TrajectorySnapshot>> ParseSnapshots(std::istream& in, const std::string& source);
// A missing file is an empty list (robots that write no snapshots); a broken one an error.
Result<std::vector<TrajectorySnapshot>> ReadSnapshots(const std::string& path);
// The base station's trajectory_snapshots.jsonl (`chorus base`): {"mission_t_s": T, "robots":
// {"K": {"in_global_frame": bool, "tum": [...]}, ...}} lines, as one snapshot list per robot
// (a robot absent from a line has no snapshot at that time). Missing file: empty map.
Result<std::map<RobotId, std::vector<TrajectorySnapshot>>> ParseTeamSnapshots(
    std::istream& in, const std::string& source);
Result<std::map<RobotId, std::vector<TrajectorySnapshot>>> ReadTeamSnapshots(
    const std::string& path);

// ATE of the team at one moment, over the robots estimated in the global frame then.
struct AteTimePoint {
  double t_s = 0.0;
  double ate_m = 0.0;
  size_t robots_estimated = 0;  // robots in the ATE (the paper's Fig. 6: dashed while < total)
  size_t robots_total = 0;
  size_t pairs = 0;
};

// At every time in `times_s`: each robot's latest snapshot at or before it, if in the global
// frame, enters one SE(3)-aligned team ATE against `ground_truth` (association by time). Times
// at which no robot is estimated yet, or too few poses pair up, give no point.
std::vector<AteTimePoint> SnapshotAteOverTime(
    const std::map<RobotId, std::vector<TrajectorySnapshot>>& snapshots,
    const TeamTrajectory& ground_truth, const std::vector<double>& times_s, size_t robots_total,
    const AteOptions& options = {});

// Table II of one directed link, and its bandwidth over time.
struct LinkRow {
  RobotId from, to;
  size_t samples = 0;
  double delay_max_s = kNotMeasured, delay_avg_s = kNotMeasured;
  std::string delay_source;  // "delivery" (measured per message) or "rtt/2" (ENet pings)
  double bandwidth_max_bytes_per_s = 0.0, bandwidth_avg_bytes_per_s = 0.0;
  double packet_drop_pct = kNotMeasured;
};
struct LinkSeries {
  RobotId from, to;
  std::vector<double> t_s, bytes_per_s;  // rate over each interval between samples
};
// Rows sorted by (from, to). A sample with a time before the previous one of the same link
// starts a new process epoch (its counters restart); rates are never negative. Sample times are
// mission seconds; rates are per wall second, `mission_s_per_wall_s` (the replay speed) apart.
void ComputeLinkTable(const std::vector<LinkSample>& samples, std::vector<LinkRow>* rows,
                      std::vector<LinkSeries>* series, double mission_s_per_wall_s = 1.0);
// Per-link figures of one robot's summary.json ("links": [{"peer", "delay_avg_s", "delay_max_s",
// "bandwidth_sent_avg_bytes_per_s", "bandwidth_sent_max_bytes_per_s", "packet_drop"}], any of
// the figures may be absent). Delay and drop are measured on the incoming direction peer -> self.
struct SummaryLink {
  RobotId self, peer;
  double delay_avg_s = kNotMeasured, delay_max_s = kNotMeasured;
  double sent_avg_bytes_per_s = kNotMeasured, sent_max_bytes_per_s = kNotMeasured;
  double packet_drop = kNotMeasured;  // ratio in [0, 1]
};
Result<std::vector<SummaryLink>> ParseSummaryLinks(const nlohmann::json& summary, RobotId self,
                                                   const std::string& source);
// Puts the summaries' figures into the rows of the directed links from -> to: delay
// ("delivery") and drop from the receiver's figures; bandwidth from the sender's only for links
// the logs did not sample (the logs' rates are the ones plotted over time, so the table keeps
// their definition). Adds rows for links the logs did not sample.
void ApplySummaryLinks(const std::vector<SummaryLink>& links, std::vector<LinkRow>* rows);
// Mean of each figure over the links that measured it (the paper averages over robot pairs).
LinkRow AverageLinks(const std::vector<LinkRow>& rows);

// One system's row of Table I.
struct SystemRow {
  std::string system;  // "dist" or "cent"
  // What produced it: "robots" (Dist), "base_station" (Cent: the `chorus base` process) or
  // "union_graph" (Cent: the centralized solver on the union of the robots' final graphs);
  // "" in reports written before the field existed. Table I names the Cent row after it.
  std::string source;
  std::string label;   // what produced it, in words
  size_t bow_matches = 0;
  size_t loops = 0;
  double inlier_fraction = 0.0;  // of the loops, 10 cm / 10 deg rule
  size_t poses = 0;
  OptimizationStats optimization;
  double ate_m = kNotMeasured;
  size_t backlog_at_end = 0;
  size_t robots = 0, robots_in_global_frame = 0;
};

struct RunReport {
  std::string title;                  // "tunnels, 8 robots, full, seed 1"
  std::map<std::string, std::string> settings;  // preset, scenario, speed, ... as text
  double mission_end_s = 0.0;         // all robots finished their paths
  double stopped_at_s = 0.0;          // mission time the run ended
  std::string stop_reason;            // "team_done", "settling_time", ...
  SystemRow dist, cent;
  std::vector<LinkRow> links;
  LinkRow link_average;
  std::vector<LinkSeries> bandwidth;
  std::vector<AteTimePoint> dist_ate, cent_ate;
  std::vector<double> loops_t_s;       // times of the distinct loop closures, sorted
  std::vector<std::string> notes;      // caveats, in the order they were found
};

// Distinct loop closures (by id) over all robots' logs, sorted by first time seen.
std::vector<double> LoopClosureTimes(const std::vector<RobotLog>& logs);

// summary.json of a run, and back (what `chorus report DIR` renders again).
nlohmann::json ToJson(const RunReport& report);
nlohmann::json ToJson(const SystemRow& row);
Result<RunReport> RunReportFromJson(const nlohmann::json& j, const std::string& source);

// Markdown tables: Table I (one row per system given) and Table II (one row per link plus the
// average). Unmeasured figures show as "n/a".
std::string FormatTableIMarkdown(const std::vector<const SystemRow*>& rows);
std::string FormatTableIIMarkdown(const std::vector<LinkRow>& links, const LinkRow& average);
// report.md / report.html: title, settings, both tables, the plots (file names relative to the
// report), and the notes (e.g. why there are no plots).
std::string RunReportMarkdown(const RunReport& report, const std::vector<std::string>& plots);
std::string RunReportHtml(const RunReport& report, const std::vector<std::string>& plots);

// ---- Sweeps (mean +- std over repeated runs) ----
struct MeanStd {
  size_t n = 0;
  double mean = kNotMeasured;
  double std_dev = kNotMeasured;  // sample standard deviation (n - 1); 0 for one value
};
// Non-finite values are left out (and so not counted in n).
MeanStd ComputeMeanStd(const std::vector<double>& values);

struct SweepRun {
  std::string group;    // e.g. "tunnels / full / eps_rel=0.2"
  nlohmann::json* summary = nullptr;  // the run's summary JSON (not owned)
};
struct SweepTable {
  std::vector<std::string> metrics;  // JSON paths, e.g. "dist.ate_m"
  std::vector<std::string> groups;   // in order of first appearance
  std::vector<std::vector<MeanStd>> cells;  // [group][metric]
};
// Each metric is a '.'-separated path into the summary ("dist.ate_m"); a path missing from a run,
// or not a number, is an error naming the run's group and the path.
Result<SweepTable> AggregateSweep(const std::vector<SweepRun>& runs,
                                  const std::vector<std::string>& metrics);
std::string FormatSweepMarkdown(const SweepTable& table, int decimals = 3);
nlohmann::json ToJson(const SweepTable& table);

}  // namespace chorus::eval
