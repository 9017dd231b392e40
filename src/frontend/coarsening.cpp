#include "chorus/frontend/coarsening.h"

#include <Eigen/LU>
#include <cmath>
#include <iterator>
#include <sstream>

namespace chorus::frontend {

bool CoarseningOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(distance_m >= 0) || !std::isfinite(distance_m)) {
    return fail("coarsening.distance_m must be finite and >= 0");
  }
  if (!(max_rotation_rad >= 0)) return fail("coarsening.max_rotation_rad must be >= 0");
  if (information != CoarseInformation::kChain && information != CoarseInformation::kCrossingStep) {
    return fail("coarsening.information must be chain or crossing_step");
  }
  return true;
}

bool CoarseAnchor::operator==(const CoarseAnchor& o) const {
  return node == o.node && T_node_keyframe.t == o.T_node_keyframe.t &&
         T_node_keyframe.q.coeffs() == o.T_node_keyframe.q.coeffs();
}

Coarsener::Coarsener(RobotId robot, const CoarseningOptions& options)
    : robot_(robot), options_(options) {}

Result<CoarseAnchor> Coarsener::Add(PoseId pose, const Pose3& T_odom_body) {
  const std::string where = "coarsening: keyframe " + GlobalPoseId(robot_, pose).ToString();
  if (!T_odom_body.AllFinite()) return InvalidArgument(where + ": pose is not finite");
  if (!anchors_.empty() && pose.value() <= anchors_.rbegin()->first) {
    return InvalidArgument(where + ": pose ids must increase (last was " +
                           std::to_string(anchors_.rbegin()->first) + ")");
  }
  bool start_new = num_nodes_ == 0;
  if (!start_new) {
    const Pose3& T_odom_node = node_poses_.back();
    const bool near = TranslationDistance(T_odom_node, T_odom_body) <= options_.distance_m;
    const bool turned = RotationDistance(T_odom_node, T_odom_body) > options_.max_rotation_rad;
    const bool full = options_.max_keyframes_per_node > 0 &&
                      node_sizes_.back() >= static_cast<int64_t>(options_.max_keyframes_per_node);
    start_new = !near || turned || full;
  }
  if (start_new) {
    node_poses_.push_back(T_odom_body);
    node_sizes_.push_back(0);
    node_first_.push_back(pose);
    ++num_nodes_;
  }
  CoarseAnchor anchor;
  anchor.node = GlobalPoseId(robot_, PoseId(num_nodes_ - 1));
  anchor.T_node_keyframe =
      start_new ? Pose3::Identity() : node_poses_.back().Inverse() * T_odom_body;
  ++node_sizes_.back();
  anchors_.emplace(pose.value(), anchor);
  return anchor;
}

const CoarseAnchor* Coarsener::Find(PoseId pose) const {
  auto it = anchors_.find(pose.value());
  return it == anchors_.end() ? nullptr : &it->second;
}

Matrix6d ComposeInformation(const Pose3& Y, const Matrix6d& information_Z) {
  // Z_hat = Z * P with P = (Exp(w), dt) small: T^-1 T_hat = Y P Y^-1, whose [t; rot] is
  // [R_Y dt + [t_Y]x R_Y w; R_Y w] to first order.
  const Eigen::Matrix3d R_Y = Y.R();
  Matrix6d J = Matrix6d::Zero();
  J.block<3, 3>(0, 0) = R_Y;
  J.block<3, 3>(0, 3) = Hat(Y.t) * R_Y;
  J.block<3, 3>(3, 3) = R_Y;
  const Matrix6d J_inv = J.inverse();
  Matrix6d info = J_inv.transpose() * information_Z * J_inv;
  return 0.5 * (info + info.transpose());
}

Measurement MapMeasurement(const Measurement& m, const CoarseAnchor& from, const CoarseAnchor& to) {
  Measurement out = m;
  out.from = from.node;
  out.to = to.node;
  const Pose3& X = from.T_node_keyframe;
  const Pose3& Y = to.T_node_keyframe;
  out.T_from_to = X * m.T_from_to * Y.Inverse();
  out.information = ComposeInformation(Y, m.information);
  return out;
}

std::string CoarseningSummary::BriefReport() const {
  std::ostringstream s;
  s.precision(3);
  s << keyframes << " keyframes -> " << nodes << " nodes (" << 100.0 * reduction() << "% fewer); "
    << measurements_in << " measurements: " << measurements_mapped << " mapped, "
    << measurements_internal << " internal, " << measurements_pending << " pending";
  return s.str();
}

Result<CoarseGraph> CoarsenGraph(const PoseGraph& keyframes, const CoarseningOptions& options,
                                 const std::map<GlobalPoseId, CoarseAnchor>& external) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument(why);
  CoarseGraph out;
  out.graph.planar = keyframes.planar;
  out.graph.key_format = keyframes.key_format;
  for (const auto& [id, anchor] : external) {
    if (keyframes.HasPose(id)) {
      return InvalidArgument("coarsening: external anchor given for " + id.ToString() +
                             ", a pose of the graph");
    }
  }
  // poses is ordered by (robot, pose): one Coarsener per robot in turn.
  std::map<RobotId, Coarsener> coarseners;
  for (const auto& [id, node] : keyframes.poses) {
    auto it = coarseners.try_emplace(id.robot, id.robot, options).first;
    const size_t nodes_before = it->second.num_nodes();
    CHORUS_ASSIGN_OR_RETURN(CoarseAnchor anchor, it->second.Add(id.pose, node.T_world_body));
    if (it->second.num_nodes() > nodes_before) {
      out.graph.poses[anchor.node] = node;  // the anchor keyframe's pose and time
    }
    if (keyframes.fixed.count(id)) out.graph.fixed.insert(anchor.node);
    out.anchors.emplace(id, anchor);
  }
  out.summary.keyframes = keyframes.poses.size();
  out.summary.nodes = out.graph.poses.size();
  out.summary.measurements_in = keyframes.measurements.size();

  // Odometry steps: known inliers from a pose to its robot's next pose (the first one of each
  // pair; its index marks where the node edge goes).
  std::map<GlobalPoseId, size_t> step_of;  // keyed by the step's `from`
  for (size_t k = 0; k < keyframes.measurements.size(); ++k) {
    const Measurement& m = keyframes.measurements[k];
    if (!m.known_inlier || m.IsInterRobot() || !keyframes.HasPose(m.from)) continue;
    auto next = std::next(keyframes.poses.find(m.from));
    if (next == keyframes.poses.end() || next->first != m.to) continue;
    step_of.try_emplace(m.from, k);
  }
  auto source_of = [&](RobotId robot) -> StepSource {
    return [&, robot](PoseId from, PoseId to, const Pose3&) -> Result<OdometryStep> {
      auto it = step_of.find(GlobalPoseId(robot, from));
      if (it == step_of.end()) {
        return InvalidArgument("coarsening: no odometry measurement between consecutive poses " +
                               GlobalPoseId(robot, from).ToString() + " and " +
                               GlobalPoseId(robot, to).ToString());
      }
      const Measurement& m = keyframes.measurements[it->second];
      return OdometryStep{m.T_from_to, m.information};
    };
  };
  const bool chain = options.information == CoarseInformation::kChain;
  auto find = [&](const GlobalPoseId& id) -> const CoarseAnchor* {
    if (auto it = out.anchors.find(id); it != out.anchors.end()) return &it->second;
    if (auto it = external.find(id); it != external.end()) return &it->second;
    return nullptr;
  };
  // Covariance of a keyframe's offset in its node (zero: exact, for external anchors).
  auto offset_covariance = [&](const GlobalPoseId& id) -> Result<Matrix6d> {
    if (!chain || !keyframes.HasPose(id)) return Matrix6d(Matrix6d::Zero());
    CHORUS_ASSIGN_OR_RETURN(ChainedPose c,
                            coarseners.at(id.robot).ChainInNode(id.pose, source_of(id.robot)));
    return c.covariance;
  };
  for (size_t k = 0; k < keyframes.measurements.size(); ++k) {
    const Measurement& m = keyframes.measurements[k];
    const CoarseAnchor* a = find(m.from);
    const CoarseAnchor* b = find(m.to);
    if (a == nullptr || b == nullptr) {
      out.pending.push_back(m);
      ++out.summary.measurements_pending;
      continue;
    }
    if (a->node == b->node) {
      ++out.summary.measurements_internal;
      continue;
    }
    auto step = step_of.find(m.from);
    if (step != step_of.end() && step->second == k) {
      // The odometry step crossing into node b: the node's odometry edge stays odometry.
      CHORUS_ASSIGN_OR_RETURN(
          Measurement c,
          coarseners.at(m.from.robot).NodeOdometry(b->node.pose.value(), source_of(m.from.robot)));
      out.graph.measurements.push_back(std::move(c));
      ++out.summary.measurements_mapped;
      continue;
    }
    CHORUS_ASSIGN_OR_RETURN(Matrix6d cov_a, offset_covariance(m.from));
    CHORUS_ASSIGN_OR_RETURN(Matrix6d cov_b, offset_covariance(m.to));
    CHORUS_ASSIGN_OR_RETURN(Measurement c, MapMeasurement(m, *a, cov_a, *b, cov_b));
    c.known_inlier = m.known_inlier;
    out.graph.measurements.push_back(std::move(c));
    ++out.summary.measurements_mapped;
  }
  return out;
}

Result<std::map<GlobalPoseId, Pose3>> RecoverKeyframePoses(
    const std::map<GlobalPoseId, CoarseAnchor>& anchors,
    const std::map<GlobalPoseId, PoseNode>& optimized) {
  std::map<GlobalPoseId, Pose3> out;
  for (const auto& [id, anchor] : anchors) {
    auto it = optimized.find(anchor.node);
    if (it == optimized.end()) {
      return NotFound("coarsening: keyframe " + id.ToString() + ": its node " +
                      anchor.node.ToString() + " is not in the optimized graph");
    }
    out.emplace(id, it->second.T_world_body * anchor.T_node_keyframe);
  }
  return out;
}

}  // namespace chorus::frontend
