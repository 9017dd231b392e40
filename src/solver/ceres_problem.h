#pragma once
// Private: one Ceres problem holding a pose graph, reused across the solves of GNC.
//
// Each measurement is a residual block whose robust weight is a mutable scalar inside its cost
// function, so GNC changes weights without rebuilding anything. Each connected component of the
// graph has a gauge: its poses in graph.fixed are held constant, or, when it has none, its
// smallest pose id. Planar graphs use a 3-dof (x, y, yaw) manifold so that they stay planar.
// Ceres types stay in ceres_problem.cpp.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "chorus/graph/pose_graph.h"
#include "gauge.h"

namespace chorus::solver_internal {

// Levenberg-Marquardt settings of one Solve() call.
struct LmSettings {
  int max_iterations = 100;
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  double max_time_s = 1e9;
  int num_threads = 1;
  // Starting trust-region radius; <= 0: Ceres' default (1e4). GNC passes the radius the previous
  // solve ended with, so that a warm start also starts with a trust region that fits.
  double initial_trust_region_radius = 0.0;
};

enum class LmTermination { kConverged, kIterationLimit, kTimeLimit, kFailure };

struct LmOutcome {
  LmTermination termination = LmTermination::kFailure;
  int iterations = 0;  // accepted + rejected LM steps
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double final_trust_region_radius = 0.0;
  std::string message;  // Ceres' own explanation
};

class PoseGraphProblem {
 public:
  // `graph` must pass PoseGraph::Validate(). Weights start at the measurements' weights.
  explicit PoseGraphProblem(const PoseGraph& graph);
  ~PoseGraphProblem();
  PoseGraphProblem(const PoseGraphProblem&) = delete;
  PoseGraphProblem& operator=(const PoseGraphProblem&) = delete;

  size_t num_measurements() const;
  // Poses held constant (fixed poses and one per component without any).
  const std::vector<GlobalPoseId>& anchors() const;

  void SetWeight(size_t measurement, double weight);
  double weight(size_t measurement) const;
  // Loads the poses of `graph` (same ids as at construction) as the current estimate.
  void SetPoses(const PoseGraph& graph);
  // The same from every pose of the graph in id order.
  void SetPoses(const std::vector<Pose3>& poses);
  // Writes the current estimate into graph->poses (poses not in the problem are untouched).
  void GetPoses(PoseGraph* graph) const;
  // The current estimate of every pose in id order.
  void GetPoses(std::vector<Pose3>* poses) const;
  // The raw parameter values, to restore an estimate exactly.
  std::vector<double> Parameters() const;
  void SetParameters(const std::vector<double>& values);

  LmOutcome Solve(const LmSettings& settings);

  // r^T Omega r of every measurement at the current estimate, ignoring weights.
  void SquaredResiduals(std::vector<double>* r2) const;
  // 0.5 * sum of weight * r^T Omega r at the current estimate (the cost Ceres minimises).
  double Cost() const;

  // For tests: whitened residuals and their dense Jacobian with respect to the tangent spaces
  // of the non-constant poses (in the order of construction), as Ceres computes them; and the
  // manifold update x <- x (+) delta over the same tangent vector.
  int TangentSize() const;
  void EvaluateDense(Eigen::VectorXd* residuals, Eigen::MatrixXd* jacobian) const;
  void Plus(const Eigen::VectorXd& delta);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chorus::solver_internal
