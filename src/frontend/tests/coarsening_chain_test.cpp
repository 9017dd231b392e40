// Composed odometry chains (coarsening.h): closed forms for straight chains, Monte Carlo checks of
// the first-order covariance, the coarse odometry edges and mapped measurements, bad input.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "chorus/frontend/coarsening.h"
#include "chorus/geometry/random.h"

namespace chorus::frontend {
namespace {

Matrix6d DiagInformation(double sigma_t, double sigma_r) {
  Matrix6d info = Matrix6d::Zero();
  info.diagonal().head<3>().setConstant(1.0 / (sigma_t * sigma_t));
  info.diagonal().tail<3>().setConstant(1.0 / (sigma_r * sigma_r));
  return info;
}

// Draws xi ~ N(0, covariance).
Vector6d Sample(const Matrix6d& covariance, std::mt19937_64& rng) {
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(covariance);
  std::normal_distribution<double> n(0, 1);
  Vector6d z;
  for (int k = 0; k < 6; ++k) z[k] = n(rng) * std::sqrt(std::max(0.0, es.eigenvalues()[k]));
  return es.eigenvectors() * z;
}

// max |W - I| with W = L^-1 C L^-T, L L^T = predicted: how far a sample covariance is from the
// prediction, in units of the prediction.
double WhitenedError(const Matrix6d& predicted, const Matrix6d& sample) {
  Eigen::LLT<Matrix6d> llt(predicted);
  const Matrix6d Li = llt.matrixL().solve(Matrix6d::Identity());
  return (Li * sample * Li.transpose() - Matrix6d::Identity()).cwiseAbs().maxCoeff();
}

TEST(CoarseningChain, StraightChainMatchesClosedForm) {
  const double l = 0.2, st = 0.002, sr = 0.001;
  const OdometryStep step{Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(l, 0, 0)),
                          DiagInformation(st, sr)};
  for (int n : {1, 2, 5, 10, 40}) {
    Result<ChainedPose> c = ComposeChain(std::vector<OdometryStep>(n, step));
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_EQ(c->steps, static_cast<size_t>(n));
    EXPECT_NEAR(c->T.t.x(), n * l, 1e-12);
    const Matrix6d& C = c->covariance;
    // Along the path only the translation noise adds up: N sigma_t^2.
    EXPECT_NEAR(C(0, 0), n * st * st, 1e-15) << n;
    // Across it, each step's rotation noise swings the j remaining steps: + sr^2 l^2 sum j^2.
    const double sum_j2 = (n - 1.0) * n * (2.0 * n - 1.0) / 6.0;
    const double sum_j = (n - 1.0) * n / 2.0;
    EXPECT_NEAR(C(1, 1), n * st * st + sr * sr * l * l * sum_j2, 1e-12) << n;
    EXPECT_NEAR(C(2, 2), n * st * st + sr * sr * l * l * sum_j2, 1e-12) << n;
    // Rotations add up; the cross terms tie y to yaw and z to pitch (opposite signs).
    EXPECT_NEAR(C(5, 5), n * sr * sr, 1e-15);
    EXPECT_NEAR(std::abs(C(1, 5)), sr * sr * l * sum_j, 1e-12) << n;
    EXPECT_NEAR(std::abs(C(2, 4)), sr * sr * l * sum_j, 1e-12) << n;
    if (n > 1) {
      EXPECT_LT(C(1, 5) * C(2, 4), 0.0);
    }
    EXPECT_NEAR(C(0, 5), 0.0, 1e-15);
  }
}

TEST(CoarseningChain, OneStepChainIsTheStepsInformation) {
  std::mt19937_64 rng(3);
  Matrix6d A = Matrix6d::Random();
  const OdometryStep step{RandomPose(rng, 1.0), A * A.transpose() + 10 * Matrix6d::Identity()};
  Result<ChainedPose> c = ComposeChain({step});
  ASSERT_TRUE(c.ok());
  Result<Matrix6d> info = ChainInformation(*c);
  ASSERT_TRUE(info.ok());
  EXPECT_LT((*info - step.information).cwiseAbs().maxCoeff(),
            1e-9 * step.information.cwiseAbs().maxCoeff());
  EXPECT_LT(Between(c->T, step.T_from_to).norm(), 1e-12);
}

TEST(CoarseningChain, MatchesMonteCarlo) {
  // Ten 0.2 m steps of a curving, climbing path; 1 cm / 0.01 rad per step, with correlations.
  std::mt19937_64 rng(42);
  std::vector<OdometryStep> steps;
  for (int k = 0; k < 10; ++k) {
    Vector6d xi;
    xi << 0.2, 0.02 * k, 0.01, 0.02, -0.01, 0.05 + 0.01 * k;
    Matrix6d cov = DiagInformation(1.0 / 0.01, 1.0 / 0.01);  // diag sigma^2 = 1e-4
    cov(0, 5) = cov(5, 0) = 0.3e-4;
    steps.push_back({Pose3::Exp(xi), cov.inverse()});
  }
  Result<ChainedPose> c = ComposeChain(steps);
  ASSERT_TRUE(c.ok());
  const int samples = 20000;
  Matrix6d sum = Matrix6d::Zero();
  for (int s = 0; s < samples; ++s) {
    Pose3 T;
    for (const OdometryStep& st : steps)
      T = T * st.T_from_to * Pose3::Exp(Sample(st.information.inverse(), rng));
    const Vector6d e = Between(c->T, T);
    sum += e * e.transpose();
  }
  // Sampling error of a variance is ~sqrt(2 / 20000) = 1%; first-order error at 0.01 rad ~1%.
  EXPECT_LT(WhitenedError(c->covariance, sum / samples), 0.05);
}

TEST(CoarseningChain, MappedMeasurementMatchesMonteCarlo) {
  std::mt19937_64 rng(7);
  CoarseAnchor from, to;
  from.node = GlobalPoseId(RobotId(0), PoseId(3));
  to.node = GlobalPoseId(RobotId(1), PoseId(5));
  from.T_node_keyframe = RandomPose(rng, 2.0);
  to.T_node_keyframe = RandomPose(rng, 2.0);
  Measurement m;
  m.from = GlobalPoseId(RobotId(0), PoseId(40));
  m.to = GlobalPoseId(RobotId(1), PoseId(61));
  m.T_from_to = RandomPose(rng, 3.0);
  m.information = DiagInformation(0.02, 0.01);
  const Matrix6d cov_x = DiagInformation(1 / 0.01, 1 / 0.005);
  Matrix6d cov_y = DiagInformation(1 / 0.015, 1 / 0.004);
  cov_y(1, 5) = cov_y(5, 1) = 0.2 * 0.015 * 0.004;
  Result<Measurement> c = MapMeasurement(m, from, cov_x, to, cov_y);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->from, from.node);
  EXPECT_EQ(c->to, to.node);
  const Matrix6d cov_z = m.information.inverse();
  Matrix6d sum = Matrix6d::Zero();
  const int samples = 20000;
  for (int s = 0; s < samples; ++s) {
    const Pose3 X = from.T_node_keyframe * Pose3::Exp(Sample(cov_x, rng));
    const Pose3 Z = m.T_from_to * Pose3::Exp(Sample(cov_z, rng));
    const Pose3 Y = to.T_node_keyframe * Pose3::Exp(Sample(cov_y, rng));
    const Vector6d e = Between(c->T_from_to, X * Z * Y.Inverse());
    sum += e * e.transpose();
  }
  EXPECT_LT(WhitenedError(c->information.inverse(), sum / samples), 0.05);
  // Exact offsets: the rigid mapping.
  Result<Measurement> rigid = MapMeasurement(m, from, Matrix6d::Zero(), to, Matrix6d::Zero());
  ASSERT_TRUE(rigid.ok());
  const Matrix6d old = MapMeasurement(m, from, to).information;
  EXPECT_LT((rigid->information - old).cwiseAbs().maxCoeff(), 1e-6 * old.cwiseAbs().maxCoeff());
  // Uncertain offsets can only lower the information.
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(rigid->information - c->information);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-6 * old.cwiseAbs().maxCoeff());
}

TEST(CoarseningChain, CoarsenerEdgesAreTheComposedChains) {
  // A winding path with 0.2 m keyframes: nodes of ~11 keyframes at d = 2 m.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> turn(0, 0.05);
  std::vector<Pose3> T_odom{Pose3::Identity()};
  for (int k = 1; k < 60; ++k)
    T_odom.push_back(T_odom.back() * Pose3::FromXYYaw(0.2, 0, turn(rng)));
  auto model = [](const Pose3& T) {
    return DiagInformation(0.001 + 0.01 * T.t.norm(), 1e-3 + 0.01 * RotationAngle(T.R()));
  };
  const StepSource source = [&](PoseId, PoseId, const Pose3& T) -> Result<OdometryStep> {
    return OdometryStep{T, model(T)};
  };
  CoarseningOptions o;
  Coarsener chain(RobotId(2), o);
  o.information = CoarseInformation::kCrossingStep;
  Coarsener crossing(RobotId(2), o);
  for (size_t k = 0; k < T_odom.size(); ++k) {
    ASSERT_TRUE(chain.Add(PoseId(k), T_odom[k]).ok());
    ASSERT_TRUE(crossing.Add(PoseId(k), T_odom[k]).ok());
  }
  ASSERT_GE(chain.num_nodes(), 5u);
  for (size_t n = 1; n < chain.num_nodes(); ++n) {
    const uint64_t a = chain.node_anchor_keyframes()[n - 1].value();
    const uint64_t b = chain.node_anchor_keyframes()[n].value();
    std::vector<OdometryStep> steps;
    for (uint64_t k = a; k < b; ++k) {
      const Pose3 S = T_odom[k].Inverse() * T_odom[k + 1];
      steps.push_back({S, model(S)});
    }
    Result<ChainedPose> expected = ComposeChain(steps);
    ASSERT_TRUE(expected.ok());
    Result<Measurement> e = chain.NodeOdometry(n, source);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    EXPECT_EQ(e->from, GlobalPoseId(RobotId(2), PoseId(n - 1)));
    EXPECT_EQ(e->to, GlobalPoseId(RobotId(2), PoseId(n)));
    EXPECT_TRUE(e->IsOdometry());
    EXPECT_LT(Between(e->T_from_to, T_odom[a].Inverse() * T_odom[b]).norm(), 1e-9);
    const Matrix6d info = expected->covariance.inverse();
    EXPECT_LT((e->information - info).cwiseAbs().maxCoeff(), 1e-6 * info.cwiseAbs().maxCoeff());
    // The previous model: the crossing step's own information, ~(b - a) times too confident.
    Result<Measurement> old = crossing.NodeOdometry(n, source);
    ASSERT_TRUE(old.ok());
    EXPECT_LT(Between(old->T_from_to, e->T_from_to).norm(), 1e-9);
    EXPECT_LT((old->information - steps.back().information).cwiseAbs().maxCoeff(),
              1e-6 * steps.back().information.cwiseAbs().maxCoeff());
    EXPECT_GT(old->information(0, 0), 3.0 * e->information(0, 0));
    // Within-node chain of the node's last keyframe: all its steps but the crossing one.
    Result<ChainedPose> in = chain.ChainInNode(PoseId(b - 1), source);
    ASSERT_TRUE(in.ok());
    EXPECT_EQ(in->steps, b - 1 - a);
    EXPECT_LT(Between(in->T, chain.Find(PoseId(b - 1))->T_node_keyframe).norm(), 1e-9);
    Result<ChainedPose> none = chain.ChainInNode(PoseId(b), source);
    ASSERT_TRUE(none.ok());
    EXPECT_EQ(none->steps, 0u);
    EXPECT_EQ(crossing.ChainInNode(PoseId(b - 1), source)->steps, 0u);
  }
  EXPECT_FALSE(chain.NodeOdometry(0, source).ok());
  EXPECT_FALSE(chain.NodeOdometry(chain.num_nodes(), source).ok());
  EXPECT_FALSE(chain.ChainInNode(PoseId(1000), source).ok());
  // A source that fails, or gives a bad step, fails the edge with the keyframes named.
  const StepSource nan_source = [](PoseId, PoseId, const Pose3& T) -> Result<OdometryStep> {
    Matrix6d info = Matrix6d::Identity();
    info(2, 2) = std::nan("");
    return OdometryStep{T, info};
  };
  Result<Measurement> bad = chain.NodeOdometry(1, nan_source);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("keyframes"), std::string::npos) << bad.status().message();
}

// chi2 of a coarse measurement at the true node poses.
double Chi2AtTruth(const Measurement& m, const std::map<GlobalPoseId, Pose3>& truth) {
  const Vector6d r = Between(m.T_from_to, truth.at(m.from).Inverse() * truth.at(m.to));
  return r.dot(m.information * r);
}

TEST(CoarseningChain, BatchCoarseGraphIsConsistentWithTheNoise) {
  // A noisy keyframe graph (0.2 m steps, odometry drawn from its information) and loop
  // closures of the robot's second lap: at the true poses the coarse measurements' chi2 should
  // average ~6 (their dof) with composed chains, and far more with the crossing step.
  std::mt19937_64 rng(42);
  std::normal_distribution<double> turn(0, 0.04);
  const Matrix6d step_info = DiagInformation(0.003, 0.002);
  const Matrix6d lc_info = DiagInformation(0.01, 0.004);
  std::vector<Pose3> truth{Pose3::Identity()};
  const int n = 600;
  for (int k = 1; k < n; ++k) {
    const double yaw = (k % 300) < 150 ? 2 * M_PI / 150 : 0.0;  // loop of ~30 m, straight
    truth.push_back(truth.back() * Pose3::FromXYYaw(0.2, 0, yaw + turn(rng)));
  }
  PoseGraph g;
  Pose3 odom = Pose3::Identity();
  for (int k = 0; k < n; ++k) {
    const GlobalPoseId id(RobotId(0), PoseId(k));
    if (k > 0) {
      Measurement m;
      m.from = GlobalPoseId(RobotId(0), PoseId(k - 1));
      m.to = id;
      m.T_from_to = truth[k - 1].Inverse() * truth[k] *
                    Pose3::Exp(Sample(step_info.inverse(), rng)).Inverse();
      m.information = step_info;
      m.known_inlier = true;
      g.measurements.push_back(m);
      odom = odom * m.T_from_to;
    }
    g.poses[id].T_world_body = odom;
  }
  for (int k = 300; k < n; k += 7) {  // second lap against the first
    Measurement m;
    m.from = GlobalPoseId(RobotId(0), PoseId(k - 300));
    m.to = GlobalPoseId(RobotId(0), PoseId(k));
    m.T_from_to =
        truth[k - 300].Inverse() * truth[k] * Pose3::Exp(Sample(lc_info.inverse(), rng)).Inverse();
    m.information = lc_info;
    g.measurements.push_back(m);
  }
  ASSERT_TRUE(g.Validate().ok());
  double mean_chain[2] = {0, 0}, mean_old[2] = {0, 0};  // [odometry, loop closures]
  for (CoarseInformation mode : {CoarseInformation::kChain, CoarseInformation::kCrossingStep}) {
    CoarseningOptions o;
    o.information = mode;
    Result<CoarseGraph> c = CoarsenGraph(g, o);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    ASSERT_TRUE(c->graph.Validate().ok());
    std::map<GlobalPoseId, Pose3> node_truth;
    for (const auto& [id, a] : c->anchors)
      if (a.T_node_keyframe.t.norm() == 0.0 && c->graph.HasPose(a.node))
        node_truth[a.node] = truth[id.pose.value()];
    ASSERT_EQ(node_truth.size(), c->graph.poses.size());
    double sum[2] = {0, 0};
    size_t count[2] = {0, 0};
    for (const Measurement& m : c->graph.measurements) {
      const int kind = m.IsOdometry() ? 0 : 1;
      sum[kind] += Chi2AtTruth(m, node_truth);
      ++count[kind];
    }
    ASSERT_EQ(count[0], c->summary.nodes - 1);
    ASSERT_GE(count[1], 30u);
    double* mean = mode == CoarseInformation::kChain ? mean_chain : mean_old;
    for (int kind : {0, 1}) mean[kind] = sum[kind] / count[kind];
  }
  // ~55 odometry edges and ~40 loop closures: the mean of chi2(6) has sd ~0.5.
  EXPECT_GT(mean_chain[0], 4.0);
  EXPECT_LT(mean_chain[0], 8.0);
  EXPECT_GT(mean_chain[1], 4.0);
  EXPECT_LT(mean_chain[1], 8.0);
  EXPECT_GT(mean_old[0], 30.0);
  EXPECT_GT(mean_old[1], 12.0);
  std::printf(
      "mean chi2 at truth (6 dof): chain odometry %.2f loop closures %.2f; crossing step "
      "odometry %.2f loop closures %.2f\n",
      mean_chain[0], mean_chain[1], mean_old[0], mean_old[1]);
}

TEST(CoarseningChain, BadInputIsAStatus) {
  ChainedPose c;
  OdometryStep nan_step{Pose3::Identity(), Matrix6d::Identity()};
  nan_step.T_from_to.t.y() = std::nan("");
  Status st = AppendStep(nan_step, &c, "step 7");
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("step 7"), std::string::npos);
  EXPECT_EQ(c.steps, 0u);
  OdometryStep singular{Pose3::Identity(), Matrix6d::Identity()};
  singular.information(4, 4) = 0;
  EXPECT_FALSE(AppendStep(singular, &c).ok());
  OdometryStep asymmetric{Pose3::Identity(), Matrix6d::Identity()};
  asymmetric.information(0, 1) = 0.5;
  EXPECT_FALSE(AppendStep(asymmetric, &c).ok());
  Result<ChainedPose> chain = ComposeChain({OdometryStep{}, singular});
  ASSERT_FALSE(chain.ok());
  EXPECT_NE(chain.status().message().find("chain step 1"), std::string::npos);
  EXPECT_FALSE(ChainInformation(ChainedPose{}).ok());  // no steps
  ChainedPose nan_cov;
  nan_cov.steps = 1;
  nan_cov.covariance = Matrix6d::Identity();
  nan_cov.covariance(0, 0) = std::nan("");
  EXPECT_FALSE(ChainInformation(nan_cov).ok());

  Measurement m;
  m.from = GlobalPoseId(RobotId(0), PoseId(1));
  m.to = GlobalPoseId(RobotId(0), PoseId(30));
  CoarseAnchor a, b;
  b.node = GlobalPoseId(RobotId(0), PoseId(2));
  Matrix6d negative = Matrix6d::Zero();
  negative(3, 3) = -1.0;
  Result<Measurement> r = MapMeasurement(m, a, Matrix6d::Zero(), b, negative);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("r0:p30"), std::string::npos) << r.status().message();
  Matrix6d nan = Matrix6d::Zero();
  nan(1, 1) = std::nan("");
  EXPECT_FALSE(MapMeasurement(m, a, nan, b, Matrix6d::Zero()).ok());
  m.information(0, 0) = -1;
  EXPECT_FALSE(MapMeasurement(m, a, Matrix6d::Zero(), b, Matrix6d::Zero()).ok());
  CoarseInformation parsed;
  EXPECT_TRUE(ParseCoarseInformation("crossing_step", &parsed));
  EXPECT_EQ(parsed, CoarseInformation::kCrossingStep);
  EXPECT_FALSE(ParseCoarseInformation("rigid", &parsed));
}

}  // namespace
}  // namespace chorus::frontend
