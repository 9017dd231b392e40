#include "chorus/distributed/team.h"

#include <algorithm>
#include <set>

#include "local_problem.h"

namespace chorus::distributed {

std::map<RobotId, PoseGraph> PerRobotGraphs(const PoseGraph& team) {
  std::map<RobotId, PoseGraph> out;
  for (RobotId r : team.Robots()) {
    PoseGraph& g = out[r];
    g.planar = team.planar;
    g.key_format = team.key_format;
    for (const GlobalPoseId& id : team.PosesOf(r)) g.poses[id] = team.poses.at(id);
  }
  for (const Measurement& m : team.measurements) {
    out[m.from.robot].measurements.push_back(m);
    if (m.IsInterRobot()) out[m.to.robot].measurements.push_back(m);
  }
  return out;
}

Status ToOdometryFrame(PoseGraph* g, RobotId robot) {
  const std::vector<GlobalPoseId> ids = g->PosesOf(robot);
  if (ids.empty()) return Status::Ok();
  std::map<GlobalPoseId, const Measurement*> odometry;  // by `from`
  for (const Measurement& m : g->measurements)
    if (m.IsOdometry() && m.from.robot == robot) odometry[m.from] = &m;
  Pose3 T = Pose3::Identity();
  g->pose(ids.front()) = T;
  for (size_t k = 1; k < ids.size(); ++k) {
    auto it = odometry.find(ids[k - 1]);
    if (it == odometry.end() || it->second->to != ids[k])
      return FailedPrecondition("robot " + std::to_string(robot.value()) +
                                ": no odometry from " + ids[k - 1].ToString() + " to " +
                                ids[k].ToString());
    T = T * it->second->T_from_to;
    g->pose(ids[k]) = T;
  }
  return Status::Ok();
}

PoseGraph TeamEstimate(const PoseGraph& team, const std::vector<const Agent*>& agents) {
  PoseGraph out = team;
  std::map<EdgeKey, size_t> index;
  const std::vector<EdgeKey> keys = EdgeKeys(team);
  for (size_t k = 0; k < keys.size(); ++k) index[keys[k]] = k;
  for (const Agent* a : agents) {
    const PoseGraph& g = a->graph();
    for (const auto& [id, node] : g.poses)
      if (out.HasPose(id)) out.poses[id].T_world_body = node.T_world_body;
    const std::vector<EdgeKey> local_keys = EdgeKeys(g);
    for (size_t k = 0; k < g.measurements.size(); ++k) {
      const Measurement& m = g.measurements[k];
      if (std::min(m.from.robot, m.to.robot) != a->id()) continue;  // the owner's weight
      auto it = index.find(local_keys[k]);
      if (it != index.end()) out.measurements[it->second].weight = m.weight;
    }
  }
  return out;
}

const char* ToString(TeamInit init) {
  return init == TeamInit::kGlobal ? "global" : "frame";
}

bool FromString(const std::string& name, TeamInit* init) {
  if (name == "global") *init = TeamInit::kGlobal;
  else if (name == "frame") *init = TeamInit::kOdometryFrames;
  else return false;
  return true;
}

bool TeamRunOptions::IsValid(std::string* why) const {
  if (!backend.IsValid(why)) return false;
  if (!(driver.tick_s > 0.0) || !(driver.latency_s >= 0.0)) {
    if (why) *why = "driver.tick_s must be > 0 and driver.latency_s >= 0";
    return false;
  }
  if (!(max_time_s > 0.0) || !(settle_s >= 0.0)) {
    if (why) *why = "max_time_s must be > 0 and settle_s >= 0";
    return false;
  }
  for (const Outage& o : outages)
    if (!(o.from_s >= 0.0 && o.to_s > o.from_s)) {
      if (why) *why = "outage of robot " + std::to_string(o.robot.value()) + ": need 0 <= from < to";
      return false;
    }
  return true;
}

Result<TeamRunResult> RunTeam(const PoseGraph& team, const TeamRunOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("TeamRunOptions: " + why);
  CHORUS_RETURN_IF_ERROR(team.Validate());
  std::vector<Agent> agents;
  for (auto& [robot, g] : PerRobotGraphs(team)) {
    PoseGraph local = g;
    const bool global = options.init == TeamInit::kGlobal;
    if (!global) CHORUS_RETURN_IF_ERROR(ToOdometryFrame(&local, robot));
    Agent a(robot, options.backend);
    CHORUS_RETURN_IF_ERROR(a.SetGraph(local, global));
    agents.push_back(std::move(a));
  }
  std::vector<Agent*> ptrs;
  std::vector<const Agent*> cptrs;
  for (Agent& a : agents) {
    ptrs.push_back(&a);
    cptrs.push_back(&a);
  }
  InMemoryDriver driver(ptrs, options.driver);
  TeamRunResult out;
  std::map<RobotId, size_t> reported;
  auto collect = [&]() {
    std::vector<RoundSummary> fresh;
    for (const Agent& a : agents) {
      const auto& led = a.led_rounds();
      for (size_t k = reported[a.id()]; k < led.size(); ++k) fresh.push_back(led[k]);
      reported[a.id()] = led.size();
    }
    std::sort(fresh.begin(), fresh.end(),
              [](const RoundSummary& x, const RoundSummary& y) { return x.end_s < y.end_s; });
    for (const RoundSummary& r : fresh) {
      if (options.on_round) options.on_round(r);
      out.rounds.push_back(r);
    }
  };
  const double start = driver.now();
  double quiet_since = start;
  size_t rounds_seen = 0;
  driver.Run(options.max_time_s, [&](double t) {
    collect();
    std::set<RobotId> hung;
    bool outage_ahead = false;
    for (const Outage& o : options.outages) {
      const double rel = t - start;
      if (rel >= o.from_s && rel < o.to_s) hung.insert(o.robot);
      outage_ahead = outage_ahead || rel < o.to_s;
    }
    for (const Agent& a : agents) driver.SetResponsive(a.id(), !hung.count(a.id()));
    bool busy = outage_ahead;  // the run lasts until every outage is over
    for (const Agent& a : agents)
      busy = busy || (!hung.count(a.id()) && (a.in_round() || a.awaits_restart_round(t)));
    if (busy || out.rounds.size() != rounds_seen || t == start) {
      quiet_since = t;
      rounds_seen = out.rounds.size();
      return false;
    }
    // Quiet also while a leader may still be waiting for robots to join the global frame.
    return t - quiet_since >= std::max(options.settle_s, options.backend.frame_init_wait_s +
                                                             options.backend.status_period_s);
  });
  collect();
  out.estimate = TeamEstimate(team, cptrs);
  out.traffic = driver.traffic();
  out.simulated_s = driver.now() - start;
  for (const Agent& a : agents) {
    out.compute_s[a.id()] = a.compute_s();
    out.total_compute_s += a.compute_s();
    if (!a.in_global_frame()) out.not_in_global_frame.push_back(a.id());
  }
  return out;
}

}  // namespace chorus::distributed
