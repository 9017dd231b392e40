#include "chorus/distributed/team.h"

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

}  // namespace chorus::distributed
