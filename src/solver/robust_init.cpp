#include "robust_init.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Cholesky>

#include "chorus/common/log.h"
#include "chorus/graph/chaining.h"
#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus::solver_internal {
namespace {

// Each robot's poses in its own frame: intra-robot known inliers chained from its first pose
// (kept at its value in the graph). Also the odometry path length up to each pose.
Status OwnFrames(const PoseGraph& graph, std::map<GlobalPoseId, Pose3>* local,
                 std::map<GlobalPoseId, double>* path_length) {
  PoseGraph own;
  own.planar = graph.planar;
  std::set<GlobalPoseId> referenced;
  for (const auto& [id, node] : graph.poses) referenced.insert(id);
  for (RobotId r : graph.Robots()) {
    const GlobalPoseId first = graph.PosesOf(r).front();
    own.poses[first] = graph.poses.at(first);
  }
  for (const Measurement& m : graph.measurements)
    if (m.known_inlier && !m.IsInterRobot()) own.measurements.push_back(m);
  // Poses not reached from their robot's first pose are rooted at identity by the chaining.
  CHORUS_RETURN_IF_ERROR(InitializeMissingPosesByChaining(&own, referenced));
  for (const auto& [id, node] : own.poses) (*local)[id] = node.T_world_body;
  for (RobotId r : graph.Robots()) {
    double s = 0.0;
    const Pose3* prev = nullptr;
    for (const GlobalPoseId& id : graph.PosesOf(r)) {
      const Pose3& T = local->at(id);
      if (prev) s += (T.t - prev->t).norm();
      (*path_length)[id] = s;
      prev = &T;
    }
  }
  return Status::Ok();
}

FrameDriftModel Drift(const RobustInitOptions& o) {
  return {o.translation_floor_m, o.translation_drift, o.rotation_floor_rad,
          o.rotation_drift_rad_per_m};
}

}  // namespace

std::string RobustInitReport::Describe() const {
  std::ostringstream os;
  for (size_t i = 0; i < robots.size(); ++i) {
    const Robot& r = robots[i];
    if (i) os << ", ";
    os << "robot " << r.robot.value();
    if (i == 0) os << " (reference)";
    else if (r.aligned) os << ": " << r.inliers << "/" << r.candidates;
    else os << ": not aligned (" << r.inliers << "/" << r.candidates << ")";
  }
  return os.str();
}

Status RobustInitialize(PoseGraph* graph, const RobustInitOptions& options,
                        RobustInitReport* report) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("RobustInitOptions: " + why);
  CHORUS_RETURN_IF_ERROR(graph->Validate());
  std::map<GlobalPoseId, Pose3> local;
  std::map<GlobalPoseId, double> path_length;
  CHORUS_RETURN_IF_ERROR(OwnFrames(*graph, &local, &path_length));
  const std::vector<RobotId> robots = graph->Robots();
  RobustInitReport rep;
  std::map<RobotId, Pose3> T_world_local;  // aligned robots
  // The reference robot keeps its own frame: the one with a fixed pose, else the smallest id.
  const RobotId reference = graph->fixed.empty() ? robots.front() : graph->fixed.begin()->robot;
  T_world_local[reference] = Pose3();
  rep.robots.push_back({reference, 0, 0, true});
  if (graph->fixed.size() > 1)
    Log().debug("robust init: {} fixed poses; robot {} is the reference", graph->fixed.size(),
                reference.value());

  PoseAveragingOptions avg;
  avg.kernel = RobustKernel::kTls;
  avg.noise_bound_probability = options.noise_bound_probability;
  std::set<RobotId> pending(robots.begin(), robots.end());
  pending.erase(reference);
  while (!pending.empty()) {
    RobotId best{};
    bool found = false;
    PoseAverage best_avg;
    size_t best_candidates = 0;
    for (RobotId r : pending) {
      std::vector<Pose3> candidates;
      std::vector<Matrix6d> information;
      for (const Measurement& m : graph->measurements) {
        if (!m.IsInterRobot()) continue;
        const bool mine_is_from = m.from.robot == r;
        if (!mine_is_from && m.to.robot != r) continue;
        const GlobalPoseId& mine = mine_is_from ? m.from : m.to;
        const GlobalPoseId& other = mine_is_from ? m.to : m.from;
        auto aligned = T_world_local.find(other.robot);
        if (aligned == T_world_local.end()) continue;
        const Pose3 T_world_other = aligned->second * local.at(other);
        const Pose3& T_local_mine = local.at(mine);
        const Pose3 T0 = FrameCandidate(m, mine_is_from, T_world_other, T_local_mine);
        Matrix6d info;
        // The drift of both robots' odometry up to the poses involved.
        if (!FrameCandidateInformation(m, mine_is_from, T_world_other, T_local_mine,
                                       path_length.at(mine) + path_length.at(other),
                                       Drift(options), T0, &info))
          continue;
        candidates.push_back(T0);
        information.push_back(info);
      }
      if (candidates.empty()) continue;
      CHORUS_ASSIGN_OR_RETURN(PoseAverage a, AveragePoses(candidates, information, avg));
      if (!found || a.inliers.size() > best_avg.inliers.size()) {
        found = true;
        best = r;
        best_avg = std::move(a);
        best_candidates = candidates.size();
      }
    }
    if (!found || static_cast<int>(best_avg.inliers.size()) < options.min_inliers) break;
    Pose3 T = best_avg.T;
    if (graph->planar) T = Pose3::FromXYYaw(T.t.x(), T.t.y(), T.Yaw());
    T_world_local[best] = T;
    rep.robots.push_back({best, best_candidates, best_avg.inliers.size(), true});
    rep.num_rejected_candidates += best_candidates - best_avg.inliers.size();
    pending.erase(best);
  }
  for (RobotId r : pending) {
    rep.robots.push_back({r, 0, 0, false});
    T_world_local[r] = Pose3();
  }
  for (auto& [id, node] : graph->poses) node.T_world_body = T_world_local.at(id.robot) * local.at(id);

  // Which loop closures agree with the estimate within the drift model.
  const double gate = ChiSquareQuantile(options.gate_probability, 6);
  rep.consistent.assign(graph->measurements.size(), true);
  for (size_t k = 0; k < graph->measurements.size(); ++k) {
    const Measurement& m = graph->measurements[k];
    if (m.known_inlier) continue;
    if (pending.count(m.from.robot) || pending.count(m.to.robot)) continue;
    const double s_from = path_length.at(m.from), s_to = path_length.at(m.to);
    double s, lever;
    if (m.IsInterRobot()) {
      s = s_from + s_to;
      lever = std::max(local.at(m.from).t.norm(), local.at(m.to).t.norm());
    } else {
      s = std::abs(s_from - s_to);
      lever = (local.at(m.from).t - local.at(m.to).t).norm();
    }
    const FrameDriftModel drift = Drift(options);
    const double sigma_r = drift.SigmaRotation(s);
    const double sigma_t = drift.SigmaTranslation(s, lever);
    const Eigen::LDLT<Matrix6d> info_ldlt(m.information);
    if (info_ldlt.info() != Eigen::Success) continue;
    Matrix6d cov = info_ldlt.solve(Matrix6d::Identity());
    cov.topLeftCorner<3, 3>() += sigma_t * sigma_t * Eigen::Matrix3d::Identity();
    cov.bottomRightCorner<3, 3>() += sigma_r * sigma_r * Eigen::Matrix3d::Identity();
    const Vector6d e =
        Between(m.T_from_to, graph->pose(m.from).Inverse() * graph->pose(m.to));
    const double r2 = e.dot(Eigen::LDLT<Matrix6d>(0.5 * (cov + cov.transpose())).solve(e));
    if (!(r2 <= gate)) {
      rep.consistent[k] = false;
      ++rep.num_inconsistent;
    }
  }
  Log().debug("robust init: {}; {} loop closures outside the drift gate", rep.Describe(),
              rep.num_inconsistent);
  if (report) *report = std::move(rep);
  return Status::Ok();
}

}  // namespace chorus::solver_internal
