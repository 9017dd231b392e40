#pragma once
// Consensus over the candidate frame transforms of one robot (the hypotheses, their counting and
// acceptance rules), and the drift gate of loop closures against an initial estimate. Shared by
// the centralized robust initialization (InitMethod::kRobust) and the distributed back-end
// (stage 1, and the gate its GNC starts with), so that both pick and accept the same frames the
// same way; the rules exist only here.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/pose_graph.h"
#include "chorus/solver/frame_candidate.h"
#include "chorus/solver/pose_averaging.h"

namespace chorus {

// Candidate k of one robot: T_world_local implied by one inter-robot loop closure, with the own
// pose it involves (local frame), that pose's odometry path length from the robot's first pose
// and its index along the trajectory, and the candidate's information (frame_candidate.h; it
// weights the least-squares frame of a hypothesis).
struct ConsensusCandidate {
  Pose3 T_world_local;
  Pose3 T_local_mine;
  double path_length_m = 0.0;
  int64_t pose_index = 0;
  Matrix6d information = Matrix6d::Identity();
};

// The counting and acceptance rules of a frame hypothesis, shared by the distributed back-end's
// stage 1 (distributed::FrameInitOptions) and the centralized robust initialization
// (RobustInitOptions), which copy their fields into this; the defaults are theirs.
struct FrameHypothesisRules {
  // Accepted (FrameAcceptance::kIndependent) with at least this many independent members.
  int min_inliers = 3;
  // Members count as independent evidence only when their own poses are at least this many
  // poses *and* min_separation_m metres of odometry path apart (counted greedily along the
  // trajectory): the consecutive keyframes of one perceptual-aliasing event agree with each
  // other but are one piece of evidence. 0 disables either part.
  int min_separation_poses = 5;
  double min_separation_m = 10.0;
  // Single revisit (FrameAcceptance::kSingleRevisit): fewer independent members but at least
  // this many members, and the strongest competing hypothesis (a different frame) has at most
  // single_revisit_max_competitor_ratio of them. 0: off.
  int single_revisit_min_inliers = 4;
  double single_revisit_max_competitor_ratio = 0.25;
  // Independent acceptance also needs this many more independent members than the strongest
  // competing hypothesis (a different frame): near-equal rivals mean the evidence does not
  // decide yet (online, paper-size tunnels: robots accepted at 8 against 8, or 4 against 3,
  // were among those placed tens of metres off). 0: off, the default: with 2, the paper-size
  // tunnels seed-1 Distance run still placed one robot 73 m off (accepted at 12 against 10), and
  // small teams wait for evidence they never get (6 distributed tests' missions); not tuned yet.
  int min_independent_margin = 0;
};

// Members of `set` (indices into `candidates`) that count as independent under `rules`.
size_t IndependentCount(const std::vector<size_t>& set,
                        const std::vector<ConsensusCandidate>& candidates,
                        const FrameHypothesisRules& rules);

// Candidates j and k agree when k's frame maps the own pose of j to where j's frame does, within
// 3 sigma of `drift` in translation and rotation over the path between their two poses plus the
// distance between the two places (for the neighbours' own drift). The rotation error of a frame
// moves j's pose by that angle times the distance between the two own poses (in the robot's
// odometry frame), so that distance is the translation test's lever, not the path. With the path
// as the lever the tolerance grew with its square (3 sigma: 20 m at 100 m of path, 210 m at 500 m;
// the simulated odometry's 99th percentile error is 19 m over 400-800 m) and candidates at
// far-apart places agreed with almost any frame: look-alike places of different aliasing groups
// agreed 33 % of the time, against 2.4 % now (simulated tunnels, robot 3 of seed 3).
bool CandidatesAgree(const ConsensusCandidate& k, const ConsensusCandidate& j,
                     const FrameDriftModel& drift);

// A set of candidates (indices) and how many of them are independent.
struct FrameHypothesis {
  std::vector<size_t> members;
  size_t independent = 0;
  // More independent members, then more members.
  bool Beats(const FrameHypothesis& other) const {
    return independent > other.independent ||
           (independent == other.independent && members.size() > other.members.size());
  }
};

// How a frame was (or would be) accepted.
enum class FrameAcceptance {
  kRejected,       // not enough evidence
  kIndependent,    // >= min_inliers independent members (the paper's rule)
  kSingleRevisit,  // one strong revisit that no competing hypothesis comes close to
};
const char* ToString(FrameAcceptance a);  // "rejected", "independent", "single_revisit"

// The rules applied to a best hypothesis with `inliers` members, `independent` of them
// independent, and a competitor with `competitor_inliers` members, `competitor_independent` of
// them independent. `single_revisit`: whether the single-revisit rule applies at all
// (FrameAlignment::kConsensus; kAveraging has no competitor).
FrameAcceptance AcceptFrame(size_t inliers, size_t independent, size_t competitor_inliers,
                            const FrameHypothesisRules& rules, bool single_revisit,
                            size_t competitor_independent = 0);

// At most this many candidates seed a hypothesis (each seed is tested against every candidate).
// A whole tunnels mission gives a robot up to ~2700 candidates, and seeding every one of them
// made a team alignment of 8 robots take seconds; a frame with fewer than a few hundredths of
// the candidates as members has only few independent ones.
constexpr size_t kMaxFrameSeeds = 256;

// FrameAlignment::kConsensus over the candidates of one robot.
struct FrameConsensus {
  // The hypothesis each seed (every candidate, or kMaxFrameSeeds of them) seeds: the candidates
  // that agree with it; per candidate, empty for those that seed none.
  std::vector<FrameHypothesis> seeded;
  FrameHypothesis best;  // the seeded one that beats the others (the first among equals)
  Pose3 T_world_local;   // least-squares average of the best's members (their information)
  // The strongest hypothesis whose seed the best frame does not explain and that shares at most
  // half its members with the best (not the same evidence seen from a slightly different frame).
  FrameHypothesis competitor;
  FrameAcceptance acceptance = FrameAcceptance::kRejected;
};

// Every candidate seeds a hypothesis (at most kMaxFrameSeeds of them, spread over the candidates
// in the order of their own poses); the best is averaged (AveragePoses with `averaging` and no
// robust kernel), its competitor found and the rules applied. Errors: no candidates, or the
// averaging failed (non-finite pose or information that is not positive definite).
Result<FrameConsensus> EvaluateFrameHypotheses(const std::vector<ConsensusCandidate>& candidates,
                                               const FrameDriftModel& drift,
                                               const FrameHypothesisRules& rules,
                                               const PoseAveragingOptions& averaging = {});

// Odometry facts about a pose that the drift gate needs: the path length from its robot's first
// pose, and its position in its robot's odometry frame.
struct PoseOdometry {
  double path_length_m = 0.0;
  Eigen::Vector3d t_local = Eigen::Vector3d::Zero();
};

// r^T Sigma^-1 r of measurement m against the estimate (T_from, T_to), where Sigma is the
// measurement's covariance plus the odometry drift between the two poses: for an inter-robot
// loop closure the drift of both robots from their first poses (s = sum of path lengths, lever =
// the larger distance from an odometry origin), for an intra-robot one the drift along the path
// between them (lever: the distance between the two local positions). Returns
// a negative value when the information or the inflated covariance is not positive definite
// (nothing can be said: callers treat the measurement as consistent).
double DriftGateSquaredResidual(const Measurement& m, const Pose3& T_from, const Pose3& T_to,
                                const PoseOdometry& from, const PoseOdometry& to,
                                const FrameDriftModel& drift);

}  // namespace chorus
