#include "ceres_problem.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include <ceres/ceres.h>

#include "chorus/solver/between_residual.h"
#include "chorus/common/check.h"
#include "chorus/common/log.h"

namespace chorus::solver_internal {
namespace {

// Parameter block layout: [tx ty tz qx qy qz qw] (Eigen's quaternion storage order).
constexpr int kAmbient = 7;
using PoseBlock = std::array<double, kAmbient>;

Eigen::Quaterniond QuatOf(const double* x) { return Eigen::Quaterniond(x[6], x[3], x[4], x[5]); }

void StoreQuat(const Eigen::Quaterniond& q, double* x) {
  x[3] = q.x();
  x[4] = q.y();
  x[5] = q.z();
  x[6] = q.w();
}

Eigen::Quaterniond QuatExp(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-12)
    return Eigen::Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(theta, w / theta));
}

// SE(3) with the decoupled perturbation T (+) d = (t + d_t, R Exp(d_w)).
//
// The Jacobians use the "lifted" convention: Ceres only ever multiplies a cost function's ambient
// Jacobian by PlusJacobian, so the cost functions write the tangent Jacobian into the first six
// columns (zero in the seventh) and PlusJacobian is the selection [I6; 0]. Their product is then
// exactly d_residual / d_tangent (checked against numeric differences in the tests).
class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kAmbient; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    for (int k = 0; k < 3; ++k) x_plus_delta[k] = x[k] + delta[k];
    const Eigen::Quaterniond q =
        (QuatOf(x) * QuatExp(Eigen::Vector3d(delta[3], delta[4], delta[5]))).normalized();
    StoreQuat(q, x_plus_delta);
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, kAmbient, 6, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J.topRows<6>().setIdentity();
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    for (int k = 0; k < 3; ++k) y_minus_x[k] = y[k] - x[k];
    const Eigen::Vector3d w = QuaternionLog(QuatOf(x).conjugate() * QuatOf(y));
    for (int k = 0; k < 3; ++k) y_minus_x[3 + k] = w[k];
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 6, kAmbient, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J.leftCols<6>().setIdentity();
    return true;
  }
};

// Planar poses: tangent (x, y, yaw), T (+) d = (t + (d_x, d_y, 0), R Exp(d_yaw e_z)). A planar
// pose stays exactly planar. Lifted Jacobians as in PoseManifold: tangent coordinates 0, 1, 2
// select columns 0, 1 and 5 (rotation about z) of the 6-dof tangent Jacobian.
class PlanarPoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kAmbient; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    x_plus_delta[0] = x[0] + delta[0];
    x_plus_delta[1] = x[1] + delta[1];
    x_plus_delta[2] = x[2];
    const Eigen::Quaterniond q =
        (QuatOf(x) * QuatExp(Eigen::Vector3d(0.0, 0.0, delta[2]))).normalized();
    StoreQuat(q, x_plus_delta);
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, kAmbient, 3, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J(0, 0) = J(1, 1) = J(5, 2) = 1.0;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    y_minus_x[0] = y[0] - x[0];
    y_minus_x[1] = y[1] - x[1];
    y_minus_x[2] = QuaternionLog(QuatOf(x).conjugate() * QuatOf(y)).z();
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 3, kAmbient, Eigen::RowMajor>> J(jacobian);
    J.setZero();
    J(0, 0) = J(1, 1) = J(2, 5) = 1.0;
    return true;
  }
};

// Whitened, weighted relative-pose residual sqrt(w) S r with S^T S = information.
class BetweenCost final : public ceres::SizedCostFunction<6, kAmbient, kAmbient> {
 public:
  explicit BetweenCost(const Measurement& m)
      : q_z_inv_(m.T_from_to.q.conjugate()), t_z_(m.T_from_to.t), weight_(m.weight) {
    Eigen::LLT<Matrix6d> llt(0.5 * (m.information + m.information.transpose()));
    CHORUS_CHECK(llt.info() == Eigen::Success);  // Validate() checked positive definiteness
    sqrt_info_ = llt.matrixU();
    sqrt_weight_ = std::sqrt(weight_);
  }
  void set_weight(double w) {
    weight_ = w;
    sqrt_weight_ = std::sqrt(w);
  }
  double weight() const { return weight_; }

  // Unweighted r^T Omega r.
  double SquaredResidual(const double* x_i, const double* x_j) const {
    Vector6d r;
    Residual(x_i, x_j, &r, nullptr, nullptr);
    return (sqrt_info_ * r).squaredNorm();
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const bool want_i = jacobians && jacobians[0];
    const bool want_j = jacobians && jacobians[1];
    Vector6d r;
    Matrix6d J_i, J_j;
    Residual(parameters[0], parameters[1], &r, want_i ? &J_i : nullptr,
             want_j ? &J_j : nullptr);
    Eigen::Map<Vector6d> res(residuals);
    res = sqrt_weight_ * (sqrt_info_ * r);
    using Jac = Eigen::Matrix<double, 6, kAmbient, Eigen::RowMajor>;
    if (want_i) {
      Eigen::Map<Jac> out(jacobians[0]);
      out.leftCols<6>() = sqrt_weight_ * (sqrt_info_ * J_i);
      out.col(6).setZero();
    }
    if (want_j) {
      Eigen::Map<Jac> out(jacobians[1]);
      out.leftCols<6>() = sqrt_weight_ * (sqrt_info_ * J_j);
      out.col(6).setZero();
    }
    return true;
  }

 private:
  void Residual(const double* x_i, const double* x_j, Vector6d* r, Matrix6d* J_i,
                Matrix6d* J_j) const {
    BetweenResidual(q_z_inv_, t_z_, QuatOf(x_i), Eigen::Vector3d(x_i[0], x_i[1], x_i[2]),
                    QuatOf(x_j), Eigen::Vector3d(x_j[0], x_j[1], x_j[2]), r, J_i, J_j);
  }

  Eigen::Quaterniond q_z_inv_;
  Eigen::Vector3d t_z_;
  Eigen::Matrix<double, 6, 6> sqrt_info_;
  double weight_ = 1.0;
  double sqrt_weight_ = 1.0;
};

}  // namespace

struct PoseGraphProblem::Impl {
  Impl() : problem(MakeProblemOptions()) {}
  static ceres::Problem::Options MakeProblemOptions() {
    ceres::Problem::Options o;
    o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    o.enable_fast_removal = true;  // measurements of weight 0 leave the problem
    return o;
  }
  // Adds or removes measurement k's residual block so that exactly those of weight > 0 are in
  // the problem: a rejected measurement adds nothing to the cost, and left in it would still
  // join its poses in the sparsity pattern (outliers joining far-apart poses fill the
  // factorization).
  void SyncResidualBlock(size_t k) {
    const bool want = costs[k]->weight() > 0.0;
    if (want && !residual_ids[k]) {
      residual_ids[k] = problem.AddResidualBlock(costs[k], nullptr, blocks[ends[k].first].data(),
                                                 blocks[ends[k].second].data());
    } else if (!want && residual_ids[k]) {
      problem.RemoveResidualBlock(residual_ids[k]);
      residual_ids[k] = nullptr;
    }
  }

  std::unique_ptr<ceres::Manifold> manifold;
  std::vector<std::unique_ptr<BetweenCost>> owned_costs;  // outlive `problem`
  ceres::Problem problem;
  std::vector<ceres::ResidualBlockId> residual_ids;  // per measurement; nullptr: weight 0
  std::vector<GlobalPoseId> ids;               // pose ids in the problem, id order
  std::unordered_map<GlobalPoseId, size_t> index;
  std::vector<PoseBlock> blocks;               // parameters, parallel to ids
  std::vector<BetweenCost*> costs;             // owned by `problem`, parallel to measurements
  std::vector<std::pair<size_t, size_t>> ends;  // block indices of each measurement
  std::vector<GlobalPoseId> anchors;
  std::vector<double*> free_blocks;            // non-constant blocks, id order
  int tangent_size = 6;
};

PoseGraphProblem::PoseGraphProblem(const PoseGraph& graph) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.tangent_size = graph.planar ? 3 : 6;
  if (graph.planar) d.manifold = std::make_unique<PlanarPoseManifold>();
  else d.manifold = std::make_unique<PoseManifold>();
  std::vector<bool> used(graph.poses.size(), false);
  for (const auto& [id, node] : graph.poses) {
    d.index[id] = d.ids.size();
    d.ids.push_back(id);
  }
  d.blocks.resize(d.ids.size());
  SetPoses(graph);
  for (const Measurement& m : graph.measurements) {
    const size_t a = d.index.at(m.from), b = d.index.at(m.to);
    used[a] = used[b] = true;
    d.ends.emplace_back(a, b);
  }
  for (size_t i = 0; i < d.ids.size(); ++i)
    if (used[i]) d.problem.AddParameterBlock(d.blocks[i].data(), kAmbient, d.manifold.get());
  d.costs.reserve(graph.measurements.size());
  d.residual_ids.assign(graph.measurements.size(), nullptr);
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    d.owned_costs.push_back(std::make_unique<BetweenCost>(graph.measurements[k]));
    d.costs.push_back(d.owned_costs.back().get());
    d.SyncResidualBlock(k);
  }
  d.anchors = GaugeAnchors(graph);
  std::vector<bool> constant(d.ids.size(), false);
  for (const GlobalPoseId& id : d.anchors) {
    const size_t i = d.index.at(id);
    constant[i] = true;
    if (used[i]) d.problem.SetParameterBlockConstant(d.blocks[i].data());
  }
  for (size_t i = 0; i < d.ids.size(); ++i)
    if (used[i] && !constant[i]) d.free_blocks.push_back(d.blocks[i].data());
}

PoseGraphProblem::~PoseGraphProblem() = default;

size_t PoseGraphProblem::num_measurements() const { return impl_->costs.size(); }
const std::vector<GlobalPoseId>& PoseGraphProblem::anchors() const { return impl_->anchors; }

void PoseGraphProblem::SetWeight(size_t k, double w) {
  CHORUS_CHECK(k < impl_->costs.size() && w >= 0.0 && w <= 1.0);
  impl_->costs[k]->set_weight(w);
  impl_->SyncResidualBlock(k);
}
double PoseGraphProblem::weight(size_t k) const { return impl_->costs.at(k)->weight(); }

void PoseGraphProblem::SetPoses(const PoseGraph& graph) {
  std::vector<Pose3> poses;
  poses.reserve(impl_->ids.size());
  for (const GlobalPoseId& id : impl_->ids) poses.push_back(graph.pose(id));
  SetPoses(poses);
}

void PoseGraphProblem::SetPoses(const std::vector<Pose3>& poses) {
  Impl& d = *impl_;
  CHORUS_CHECK(poses.size() == d.ids.size());
  for (size_t i = 0; i < d.ids.size(); ++i) {
    const Pose3& T = poses[i];
    PoseBlock& x = d.blocks[i];
    x[0] = T.t.x();
    x[1] = T.t.y();
    x[2] = T.t.z();
    StoreQuat(T.q.normalized(), x.data());
  }
}

void PoseGraphProblem::GetPoses(PoseGraph* graph) const {
  const Impl& d = *impl_;
  for (size_t i = 0; i < d.ids.size(); ++i) {
    const PoseBlock& x = d.blocks[i];
    graph->pose(d.ids[i]) = Pose3(QuatOf(x.data()), Eigen::Vector3d(x[0], x[1], x[2]));
  }
}

void PoseGraphProblem::GetPoses(std::vector<Pose3>* poses) const {
  const Impl& d = *impl_;
  poses->resize(d.ids.size());
  for (size_t i = 0; i < d.ids.size(); ++i) {
    const PoseBlock& x = d.blocks[i];
    (*poses)[i] = Pose3(QuatOf(x.data()), Eigen::Vector3d(x[0], x[1], x[2]));
  }
}

std::vector<double> PoseGraphProblem::Parameters() const {
  std::vector<double> out;
  out.reserve(impl_->blocks.size() * kAmbient);
  for (const PoseBlock& b : impl_->blocks) out.insert(out.end(), b.begin(), b.end());
  return out;
}

void PoseGraphProblem::SetParameters(const std::vector<double>& values) {
  CHORUS_CHECK(values.size() == impl_->blocks.size() * kAmbient);
  for (size_t i = 0; i < impl_->blocks.size(); ++i)
    std::copy(values.begin() + i * kAmbient, values.begin() + (i + 1) * kAmbient,
              impl_->blocks[i].begin());
}

LmOutcome PoseGraphProblem::Solve(const LmSettings& s) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  o.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  o.max_num_iterations = s.max_iterations;
  o.function_tolerance = s.function_tolerance;
  o.gradient_tolerance = s.gradient_tolerance;
  o.parameter_tolerance = s.parameter_tolerance;
  o.max_solver_time_in_seconds = s.max_time_s;
  o.num_threads = s.num_threads;
  if (s.initial_trust_region_radius > 0.0)
    o.initial_trust_region_radius = std::clamp(s.initial_trust_region_radius, 1e-8, 1e12);
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  LmOutcome out;
  if (impl_->free_blocks.empty()) {  // nothing to optimise (e.g. every pose fixed)
    out.termination = LmTermination::kConverged;
    out.initial_cost = out.final_cost = Cost();
    out.message = "no free poses";
    return out;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(o, &impl_->problem, &summary);
  if (Log().should_log(spdlog::level::trace)) {
    for (const ceres::IterationSummary& it : summary.iterations)
      Log().trace("LM it {:3d} cost {:.9g} change {:.3g} |step| {:.3g} radius {:.3g} {} {:.4f}s",
                  it.iteration, it.cost, it.cost_change, it.step_norm, it.trust_region_radius,
                  it.step_is_successful ? "ok" : "rejected", it.step_solver_time_in_seconds);
    Log().trace("{}", summary.FullReport());
  }
  out.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.message = summary.message;
  out.final_trust_region_radius =
      summary.iterations.empty() ? 0.0 : summary.iterations.back().trust_region_radius;
  switch (summary.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS: out.termination = LmTermination::kConverged; break;
    case ceres::NO_CONVERGENCE:
      out.termination = summary.iterations.size() > static_cast<size_t>(s.max_iterations)
                            ? LmTermination::kIterationLimit
                            : LmTermination::kTimeLimit;
      break;
    default: out.termination = LmTermination::kFailure; break;
  }
  if (!summary.IsSolutionUsable()) out.termination = LmTermination::kFailure;
  return out;
}

void PoseGraphProblem::SquaredResiduals(std::vector<double>* r2) const {
  const Impl& d = *impl_;
  r2->resize(d.costs.size());
  for (size_t k = 0; k < d.costs.size(); ++k)
    (*r2)[k] = d.costs[k]->SquaredResidual(d.blocks[d.ends[k].first].data(),
                                           d.blocks[d.ends[k].second].data());
}

double PoseGraphProblem::Cost() const {
  std::vector<double> r2;
  SquaredResiduals(&r2);
  double c = 0.0;
  for (size_t k = 0; k < r2.size(); ++k) c += impl_->costs[k]->weight() * r2[k];
  return 0.5 * c;
}

int PoseGraphProblem::TangentSize() const {
  return impl_->tangent_size * static_cast<int>(impl_->free_blocks.size());
}

void PoseGraphProblem::EvaluateDense(Eigen::VectorXd* residuals,
                                     Eigen::MatrixXd* jacobian) const {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = impl_->free_blocks;
  eo.apply_loss_function = false;
  std::vector<double> res;
  ceres::CRSMatrix crs;
  double cost = 0.0;
  CHORUS_CHECK(impl_->problem.Evaluate(eo, &cost, &res, nullptr, &crs));
  *residuals = Eigen::Map<Eigen::VectorXd>(res.data(), static_cast<Eigen::Index>(res.size()));
  jacobian->setZero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) (*jacobian)(r, crs.cols[k]) = crs.values[k];
}

void PoseGraphProblem::Plus(const Eigen::VectorXd& delta) {
  CHORUS_CHECK(delta.size() == TangentSize());
  const int n = impl_->tangent_size;
  for (size_t b = 0; b < impl_->free_blocks.size(); ++b) {
    double* x = impl_->free_blocks[b];
    PoseBlock out;
    impl_->manifold->Plus(x, delta.data() + n * static_cast<int>(b), out.data());
    std::copy(out.begin(), out.end(), x);
  }
}

}  // namespace chorus::solver_internal
