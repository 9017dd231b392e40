#include "chorus/graph/pose_graph.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

#include "chorus/common/check.h"

namespace chorus {

const Pose3& PoseGraph::pose(const GlobalPoseId& id) const {
  auto it = poses.find(id);
  CHORUS_CHECK_MSG(it != poses.end(), "no pose " << id.ToString());
  return it->second.T_world_body;
}

Pose3& PoseGraph::pose(const GlobalPoseId& id) {
  auto it = poses.find(id);
  CHORUS_CHECK_MSG(it != poses.end(), "no pose " << id.ToString());
  return it->second.T_world_body;
}

std::vector<RobotId> PoseGraph::Robots() const {
  std::vector<RobotId> robots;
  for (const auto& [id, node] : poses)
    if (robots.empty() || robots.back() != id.robot) robots.push_back(id.robot);
  return robots;  // std::map order sorts by robot first
}

std::vector<GlobalPoseId> PoseGraph::PosesOf(RobotId robot) const {
  std::vector<GlobalPoseId> out;
  for (auto it = poses.lower_bound(GlobalPoseId(robot, PoseId(0)));
       it != poses.end() && it->first.robot == robot; ++it)
    out.push_back(it->first);
  return out;
}

size_t PoseGraph::NumLoopClosures() const {
  size_t n = 0;
  for (const auto& m : measurements) n += m.IsLoopClosure() ? 1 : 0;
  return n;
}

size_t PoseGraph::NumInterRobot() const {
  size_t n = 0;
  for (const auto& m : measurements) n += m.IsInterRobot() ? 1 : 0;
  return n;
}

bool IsValidInformation(const Matrix6d& info, std::string* why) {
  if (!info.allFinite()) {
    if (why) *why = "information matrix has NaN or infinite entries";
    return false;
  }
  const double scale = std::max(1.0, info.cwiseAbs().maxCoeff());
  if (!info.isApprox(info.transpose(), 1e-9) &&
      (info - info.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
    if (why) *why = "information matrix is not symmetric";
    return false;
  }
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(0.5 * (info + info.transpose()),
                                             Eigen::EigenvaluesOnly);
  if (es.eigenvalues().minCoeff() <= 0.0) {
    std::ostringstream os;
    os << "information matrix is not positive definite (smallest eigenvalue "
       << es.eigenvalues().minCoeff() << ")";
    if (why) *why = os.str();
    return false;
  }
  return true;
}

Status PoseGraph::Validate() const {
  for (const auto& [id, node] : poses) {
    if (!node.T_world_body.AllFinite())
      return InvalidArgument("pose " + id.ToString() + " has non-finite values");
  }
  for (size_t i = 0; i < measurements.size(); ++i) {
    const Measurement& m = measurements[i];
    const std::string where = "measurement " + std::to_string(i) + " (" + m.from.ToString() +
                              " -> " + m.to.ToString() + ")";
    if (!HasPose(m.from) || !HasPose(m.to)) return NotFound(where + " refers to a missing pose");
    if (m.from == m.to) return InvalidArgument(where + " connects a pose to itself");
    if (!m.T_from_to.AllFinite()) return InvalidArgument(where + " has non-finite values");
    if (std::abs(m.T_from_to.q.norm() - 1.0) > 1e-6)
      return InvalidArgument(where + " has a non-unit quaternion");
    std::string why;
    if (!IsValidInformation(m.information, &why)) return InvalidArgument(where + ": " + why);
    if (!(m.weight >= 0.0 && m.weight <= 1.0))
      return InvalidArgument(where + " has a weight outside [0, 1]");
  }
  for (const auto& id : fixed)
    if (!HasPose(id)) return NotFound("fixed pose " + id.ToString() + " does not exist");
  return Status::Ok();
}

std::string Describe(const PoseGraph& graph) {
  std::ostringstream os;
  os << graph.poses.size() << " poses, " << graph.measurements.size() << " edges ("
     << graph.NumLoopClosures() << " loop closures, " << graph.NumInterRobot() << " inter-robot), "
     << graph.Robots().size() << " robot(s)";
  return os.str();
}

}  // namespace chorus
