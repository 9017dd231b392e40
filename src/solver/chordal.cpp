#include "chorus/solver/chordal.h"

#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "chorus/common/timer.h"
#include "gauge.h"

namespace chorus {
namespace {

using Triplets = std::vector<Eigen::Triplet<double>>;

void AddBlock(Triplets* t, int row, int col, const Eigen::Matrix3d& B) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (B(r, c) != 0.0) t->emplace_back(row + r, col + c, B(r, c));
}

// A measurement taking part, with its endpoints' unknown indices (-1: anchor).
struct Edge {
  const Measurement* m;
  double weight;
  int i, j;  // unknown index of from / to, or -1 when anchored
};

Status SolveSpd(const Eigen::SparseMatrix<double>& H, const Eigen::MatrixXd& B, const char* what,
                Eigen::MatrixXd* X) {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  if (ldlt.info() != Eigen::Success)
    return InternalError(std::string("chordal initialization: factorizing the ") + what +
                         " system failed");
  *X = ldlt.solve(B);
  if (ldlt.info() != Eigen::Success || !X->allFinite())
    return InternalError(std::string("chordal initialization: the ") + what +
                         " system is singular");
  return Status::Ok();
}

}  // namespace

bool ChordalOptions::IsValid(std::string* why) const {
  if (!(min_weight >= -1.0 && min_weight < 1.0)) {
    if (why) *why = "min_weight must be in [-1, 1)";
    return false;
  }
  return true;
}

Status ChordalInitialize(PoseGraph* graph, const ChordalOptions& options,
                         ChordalSummary* summary) {
  Timer timer;
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("ChordalOptions: " + why);
  CHORUS_RETURN_IF_ERROR(graph->Validate());

  // Participating measurements; the gauge is computed over them.
  PoseGraph active;
  active.poses = graph->poses;
  active.fixed = graph->fixed;
  for (const Measurement& m : graph->measurements)
    if (m.known_inlier || m.weight > options.min_weight) active.measurements.push_back(m);
  const std::vector<GlobalPoseId> anchor_list =
      solver_internal::GaugeAnchors(active, options.min_weight);
  const std::unordered_set<GlobalPoseId> anchors(anchor_list.begin(), anchor_list.end());

  std::unordered_map<GlobalPoseId, int> unknown;
  std::vector<GlobalPoseId> free_ids;
  for (const auto& [id, node] : graph->poses) {
    if (anchors.count(id)) continue;
    unknown[id] = static_cast<int>(free_ids.size());
    free_ids.push_back(id);
  }
  const int n = static_cast<int>(free_ids.size());
  if (summary) {
    summary->num_free_poses = free_ids.size();
    summary->num_anchors = anchors.size();
    summary->num_measurements = active.measurements.size();
  }
  if (n == 0) {
    if (summary) summary->time_s = timer.ElapsedSeconds();
    return Status::Ok();
  }
  std::vector<Edge> edges;
  edges.reserve(active.measurements.size());
  auto index_of = [&](const GlobalPoseId& id) {
    auto it = unknown.find(id);
    return it == unknown.end() ? -1 : it->second;
  };
  for (const Measurement& m : active.measurements)
    edges.push_back({&m, options.use_weights ? m.weight : 1.0, index_of(m.from), index_of(m.to)});

  // --- Rotations. Unknowns x_i = R_i^T (3x3, one column per right-hand side); the measurement
  // gives x_j = R_ij^T x_i, weighted by kappa.
  Triplets trip;
  trip.reserve(edges.size() * 24 + 3 * n);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3 * n, 3);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (const Edge& e : edges) {
    const double kappa = e.weight * e.m->information.bottomRightCorner<3, 3>().trace() / 3.0;
    if (kappa <= 0.0) continue;
    const Eigen::Matrix3d R = e.m->T_from_to.R();
    if (e.i >= 0) AddBlock(&trip, 3 * e.i, 3 * e.i, kappa * I);
    if (e.j >= 0) AddBlock(&trip, 3 * e.j, 3 * e.j, kappa * I);
    if (e.i >= 0 && e.j >= 0) {
      AddBlock(&trip, 3 * e.i, 3 * e.j, -kappa * R);
      AddBlock(&trip, 3 * e.j, 3 * e.i, -kappa * R.transpose());
    } else if (e.i >= 0) {  // to is anchored: x_i ~ R x_j
      B.middleRows<3>(3 * e.i) += kappa * R * graph->pose(e.m->to).R().transpose();
    } else if (e.j >= 0) {  // from is anchored: x_j ~ R^T x_i
      B.middleRows<3>(3 * e.j) += kappa * R.transpose() * graph->pose(e.m->from).R().transpose();
    }
  }
  Eigen::SparseMatrix<double> H(3 * n, 3 * n);
  H.setFromTriplets(trip.begin(), trip.end());
  Eigen::MatrixXd X;
  CHORUS_RETURN_IF_ERROR(SolveSpd(H, B, "rotation", &X));
  std::vector<Eigen::Matrix3d> R_free(n);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix3d R = ProjectToSO3(X.middleRows<3>(3 * i).transpose());
    if (graph->planar) {
      const double yaw = std::atan2(R(1, 0), R(0, 0));
      R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    R_free[i] = R;
  }
  auto rotation_of = [&](int idx, const GlobalPoseId& id) -> Eigen::Matrix3d {
    return idx >= 0 ? R_free[idx] : graph->pose(id).R();
  };

  // --- Translations given the rotations: t_j - t_i = R_i t_ij weighted by R_i Omega_tt R_i^T.
  trip.clear();
  Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * n);
  for (const Edge& e : edges) {
    const Eigen::Matrix3d R_i = rotation_of(e.i, e.m->from);
    const Eigen::Matrix3d W =
        e.weight * R_i * e.m->information.topLeftCorner<3, 3>() * R_i.transpose();
    if (e.weight <= 0.0) continue;
    const Eigen::Vector3d c = R_i * e.m->T_from_to.t;
    if (e.i >= 0) AddBlock(&trip, 3 * e.i, 3 * e.i, W);
    if (e.j >= 0) AddBlock(&trip, 3 * e.j, 3 * e.j, W);
    if (e.i >= 0 && e.j >= 0) {
      AddBlock(&trip, 3 * e.i, 3 * e.j, -W);
      AddBlock(&trip, 3 * e.j, 3 * e.i, -W);
      b.segment<3>(3 * e.j) += W * c;
      b.segment<3>(3 * e.i) -= W * c;
    } else if (e.i >= 0) {  // t_i ~ t_j - c
      b.segment<3>(3 * e.i) += W * (graph->pose(e.m->to).t - c);
    } else if (e.j >= 0) {  // t_j ~ t_i + c
      b.segment<3>(3 * e.j) += W * (graph->pose(e.m->from).t + c);
    }
  }
  H.setZero();
  H.setFromTriplets(trip.begin(), trip.end());
  Eigen::MatrixXd t;
  CHORUS_RETURN_IF_ERROR(SolveSpd(H, b, "translation", &t));
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d ti = t.middleRows<3>(3 * i).col(0);
    if (graph->planar) ti.z() = 0.0;
    graph->pose(free_ids[i]) = Pose3(R_free[i], ti);
  }
  if (summary) summary->time_s = timer.ElapsedSeconds();
  return Status::Ok();
}

}  // namespace chorus
