#include "chorus/solver/frame_consensus.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>

namespace chorus {

size_t IndependentCount(const std::vector<size_t>& set, const std::vector<ConsensusCandidate>& c,
                        const FrameHypothesisRules& rules) {
  std::vector<std::pair<int64_t, double>> s;
  s.reserve(set.size());
  for (size_t k : set) s.emplace_back(c[k].pose_index, c[k].path_length_m);
  std::sort(s.begin(), s.end());
  size_t count = 0;
  std::pair<int64_t, double> last{0, 0.0};
  for (const auto& v : s)
    if (count == 0 || (v.first - last.first >= rules.min_separation_poses &&
                       std::abs(v.second - last.second) >= rules.min_separation_m)) {
      ++count;
      last = v;
    }
  return count;
}

namespace {

// What every pair of one evaluation would otherwise compute again: where a candidate's frame
// puts its own pose, and its frame's rotation as a unit quaternion.
struct Own {
  Eigen::Vector3d world;
  Eigen::Quaterniond q;
};

Own OwnOf(const ConsensusCandidate& c) {
  return {(c.T_world_local * c.T_local_mine).t, c.T_world_local.q.normalized()};
}

// CandidatesAgree on precomputed Own: the translation test first, and the rotation test as a
// quaternion dot product. The angle between k's and j's frames applied to j's own pose is the
// angle between the two frames' rotations.
bool Agree(const ConsensusCandidate& k, const Own& k_own, const ConsensusCandidate& j,
           const Own& j_own, const FrameDriftModel& drift) {
  const double place = (j_own.world - k_own.world).norm();
  const double ds = std::abs(j.path_length_m - k.path_length_m) + place;
  const double lever = (j.T_local_mine.t - k.T_local_mine.t).norm();
  const Eigen::Vector3d a = k.T_world_local.q * j.T_local_mine.t + k.T_world_local.t;
  if ((a - j_own.world).norm() > 3.0 * drift.SigmaTranslation(ds, lever)) return false;
  const double half = 1.5 * drift.SigmaRotation(ds);  // half the 3-sigma angle
  if (half >= 0.5 * M_PI) return true;
  return std::abs(k_own.q.dot(j_own.q)) >= std::cos(half);
}

// The candidates that seed a hypothesis: all of them up to kMaxFrameSeeds, else kMaxFrameSeeds
// spread evenly over the candidates sorted by their own pose (an order that does not depend on
// the order they came in, so that every robot holding the same evidence picks the same seeds).
std::vector<size_t> Seeds(const std::vector<ConsensusCandidate>& c, const std::vector<Own>& own) {
  std::vector<size_t> all(c.size());
  for (size_t k = 0; k < c.size(); ++k) all[k] = k;
  if (c.size() <= kMaxFrameSeeds) return all;
  auto key = [&](size_t k) {
    const Eigen::Vector3d& w = own[k].world;
    return std::make_tuple(c[k].pose_index, c[k].path_length_m, w.x(), w.y(), w.z(),
                           c[k].T_world_local.t.x(), c[k].T_world_local.t.y(),
                           c[k].T_world_local.t.z());
  };
  std::sort(all.begin(), all.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  std::vector<size_t> seeds(kMaxFrameSeeds);
  for (size_t i = 0; i < kMaxFrameSeeds; ++i) seeds[i] = all[i * c.size() / kMaxFrameSeeds];
  std::sort(seeds.begin(), seeds.end());
  return seeds;
}

}  // namespace

bool CandidatesAgree(const ConsensusCandidate& k, const ConsensusCandidate& j,
                     const FrameDriftModel& drift) {
  return Agree(k, OwnOf(k), j, OwnOf(j), drift);
}

const char* ToString(FrameAcceptance a) {
  switch (a) {
    case FrameAcceptance::kRejected:
      return "rejected";
    case FrameAcceptance::kIndependent:
      return "independent";
    case FrameAcceptance::kSingleRevisit:
      return "single_revisit";
  }
  return "?";
}

FrameAcceptance AcceptFrame(size_t inliers, size_t independent, size_t competitor_inliers,
                            const FrameHypothesisRules& rules, bool single_revisit,
                            size_t competitor_independent) {
  if (independent >= size_t(std::max(rules.min_inliers, 0))) {
    if (independent >= competitor_independent + size_t(std::max(rules.min_independent_margin, 0)))
      return FrameAcceptance::kIndependent;
    return FrameAcceptance::kRejected;  // a near-equal rival: the evidence does not decide yet
  }
  if (single_revisit && rules.single_revisit_min_inliers > 0 &&
      inliers >= size_t(rules.single_revisit_min_inliers) &&
      double(competitor_inliers) <= rules.single_revisit_max_competitor_ratio * double(inliers))
    return FrameAcceptance::kSingleRevisit;
  return FrameAcceptance::kRejected;
}

Result<FrameConsensus> EvaluateFrameHypotheses(const std::vector<ConsensusCandidate>& c,
                                               const FrameDriftModel& drift,
                                               const FrameHypothesisRules& rules,
                                               const PoseAveragingOptions& averaging) {
  if (c.empty()) return InvalidArgument("frame hypotheses: no candidates");
  FrameConsensus out;
  out.seeded.resize(c.size());
  std::vector<Own> own(c.size());
  for (size_t k = 0; k < c.size(); ++k) own[k] = OwnOf(c[k]);
  const std::vector<size_t> seeds = Seeds(c, own);
  size_t best = seeds.front();
  for (size_t k : seeds) {
    FrameHypothesis& h = out.seeded[k];
    for (size_t j = 0; j < c.size(); ++j)
      if (j == k || Agree(c[k], own[k], c[j], own[j], drift)) h.members.push_back(j);
    h.independent = IndependentCount(h.members, c, rules);
    if (h.Beats(out.seeded[best])) best = k;
  }
  out.best = out.seeded[best];
  std::vector<Pose3> T;
  std::vector<Matrix6d> w;
  for (size_t k : out.best.members) {
    T.push_back(c[k].T_world_local);
    w.push_back(c[k].information);
  }
  PoseAveragingOptions ls = averaging;
  ls.kernel = RobustKernel::kNone;
  auto avg = AveragePoses(T, w, ls);
  if (!avg.ok())
    return Status(avg.status().code(),
                  "frame hypotheses: averaging the best hypothesis (seeded by candidate " +
                      std::to_string(best) + "): " + avg.status().message());
  out.T_world_local = avg->T;
  ConsensusCandidate frame_of_best = c[out.best.members.front()];
  frame_of_best.T_world_local = out.T_world_local;
  std::vector<bool> in_best(c.size(), false);
  for (size_t k : out.best.members) in_best[k] = true;
  for (size_t k : seeds) {
    if (CandidatesAgree(frame_of_best, c[k], drift)) continue;
    size_t shared = 0;
    for (size_t j : out.seeded[k].members) shared += in_best[j];
    if (2 * shared > out.seeded[k].members.size()) continue;
    if (out.seeded[k].Beats(out.competitor)) out.competitor = out.seeded[k];
  }
  out.acceptance = AcceptFrame(out.best.members.size(), out.best.independent,
                               out.competitor.members.size(), rules, true,
                               out.competitor.independent);
  return out;
}

double DriftGateSquaredResidual(const Measurement& m, const Pose3& T_from, const Pose3& T_to,
                                const PoseOdometry& from, const PoseOdometry& to,
                                const FrameDriftModel& drift) {
  double s, lever;
  if (m.IsInterRobot()) {
    s = from.path_length_m + to.path_length_m;
    lever = std::max(from.t_local.norm(), to.t_local.norm());
  } else {
    s = std::abs(from.path_length_m - to.path_length_m);
    lever = (from.t_local - to.t_local).norm();
  }
  const double sigma_r = drift.SigmaRotation(s);
  const double sigma_t = drift.SigmaTranslation(s, lever);
  const Eigen::LLT<Matrix6d> info_llt(m.information);  // fails unless positive definite
  if (info_llt.info() != Eigen::Success) return -1.0;
  Matrix6d cov = info_llt.solve(Matrix6d::Identity());
  cov.topLeftCorner<3, 3>() += sigma_t * sigma_t * Eigen::Matrix3d::Identity();
  cov.bottomRightCorner<3, 3>() += sigma_r * sigma_r * Eigen::Matrix3d::Identity();
  const Eigen::LLT<Matrix6d> cov_llt(0.5 * (cov + cov.transpose()));
  if (cov_llt.info() != Eigen::Success) return -1.0;
  const Vector6d e = Between(m.T_from_to, T_from.Inverse() * T_to);
  const double r2 = e.dot(cov_llt.solve(e));
  return std::isfinite(r2) ? r2 : -1.0;
}

}  // namespace chorus
