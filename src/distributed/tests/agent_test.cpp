#include <gtest/gtest.h>

#include "chorus/distributed/agent.h"
#include "chorus/distributed/driver.h"
#include "chorus/distributed/team.h"
#include "chorus/geometry/random.h"
#include "chorus/solver/pose_graph_solver.h"
#include "local_problem.h"
#include "team_fixture.h"

namespace chorus::distributed {
namespace {

struct Team {
  std::vector<Agent> agents;
  std::vector<Agent*> ptrs() {
    std::vector<Agent*> p;
    for (Agent& a : agents) p.push_back(&a);
    return p;
  }
  std::vector<const Agent*> cptrs() const {
    std::vector<const Agent*> p;
    for (const Agent& a : agents) p.push_back(&a);
    return p;
  }
};

Team MakeTeam(const PoseGraph& graph, const BackendOptions& options, bool local_frames) {
  Team team;
  for (auto& [robot, g] : PerRobotGraphs(graph)) {
    PoseGraph local = g;
    if (local_frames && robot != RobotId(0)) {
      EXPECT_TRUE(ToOdometryFrame(&local, robot).ok());
    }
    Agent a(robot, options);
    EXPECT_TRUE(a.SetGraph(local, !local_frames).ok());
    team.agents.push_back(std::move(a));
  }
  return team;
}

double MaxPositionError(const PoseGraph& a, const PoseGraph& b) {
  double e = 0.0;
  for (const auto& [id, node] : a.poses)
    e = std::max(e, (node.T_world_body.t - b.pose(id).t).norm());
  return e;
}

// The fixture's odometry turns by 0.01 rad (1 sigma) at every 1 m step, a random walk of 0.095
// rad over 90 m: far more than the default drift model (0.029 rad at 90 m). Tests that compare
// the drift-gated distributed GNC with the centralized one give the back-end a model that
// covers it (3 sigma at 90 m: 0.28 rad).
void FixtureDrift(BackendOptions* o) { o->frame_init.rotation_drift_rad_per_m = 8e-4; }

SolverOptions CentralOptions(RobustKernel robust) {
  SolverOptions o;
  o.init = InitMethod::kGraph;
  o.robust = robust;
  return o;
}

TEST(Agent, LeastSquaresMatchesCentralized) {
  const auto tp = testing::MakeTeamProblem(3, 1.5, 0.0, 1);
  BackendOptions options;
  options.robust = RobustKernel::kNone;
  Team team = MakeTeam(tp.graph, options, false);
  InMemoryDriver driver(team.ptrs());
  driver.RunUntilQuiet(60.0);
  const auto central = SolvePoseGraph(tp.graph, CentralOptions(RobustKernel::kNone));
  ASSERT_TRUE(central.ok());
  const PoseGraph est = TeamEstimate(tp.graph, team.cptrs());
  ASSERT_FALSE(team.agents[0].led_rounds().empty());
  const RoundSummary& r = team.agents[0].led_rounds().front();
  // The same minimum: equal cost (both stop at a small relative decrease), close poses.
  EXPECT_NEAR(r.final_cost, central->summary.final_cost, 1e-4 * central->summary.final_cost);
  EXPECT_LT(MaxPositionError(est, central->graph), 0.05);
  EXPECT_EQ(r.members.size(), 3u);
  EXPECT_EQ(r.stop_reason, RoundStopReason::kConverged);
  EXPECT_LE(r.iterations, 10);
  EXPECT_GT(driver.traffic().bytes, 0u);
}

TEST(Agent, RobustMatchesCentralizedGnc) {
  const auto tp = testing::MakeTeamProblem(3, 1.5, 0.4, 2);
  BackendOptions options;
  FixtureDrift(&options);
  Team team = MakeTeam(tp.graph, options, false);
  InMemoryDriver driver(team.ptrs());
  driver.RunUntilQuiet(120.0);
  const auto central = SolvePoseGraph(tp.graph, CentralOptions(RobustKernel::kTls));
  ASSERT_TRUE(central.ok());
  const PoseGraph est = TeamEstimate(tp.graph, team.cptrs());
  EXPECT_LT(MaxPositionError(est, central->graph), 0.02);
  size_t same = 0, candidates = 0;
  for (size_t k = 0; k < est.measurements.size(); ++k) {
    if (est.measurements[k].known_inlier) continue;
    ++candidates;
    same += (est.measurements[k].weight > 0.5) == central->inliers[k];
  }
  EXPECT_EQ(same, candidates);
  // Every injected outlier rejected.
  for (size_t k : tp.outliers) EXPECT_LT(est.measurements[k].weight, 0.5) << k;
  // Both robots of an inter-robot loop closure hold the owner's weight.
  size_t checked = 0;
  for (const Agent& a : team.agents) {
    const std::vector<EdgeKey> keys = EdgeKeys(a.graph());
    for (size_t k = 0; k < keys.size(); ++k) {
      const Measurement& m = a.graph().measurements[k];
      if (!m.IsInterRobot() || m.known_inlier) continue;
      const Agent& owner = team.agents[std::min(m.from.robot, m.to.robot).value()];
      const std::vector<EdgeKey> owner_keys = EdgeKeys(owner.graph());
      const auto it = std::find(owner_keys.begin(), owner_keys.end(), keys[k]);
      ASSERT_NE(it, owner_keys.end());
      EXPECT_EQ(owner.graph().measurements[it - owner_keys.begin()].weight, m.weight);
      ++checked;
    }
  }
  EXPECT_GT(checked, 0u);
}

TEST(Agent, FrameInitializationThenOptimization) {
  const auto tp = testing::MakeTeamProblem(3, 1.5, 0.2, 3);
  BackendOptions options;
  Team team = MakeTeam(tp.graph, options, true);
  EXPECT_FALSE(team.agents[1].in_global_frame());
  InMemoryDriver driver(team.ptrs());
  driver.RunUntilQuiet(120.0);
  for (const Agent& a : team.agents) EXPECT_TRUE(a.in_global_frame()) << a.id().value();
  const PoseGraph est = TeamEstimate(tp.graph, team.cptrs());
  EXPECT_LT(MaxPositionError(est, tp.truth), 1.0);
  for (size_t k : tp.outliers) EXPECT_LT(est.measurements[k].weight, 0.5) << k;
}

// From the robots' own odometry frames, stage 1 and the drift-gated distributed GNC reproduce
// the centralized robust initialization + GNC exactly when the centralized GNC runs the same
// schedule (no chordal relaxation steps, which the distributed solver cannot take).
TEST(Agent, FromOdometryFramesMatchesCentralizedRobustInit) {
  const auto tp = testing::MakeTeamProblem(3, 1.5, 0.4, 4);
  TeamRunOptions run;
  auto result = RunTeam(tp.graph, run);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  ASSERT_TRUE(result->not_in_global_frame.empty());
  // One cluster at once: the leader waited for the others to join the global frame.
  ASSERT_FALSE(result->rounds.empty());
  EXPECT_EQ(result->rounds.front().members.size(), 3u);
  SolverOptions central;
  central.init = InitMethod::kRobust;
  central.gnc.chordal_each_step = false;
  central.gnc.final_chordal_restart = false;
  const auto c = SolvePoseGraph(tp.graph, central);
  ASSERT_TRUE(c.ok());
  size_t same = 0, candidates = 0;
  for (size_t k = 0; k < tp.graph.measurements.size(); ++k) {
    if (tp.graph.measurements[k].known_inlier) continue;
    ++candidates;
    same += (result->estimate.measurements[k].weight > 0.5) == c->inliers[k];
  }
  EXPECT_EQ(same, candidates);
  EXPECT_LT(MaxPositionError(result->estimate, c->graph), 0.02);
  for (size_t k : tp.outliers) EXPECT_LT(result->estimate.measurements[k].weight, 0.5) << k;
}

TEST(Agent, LostMemberEndsRoundAndRejoins) {
  const auto tp = testing::MakeTeamProblem(3, 1.5, 0.3, 4);
  BackendOptions options;
  FixtureDrift(&options);
  options.peer_timeout_s = 2.0;
  Team team = MakeTeam(tp.graph, options, false);
  InMemoryDriver driver(team.ptrs(), {0.05, 0.02, true});
  // Robot 2 hangs as soon as the first round starts.
  driver.Run(30.0, [&](double) { return team.agents[2].in_round(); });
  ASSERT_TRUE(team.agents[2].in_round());
  driver.SetResponsive(RobotId(2), false);
  driver.Run(10.0);
  ASSERT_FALSE(team.agents[0].led_rounds().empty());
  EXPECT_EQ(team.agents[0].led_rounds().front().stop_reason, RoundStopReason::kPeerLost);
  EXPECT_FALSE(team.agents[0].in_round() && team.agents[1].in_round() &&
               driver.now() - team.agents[0].led_rounds().back().end_s > 8.0);
  // It comes back: the next rounds include it again and converge.
  driver.SetResponsive(RobotId(2), true);
  driver.RunUntilQuiet(120.0);
  const RoundSummary& last = team.agents[0].led_rounds().back();
  EXPECT_EQ(last.members.size(), 3u);
  EXPECT_EQ(last.stop_reason, RoundStopReason::kConverged);
  const auto central = SolvePoseGraph(tp.graph, CentralOptions(RobustKernel::kTls));
  ASSERT_TRUE(central.ok());
  EXPECT_LT(MaxPositionError(TeamEstimate(tp.graph, team.cptrs()), central->graph), 0.05);
}

// With initial_least_squares off (the default) a round makes no least-squares attempt before
// GNC; when every loop closure's residual is within the noise bound GNC has nothing to judge,
// and the round still solves the estimate (it used to end at once, unsolved). The team starts
// at the least-squares solution with every pose but the gauge's (robot 0's first) moved by
// about 2 cm and 0.1 degrees.
TEST(Agent, ARoundWithEveryResidualWithinTheBoundSolvesTheEstimate) {
  const auto tp = testing::MakeTeamProblem(3, 1.5, 0.0, 6);
  const auto central = SolvePoseGraph(tp.graph, CentralOptions(RobustKernel::kNone));
  ASSERT_TRUE(central.ok());
  PoseGraph start = central->graph;
  std::mt19937_64 rng(7);
  for (auto& [id, node] : start.poses)
    if (id != GlobalPoseId(0, 0)) node.T_world_body = PerturbPose(node.T_world_body, rng, 0.02, 0.002);
  ASSERT_GT(MaxPositionError(start, central->graph), 0.04);
  Team team = MakeTeam(start, BackendOptions{}, false);
  InMemoryDriver driver(team.ptrs());
  driver.RunUntilQuiet(60.0);
  ASSERT_FALSE(team.agents[0].led_rounds().empty());
  const RoundSummary& r = team.agents[0].led_rounds().front();
  ASSERT_EQ(r.members.size(), 3u);
  ASSERT_GT(r.candidates, 0u);
  ASSERT_EQ(r.gnc_iterations, 0);  // every residual within the bound: no GNC
  EXPECT_EQ(r.stop_reason, RoundStopReason::kConverged);
  EXPECT_GT(r.lm_iterations, 0);
  EXPECT_LT(r.final_cost, 0.9 * r.initial_cost);
  EXPECT_NEAR(r.final_cost, central->summary.final_cost, 1e-3 * central->summary.final_cost);
  EXPECT_LT(MaxPositionError(TeamEstimate(start, team.cptrs()), central->graph), 0.02);
}

// Three robots on 1.5 laps with restart rounds every 5 s (peers lost after 2 s), run until the
// team is quiet.
struct SolvedRestartTeam {
  testing::TeamProblem tp = testing::MakeTeamProblem(3, 1.5, 0.0, 5);
  BackendOptions options = [] {
    BackendOptions o;
    o.peer_timeout_s = 2.0;
    o.restart_period_s = 5.0;
    return o;
  }();
  Team team = MakeTeam(tp.graph, options, false);
  InMemoryDriver driver{team.ptrs(), {0.05, 0.02, true}};
  SolvedRestartTeam() { driver.RunUntilQuiet(120.0); }
};

TEST(Agent, ACutShortRestartRoundPutsBackTheEstimateItReplaced) {
  SolvedRestartTeam solved;
  const testing::TeamProblem& tp = solved.tp;
  Team& team = solved.team;
  InMemoryDriver& driver = solved.driver;
  ASSERT_FALSE(team.agents[0].led_rounds().empty());
  // Robot 1's optimized estimate differs from where its odometry put it (the initial guess).
  const PoseGraph before = team.agents[1].graph();
  double bent = 0.0;
  for (const auto& [id, node] : before.poses)
    bent = std::max(bent, (node.T_world_body.t - tp.graph.pose(id).t).norm());
  ASSERT_GT(bent, 1e-3);
  // New evidence (a loop closure of robot 1's) starts a round more than a restart period later:
  // a restart round, which solves from robot 1's odometry; until it ends, robot 1's estimate
  // (what its outputs and snapshots show) is still the one it had...
  driver.Run(6.0);
  Measurement loop;
  loop.from = GlobalPoseId(1, 0);
  loop.to = GlobalPoseId(1, 60);
  loop.T_from_to = tp.truth.pose(loop.from).Inverse() * tp.truth.pose(loop.to);
  loop.information = Matrix6d::Identity() * 100.0;
  ASSERT_TRUE(team.agents[1].AddMeasurement(loop).ok());
  driver.Run(30.0, [&](double) { return team.agents[1].in_round(); });
  ASSERT_TRUE(team.agents[1].in_round());
  EXPECT_TRUE(team.agents[1].in_restart_round());
  for (const auto& [id, node] : team.agents[1].graph().poses)
    EXPECT_LT((node.T_world_body.t - before.pose(id).t).norm(), 1e-9) << id.ToString();
  // ...and robot 2 hangs: the round is cut short and robot 1 keeps the estimate it had (without
  // the put-back, the odometry the round started from).
  const size_t led = team.agents[0].led_rounds().size();
  driver.SetResponsive(RobotId(2), false);
  driver.Run(10.0, [&](double) { return !team.agents[1].in_round(); });
  ASSERT_FALSE(team.agents[1].in_round());
  for (const auto& [id, node] : team.agents[1].graph().poses)
    EXPECT_LT((node.T_world_body.t - before.pose(id).t).norm(), 1e-9) << id.ToString();
  driver.Run(10.0, [&](double) { return team.agents[0].led_rounds().size() > led; });
  ASSERT_GT(team.agents[0].led_rounds().size(), led);
  EXPECT_EQ(team.agents[0].led_rounds()[led].stop_reason, RoundStopReason::kPeerLost);
}

// A restart round solves from the stage 1 estimate, so it needs the whole frame: a robot that is
// reachable but late to answer (a busy process, or a leader busy with the last round) still
// counts. Robot 0 alone restarting from its odometry overwrote the team's solve of a
// paper-size tunnels run (8.1 m RMS on robot 0 after the whole team had reached Cent's cost).
TEST(Agent, ARestartRoundWaitsForReachablePeersThatAreLate) {
  SolvedRestartTeam solved;
  const BackendOptions& options = solved.options;
  Team& team = solved.team;
  InMemoryDriver& driver = solved.driver;
  ASSERT_FALSE(team.agents[0].led_rounds().empty());
  ASSERT_EQ(team.agents[0].led_rounds().back().members.size(), 3u);
  const double team_cost = team.agents[0].led_rounds().back().final_cost;
  const PoseGraph before = team.agents[0].graph();
  // Robots 1 and 2 hang (still reachable) for longer than a restart period, and robot 0 gets
  // new evidence: it leads a round alone, which must continue from the team's solve.
  driver.SetResponsive(RobotId(1), false);
  driver.SetResponsive(RobotId(2), false);
  driver.Run(3.0 * options.restart_period_s);
  const size_t led = team.agents[0].led_rounds().size();
  Measurement loop;
  loop.from = GlobalPoseId(0, 0);
  loop.to = GlobalPoseId(0, 60);
  loop.T_from_to = before.pose(loop.from).Inverse() * before.pose(loop.to);
  loop.information = Matrix6d::Identity() * 100.0;
  ASSERT_TRUE(team.agents[0].AddMeasurement(loop).ok());
  driver.Run(10.0, [&](double) { return team.agents[0].led_rounds().size() > led; });
  ASSERT_GT(team.agents[0].led_rounds().size(), led);
  EXPECT_EQ(team.agents[0].led_rounds()[led].members.size(), 1u);
  // The loop closure agrees with the team's estimate: a round from it starts at no more than
  // the team's final cost; a restart round from robot 0's odometry starts far above it.
  EXPECT_LE(team.agents[0].led_rounds()[led].initial_cost, team_cost);
}

TEST(Agent, RejectsForeignGraph) {
  Agent a(RobotId(1), BackendOptions{});
  PoseGraph g;
  g.poses[GlobalPoseId(2, 0)] = {};
  EXPECT_FALSE(a.SetGraph(g, false).ok());
  Measurement m;
  m.from = GlobalPoseId(3, 0);
  m.to = GlobalPoseId(4, 0);
  EXPECT_FALSE(a.AddMeasurement(m).ok());
}

}  // namespace
}  // namespace chorus::distributed
