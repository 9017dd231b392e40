#pragma once
// Private: one robot's share of a round's optimization problem.
//
// Variables are the robot's own poses plus "ghosts": copies of other members' poses touched by
// the inter-robot loop closures this robot owns (the one with the smaller robot id owns an
// inter-robot measurement: it linearizes it and owns its GNC weight). Each iteration the robot
// linearizes the measurements it owns, eliminates its private odometry chains exactly, and
// reports the reduced system; the leader's step comes back, is back-substituted and applied.
// The state before the last step is kept so that the leader can reject the step.

#include <map>
#include <optional>
#include <set>
#include <vector>

#include "block_system.h"
#include "chorus/distributed/messages.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/robust_kernel.h"

namespace chorus::distributed {

struct Prior {
  GlobalPoseId pose;
  Pose3 T_world_pose;
  double precision = 1e8;
};

// Precision (translation in m, rotation in rad) of a cluster's prior when held poses fix its
// gauge (Build's `fixed`).
inline constexpr double kHeldGaugePriorPrecision = 1.0;

class LocalProblem {
 public:
  // `graph` holds the robot's own poses (in the global frame) and every measurement touching
  // them; measurements to robots outside `members` are left out. `ghosts` gives the current
  // poses of other members' poses that owned measurements touch; an owned loop closure whose
  // other end has none (the other robot does not hold it yet) stays out of this problem
  // (skipped()).
  // `held_out` (empty, or one flag per measurement of `graph`): owned candidates the drift gate
  // found inconsistent with the round's initial estimate; GNC keeps them at weight 0 while
  // mu < 1, as the centralized solver does with its robust initialization's gate.
  // `fixed` (optional): poses of robots outside `members`; a loop closure of this robot with
  // one of them (owned or not, not rejected: weight >= kKeptLoopWeight) enters as a candidate with that
  // end held there (BackendOptions::fixed_non_members). Its weight is not written back.
  // With at least kMinKeptLoopsToJoin such loop closures in a cluster without robot 0, the
  // prior's precision is at most kHeldGaugePriorPrecision: the held poses fix the gauge.
  static Result<LocalProblem> Build(RobotId self, const PoseGraph& graph,
                                    const std::set<RobotId>& members,
                                    const std::map<GlobalPoseId, Pose3>& ghosts,
                                    std::optional<Prior> prior, int max_elimination_degree,
                                    const std::vector<bool>& held_out = {},
                                    const std::map<GlobalPoseId, Pose3>* fixed = nullptr);

  // Own poses that `other`'s loop closures with this robot touch.
  static std::vector<GlobalPoseId> PosesSharedWith(RobotId self, const PoseGraph& graph,
                                                   RobotId other);

  // Applies a command's step (after an optional rollback) and weight update, then linearizes
  // and returns the report for the leader. `kernel` may be null (no robust estimation).
  ReportMsg Iterate(const CommandMsg& command, const GncKernel* kernel, double weight_tolerance);
  // Applies a command's rollback and step only (the round's final command). Returns the
  // largest translation change of an own pose; `model_decrease` (optional) receives the
  // decrease the undamped model predicted for the step.
  double Apply(const CommandMsg& command, double* model_decrease = nullptr);
  // False (with the reason) when a command's increments do not fit the reported system.
  bool ValidCommand(const CommandMsg& command, std::string* why) const;
  // The first report of a round (no step; weights reset to 1 when `reset_weights`).
  ReportMsg Start(bool reset_weights, const GncKernel* kernel, double weight_tolerance,
                  double damping);

  // Writes the own poses and the weights of the measurements this robot owns back to `graph`.
  void WriteBack(PoseGraph* graph) const;
  // Final weights of owned inter-robot measurements, for the other robot.
  std::map<RobotId, std::vector<std::pair<EdgeKey, double>>> OwnedInterRobotWeights() const;
  size_t num_owned() const { return factors_.size(); }
  // Owned loop closures left out for want of the other end's ghost.
  size_t skipped() const { return skipped_; }
  // Loop closures with a non-member's pose held fixed (`fixed` of Build).
  size_t num_fixed() const { return num_fixed_; }

 private:
  struct Factor {
    size_t measurement;  // index into the robot's graph.measurements
    EdgeKey key;
    int i, j;  // variable indices; -1: the end held at fixed_pose
    Pose3 fixed_pose;
    Pose3 Z;
    Matrix6d information;
    bool candidate;  // may be rejected by GNC (not a known inlier)
    bool held_out;   // candidate outside the drift gate
  };
  struct State {
    std::vector<Pose3> poses;     // per variable
    std::vector<double> weights;  // per factor
    BlockSystem undamped;  // the linearization, before damping and elimination
    BlockSystem system;    // damped, after elimination
    BlockSystem::Elimination elimination;
    size_t num_exported = 0;  // variables of the reported system
  };

  // Residual of factor k at `state` (Jacobians of the ends that are variables, if asked).
  void FactorResidual(const Factor& f, const State& state, Vector6d* r, Matrix6d* Ji,
                      Matrix6d* Jj) const;
  void Linearize(State* state, double damping, double* cost) const;
  double Cost(const State& state) const;
  std::vector<double> SquaredResiduals(const State& state) const;
  GncReport UpdateWeights(const CommandMsg& command, const GncKernel* kernel,
                          double weight_tolerance, State* state) const;
  ReportMsg MakeReport(State* state, double damping, double cost_before_update,
                       double max_change, double model_decrease, const GncReport& gnc);

  RobotId self_;
  std::vector<GlobalPoseId> ids_;          // per variable
  std::vector<bool> own_;                  // per variable
  std::vector<bool> eligible_;             // own and private: may be eliminated
  std::vector<Factor> factors_;
  std::optional<std::pair<int, Prior>> prior_;
  int max_elimination_degree_ = 2;
  size_t skipped_ = 0;
  size_t num_fixed_ = 0;
  State current_, previous_;
  uint64_t round_id_ = 0;
};

// Key of measurement k of a graph: endpoints plus the count of earlier measurements with the
// same endpoints.
std::vector<EdgeKey> EdgeKeys(const PoseGraph& graph);

}  // namespace chorus::distributed
