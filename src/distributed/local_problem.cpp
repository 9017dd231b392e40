#include "local_problem.h"

#include <algorithm>

#include "chorus/common/check.h"
#include "chorus/solver/joined_robots.h"
#include "linearize.h"

namespace chorus::distributed {
namespace {

bool Owns(RobotId self, const Measurement& m) {
  return std::min(m.from.robot, m.to.robot) == self;
}

bool Included(RobotId self, const Measurement& m, const std::set<RobotId>& members) {
  if (m.from.robot != self && m.to.robot != self) return false;
  return members.count(m.from.robot) && members.count(m.to.robot);
}

}  // namespace

std::vector<EdgeKey> EdgeKeys(const PoseGraph& graph) {
  std::map<std::pair<GlobalPoseId, GlobalPoseId>, uint32_t> seen;
  std::vector<EdgeKey> keys;
  keys.reserve(graph.measurements.size());
  for (const Measurement& m : graph.measurements)
    keys.push_back({m.from, m.to, seen[{m.from, m.to}]++});
  return keys;
}

std::vector<GlobalPoseId> LocalProblem::PosesSharedWith(RobotId self, const PoseGraph& graph,
                                                        RobotId other) {
  std::set<GlobalPoseId> out;
  for (const Measurement& m : graph.measurements) {
    if (!m.IsInterRobot()) continue;
    if (m.from.robot == self && m.to.robot == other) out.insert(m.from);
    if (m.to.robot == self && m.from.robot == other) out.insert(m.to);
  }
  return {out.begin(), out.end()};
}

Result<LocalProblem> LocalProblem::Build(RobotId self, const PoseGraph& graph,
                                         const std::set<RobotId>& members,
                                         const std::map<GlobalPoseId, Pose3>& ghosts,
                                         std::optional<Prior> prior, int max_elimination_degree,
                                         const std::vector<bool>& held_out,
                                         const std::map<GlobalPoseId, Pose3>* fixed) {
  if (!held_out.empty() && held_out.size() != graph.measurements.size())
    return InvalidArgument("held-out flags for " + std::to_string(held_out.size()) +
                           " measurements, the graph has " +
                           std::to_string(graph.measurements.size()));
  LocalProblem p;
  p.self_ = self;
  p.max_elimination_degree_ = max_elimination_degree;
  std::map<GlobalPoseId, int> index;
  auto var = [&](const GlobalPoseId& id) -> Result<int> {
    auto it = index.find(id);
    if (it != index.end()) return it->second;
    Pose3 T;
    if (id.robot == self) {
      if (!graph.HasPose(id)) return NotFound("pose " + id.ToString() + " is not in the graph");
      T = graph.pose(id);
    } else {
      auto g = ghosts.find(id);
      if (g == ghosts.end())
        return NotFound("no current estimate of robot " + std::to_string(id.robot.value()) +
                        "'s pose " + id.ToString());
      T = g->second;
    }
    const int k = static_cast<int>(p.ids_.size());
    index[id] = k;
    p.ids_.push_back(id);
    p.own_.push_back(id.robot == self);
    p.current_.poses.push_back(T);
    return k;
  };
  // Own poses first (in id order), so that every own pose is a variable even if isolated.
  for (const GlobalPoseId& id : graph.PosesOf(self)) {
    Result<int> v = var(id);
    if (!v.ok()) return v.status();
  }
  const std::vector<EdgeKey> keys = EdgeKeys(graph);
  // Measurement k between variables i and j (-1: the end held at `held_pose`).
  auto add = [&](size_t k, int i, int j, const Pose3& held_pose, bool gated) {
    const Measurement& m = graph.measurements[k];
    Factor f;
    f.measurement = k;
    f.key = keys[k];
    f.i = i;
    f.j = j;
    f.fixed_pose = held_pose;
    f.Z = m.T_from_to;
    f.information = m.information;
    f.candidate = !m.known_inlier;
    f.held_out = f.candidate && gated;
    p.factors_.push_back(f);
    p.current_.weights.push_back(m.weight);
  };
  std::set<int> shared;
  for (size_t k = 0; k < graph.measurements.size(); ++k) {
    const Measurement& m = graph.measurements[k];
    if (fixed && m.IsInterRobot() && (m.from.robot == self || m.to.robot == self)) {
      const GlobalPoseId& other = m.from.robot == self ? m.to : m.from;
      auto held = fixed->find(other);
      if (!members.count(other.robot) && held != fixed->end() && m.weight >= kKeptLoopWeight) {
        CHORUS_ASSIGN_OR_RETURN(const int own, var(m.from.robot == self ? m.from : m.to));
        add(k, m.from.robot == self ? own : -1, m.to.robot == self ? own : -1, held->second,
            false);
        ++p.num_fixed_;
        continue;
      }
    }
    if (!Included(self, m, members)) continue;
    if (m.IsInterRobot()) {
      const GlobalPoseId& mine = m.from.robot == self ? m.from : m.to;
      CHORUS_ASSIGN_OR_RETURN(int v, var(mine));
      shared.insert(v);
    }
    if (!Owns(self, m)) continue;
    // The other robot's ghost poses follow its graph: a loop closure that reached this robot
    // before it reached the other has no estimate of the other end yet; it waits for the next
    // round (failing the build would stall this one until the member timeout).
    if (m.IsInterRobot()) {
      const GlobalPoseId& other = m.from.robot == self ? m.to : m.from;
      if (!index.count(other) && !ghosts.count(other)) {
        ++p.skipped_;
        continue;
      }
    }
    CHORUS_ASSIGN_OR_RETURN(const int i, var(m.from));
    CHORUS_ASSIGN_OR_RETURN(const int j, var(m.to));
    add(k, i, j, Pose3::Identity(), !held_out.empty() && held_out[k]);
  }
  if (prior) {
    CHORUS_ASSIGN_OR_RETURN(int v, var(prior->pose));
    p.prior_ = std::make_pair(v, *prior);
    // Held poses fix the gauge of a cluster without robot 0: the prior then only keeps the
    // system regular. At full precision it pinned a robot alone to the frame stage 1 gave it,
    // and GNC rejected every loop closure with the held poses once that frame was off (tunnels
    // Distance: a robot with 663 true inter-robot loop closures kept 0 of 459).
    if (!members.count(RobotId(0)) && p.num_fixed_ >= kMinKeptLoopsToJoin)
      p.prior_->second.precision = std::min(p.prior_->second.precision, kHeldGaugePriorPrecision);
  }
  p.eligible_.resize(p.ids_.size());
  for (size_t v = 0; v < p.ids_.size(); ++v)
    p.eligible_[v] = p.own_[v] && !shared.count(int(v)) && !(p.prior_ && p.prior_->first == int(v));
  p.previous_ = p.current_;
  return p;
}

void LocalProblem::FactorResidual(const Factor& f, const State& s, Vector6d* r, Matrix6d* Ji,
                                  Matrix6d* Jj) const {
  LinearizeBetween(f.Z, f.i >= 0 ? s.poses[f.i] : f.fixed_pose,
                   f.j >= 0 ? s.poses[f.j] : f.fixed_pose, r, Ji, Jj);
}

std::vector<double> LocalProblem::SquaredResiduals(const State& s) const {
  std::vector<double> r2(factors_.size());
  Vector6d r;
  for (size_t k = 0; k < factors_.size(); ++k) {
    const Factor& f = factors_[k];
    FactorResidual(f, s, &r, nullptr, nullptr);
    r2[k] = r.dot(f.information * r);
  }
  return r2;
}

double LocalProblem::Cost(const State& s) const {
  const std::vector<double> r2 = SquaredResiduals(s);
  double c = 0.0;
  for (size_t k = 0; k < factors_.size(); ++k) c += 0.5 * s.weights[k] * r2[k];
  if (prior_) {
    const Vector6d r = Between(prior_->second.T_world_pose, s.poses[prior_->first]);
    c += 0.5 * prior_->second.precision * r.squaredNorm();
  }
  return c;
}

void LocalProblem::Linearize(State* s, double damping, double* cost) const {
  s->system = BlockSystem();
  for (size_t v = 0; v < ids_.size(); ++v) s->system.AddVariable(ids_[v]);
  double c = 0.0;
  Vector6d r;
  Matrix6d Ji, Jj;
  for (size_t k = 0; k < factors_.size(); ++k) {
    const Factor& f = factors_[k];
    const double w = s->weights[k];
    FactorResidual(f, *s, &r, &Ji, &Jj);
    c += 0.5 * w * r.dot(f.information * r);
    if (w <= 0.0) continue;
    const Matrix6d WI = w * f.information;
    const Eigen::Matrix<double, 6, 6> JiT_W = Ji.transpose() * WI;
    const Eigen::Matrix<double, 6, 6> JjT_W = Jj.transpose() * WI;
    if (f.i >= 0) {
      s->system.AddHessian(f.i, f.i, JiT_W * Ji);
      s->system.AddGradient(f.i, JiT_W * r);
    }
    if (f.j >= 0) {
      s->system.AddHessian(f.j, f.j, JjT_W * Jj);
      s->system.AddGradient(f.j, JjT_W * r);
    }
    if (f.i >= 0 && f.j >= 0) s->system.AddHessian(f.i, f.j, JiT_W * Jj);
  }
  if (prior_) {
    const auto& [v, prior] = *prior_;
    Matrix6d J;
    LinearizeBetween(Pose3::Identity(), prior.T_world_pose, s->poses[v], &r, nullptr, &J);
    c += 0.5 * prior.precision * r.squaredNorm();
    s->system.AddHessian(v, v, prior.precision * J.transpose() * J);
    s->system.AddGradient(v, prior.precision * J.transpose() * r);
  }
  s->undamped = s->system;
  s->system.AddDamping(damping);
  s->elimination = s->system.Eliminate(eligible_, max_elimination_degree_);
  *cost = c;
}

GncReport LocalProblem::UpdateWeights(const CommandMsg& command, const GncKernel* kernel,
                                      double weight_tolerance, State* s) const {
  GncReport report;
  const std::vector<double> r2 = SquaredResiduals(*s);
  for (size_t k = 0; k < factors_.size(); ++k) {
    if (!factors_[k].candidate) continue;
    ++report.candidates;
    if (factors_[k].held_out) ++report.held_out;
    else report.max_r2 = std::max(report.max_r2, r2[k]);
    const double old_w = s->weights[k];
    double w = old_w;
    switch (command.weights) {
      case WeightUpdate::kNone: break;
      case WeightUpdate::kReset: w = 1.0; break;
      case WeightUpdate::kGnc:
        // Held out until the surrogate is TLS-like (mu >= 1), where only a measurement that
        // fits gets a weight.
        if (factors_[k].held_out && command.mu < 1.0) w = 0.0;
        else if (kernel) w = kernel->Weight(r2[k], command.mu, command.c2);
        break;
      case WeightUpdate::kBinarize: w = old_w > 0.5 ? 1.0 : 0.0; break;
      case WeightUpdate::kClassify: w = r2[k] <= command.c2 ? 1.0 : 0.0; break;
    }
    s->weights[k] = w;
    if (w > weight_tolerance && w < 1.0 - weight_tolerance) ++report.non_binary;
    if ((w > 0.5) != (old_w > 0.5)) ++report.changed;
    if (w > 0.5) ++report.inliers;
  }
  return report;
}

ReportMsg LocalProblem::MakeReport(State* s, double damping, double cost_before_update,
                                   double max_change, double model_decrease,
                                   const GncReport& gnc) {
  ReportMsg report;
  report.robot = self_;
  report.cost_before_update = cost_before_update;
  report.max_translation_change_m = max_change;
  report.model_decrease = model_decrease;
  report.gnc = gnc;
  Linearize(s, damping, &report.cost);
  report.system = s->system.Export(s->elimination);
  s->num_exported = report.system.vars.size();
  if (prior_) {
    report.has_prior = true;
    report.prior_pose = prior_->second.pose;
  }
  return report;
}

ReportMsg LocalProblem::Start(bool reset_weights, const GncKernel* kernel,
                              double weight_tolerance, double damping) {
  CommandMsg none;
  none.weights = reset_weights ? WeightUpdate::kReset : WeightUpdate::kNone;
  const double before = Cost(current_);
  const GncReport gnc = UpdateWeights(none, kernel, weight_tolerance, &current_);
  ReportMsg report = MakeReport(&current_, damping, before, 0.0, 0.0, gnc);
  previous_ = current_;
  return report;
}

double LocalProblem::Apply(const CommandMsg& command, double* model_decrease) {
  // The step was computed from the system of the state it applies to.
  if (!command.rollback) previous_ = std::move(current_);
  State next;
  next.poses = previous_.poses;
  next.weights = previous_.weights;
  double max_change = 0.0;
  if (model_decrease) *model_decrease = 0.0;
  if (!command.deltas.empty()) {
    const std::vector<Vector6d> delta =
        previous_.system.BackSubstitute(previous_.elimination, command.deltas);
    if (model_decrease) *model_decrease = -previous_.undamped.ModelValue(delta);
    for (size_t v = 0; v < next.poses.size(); ++v) {
      next.poses[v] = Retract(next.poses[v], delta[v]);
      if (own_[v]) max_change = std::max(max_change, delta[v].head<3>().norm());
    }
  }
  current_ = std::move(next);
  return max_change;
}

ReportMsg LocalProblem::Iterate(const CommandMsg& command, const GncKernel* kernel,
                                double weight_tolerance) {
  double model_decrease = 0.0;
  const double max_change = Apply(command, &model_decrease);
  const double before = Cost(current_);
  const GncReport gnc = UpdateWeights(command, kernel, weight_tolerance, &current_);
  return MakeReport(&current_, command.damping, before, max_change, model_decrease, gnc);
}

bool LocalProblem::ValidCommand(const CommandMsg& command, std::string* why) const {
  const State& base = command.rollback ? previous_ : current_;
  if (!command.deltas.empty() && command.deltas.size() != base.num_exported) {
    *why = "command carries " + std::to_string(command.deltas.size()) + " increments for " +
           std::to_string(base.num_exported) + " variables";
    return false;
  }
  for (const Vector6d& d : command.deltas)
    if (!d.allFinite()) {
      *why = "command carries non-finite increments";
      return false;
    }
  return true;
}

void LocalProblem::WriteBack(PoseGraph* graph) const {
  for (size_t v = 0; v < ids_.size(); ++v)
    if (own_[v]) graph->pose(ids_[v]) = current_.poses[v];
  for (size_t k = 0; k < factors_.size(); ++k)
    if (factors_[k].i >= 0 && factors_[k].j >= 0)  // a non-member's owner decides those
      graph->measurements[factors_[k].measurement].weight = current_.weights[k];
}

std::map<RobotId, std::vector<std::pair<EdgeKey, double>>> LocalProblem::OwnedInterRobotWeights()
    const {
  std::map<RobotId, std::vector<std::pair<EdgeKey, double>>> out;
  for (size_t k = 0; k < factors_.size(); ++k) {
    const Factor& f = factors_[k];
    if (f.key.from.robot == f.key.to.robot || f.i < 0 || f.j < 0) continue;
    const RobotId other = f.key.from.robot == self_ ? f.key.to.robot : f.key.from.robot;
    out[other].push_back({f.key, current_.weights[k]});
  }
  return out;
}

}  // namespace chorus::distributed
