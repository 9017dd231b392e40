#include "block_system.h"

#include <algorithm>
#include <queue>

#include "chorus/common/check.h"

namespace chorus::distributed {

int BlockSystem::AddVariable(const GlobalPoseId& id) {
  auto [it, inserted] = index_.try_emplace(id, static_cast<int>(ids_.size()));
  if (inserted) {
    ids_.push_back(id);
    vars_.emplace_back();
  }
  return it->second;
}

int BlockSystem::Index(const GlobalPoseId& id) const {
  auto it = index_.find(id);
  return it == index_.end() ? -1 : it->second;
}

void BlockSystem::AddHessian(int i, int j, const Matrix6d& block) {
  if (i == j) {
    vars_[i].H += block;
    return;
  }
  auto [a, ins_a] = vars_[i].neighbors.try_emplace(j, Matrix6d::Zero());
  a->second += block;
  auto [b, ins_b] = vars_[j].neighbors.try_emplace(i, Matrix6d::Zero());
  b->second += block.transpose();
}

void BlockSystem::AddDamping(double lambda) {
  if (lambda <= 0.0) return;
  for (Var& v : vars_)
    for (int k = 0; k < 6; ++k) v.H(k, k) += lambda * std::clamp(v.H(k, k), 1e-6, 1e32);
}

double BlockSystem::ModelValue(const std::vector<Vector6d>& delta) const {
  CHORUS_CHECK(delta.size() == vars_.size());
  double value = 0.0;
  for (size_t i = 0; i < vars_.size(); ++i) {
    const Var& v = vars_[i];
    value += v.g.dot(delta[i]) + 0.5 * delta[i].dot(v.H * delta[i]);
    for (const auto& [j, H_ij] : v.neighbors) value += 0.5 * delta[i].dot(H_ij * delta[j]);
  }
  return value;
}

BlockSystem::Elimination BlockSystem::Eliminate(const std::vector<bool>& eligible,
                                                int max_degree) {
  CHORUS_CHECK(eligible.size() == vars_.size());
  Elimination out;
  if (max_degree <= 0) return out;
  using Entry = std::pair<size_t, int>;  // (degree, var)
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  for (size_t i = 0; i < vars_.size(); ++i)
    if (eligible[i] && vars_[i].neighbors.size() <= size_t(max_degree))
      queue.push({vars_[i].neighbors.size(), int(i)});
  std::vector<bool> rejected(vars_.size(), false);
  while (!queue.empty()) {
    const auto [degree, p] = queue.top();
    queue.pop();
    Var& vp = vars_[p];
    if (vp.eliminated || rejected[p] || vp.neighbors.size() != degree) continue;  // stale
    EliminatedVar step;
    step.var = p;
    step.H_pp.compute(vp.H);
    if (step.H_pp.info() != Eigen::Success || !step.H_pp.isPositive() ||
        step.H_pp.vectorD().minCoeff() <= 1e-12 * std::max(1.0, vp.H.diagonal().maxCoeff())) {
      rejected[p] = true;  // not positive definite on its own: leave it to the leader
      continue;
    }
    step.g_p = vp.g;
    step.H_p_neighbors.assign(vp.neighbors.begin(), vp.neighbors.end());
    // Schur complement onto the neighbours.
    const Vector6d Hinv_g = step.H_pp.solve(vp.g);
    out.model_offset -= 0.5 * vp.g.dot(Hinv_g);
    std::vector<Matrix6d> Hinv_H_pn;  // H_pp^-1 H(p, n)
    Hinv_H_pn.reserve(step.H_p_neighbors.size());
    for (const auto& [n, H_pn] : step.H_p_neighbors) Hinv_H_pn.push_back(step.H_pp.solve(H_pn));
    for (size_t a = 0; a < step.H_p_neighbors.size(); ++a) {
      const auto& [na, H_pa] = step.H_p_neighbors[a];
      Var& va = vars_[na];
      va.g -= H_pa.transpose() * Hinv_g;
      va.H -= H_pa.transpose() * Hinv_H_pn[a];
      va.neighbors.erase(p);
      for (size_t b = a + 1; b < step.H_p_neighbors.size(); ++b) {
        const auto& [nb, H_pb] = step.H_p_neighbors[b];
        AddHessian(na, nb, -H_pa.transpose() * Hinv_H_pn[b]);
      }
    }
    vp.eliminated = true;
    vp.neighbors.clear();
    for (const auto& [n, H_pn] : step.H_p_neighbors)
      if (eligible[n] && !vars_[n].eliminated && vars_[n].neighbors.size() <= size_t(max_degree))
        queue.push({vars_[n].neighbors.size(), n});
    out.steps.push_back(std::move(step));
  }
  return out;
}

ReducedSystem BlockSystem::Export(const Elimination& elimination) const {
  ReducedSystem out;
  out.model_offset = elimination.model_offset;
  std::vector<int> exported(vars_.size(), -1);
  for (size_t i = 0; i < vars_.size(); ++i) {
    if (vars_[i].eliminated) continue;
    exported[i] = static_cast<int>(out.vars.size());
    out.vars.push_back(ids_[i]);
    out.diagonal.push_back(0.5 * (vars_[i].H + vars_[i].H.transpose()));
    out.gradient.push_back(vars_[i].g);
  }
  for (size_t i = 0; i < vars_.size(); ++i) {
    if (exported[i] < 0) continue;
    for (const auto& [j, H] : vars_[i].neighbors) {
      if (exported[j] < 0 || exported[j] <= exported[i]) continue;
      out.off_diagonal.push_back({uint32_t(exported[i]), uint32_t(exported[j]), H});
    }
  }
  return out;
}

std::vector<Vector6d> BlockSystem::BackSubstitute(const Elimination& elimination,
                                                  const std::vector<Vector6d>& exported) const {
  std::vector<Vector6d> delta(vars_.size(), Vector6d::Zero());
  size_t k = 0;
  for (size_t i = 0; i < vars_.size(); ++i)
    if (!vars_[i].eliminated) {
      CHORUS_CHECK(k < exported.size());
      delta[i] = exported[k++];
    }
  CHORUS_CHECK(k == exported.size());
  for (auto it = elimination.steps.rbegin(); it != elimination.steps.rend(); ++it) {
    Vector6d rhs = -it->g_p;
    for (const auto& [n, H_pn] : it->H_p_neighbors) rhs -= H_pn * delta[n];
    delta[it->var] = it->H_pp.solve(rhs);
  }
  return delta;
}

}  // namespace chorus::distributed
