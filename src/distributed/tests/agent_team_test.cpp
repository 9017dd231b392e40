// Stage 1 by team alignment (FrameInitOptions::team) on one agent: evidence about robots it never
// met aligns it, it relays what it holds, and it drops hostile evidence; restart rounds and the
// support check after them (the round tests are in agent_rounds_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "chorus/distributed/agent.h"
#include "chorus/distributed/driver.h"
#include "chorus/distributed/team.h"
#include "chorus/solver/joined_robots.h"
#include "chorus/solver/team_frames.h"
#include "chorus/solver/team_solve.h"
#include "corridor_fixture.h"

namespace chorus::distributed {
namespace {

using corridor::At;
using corridor::Information;

BackendOptions Team() {
  BackendOptions o;
  o.frame_init.team = true;
  return o;
}

// One straight corridor along +x, one pose per metre: robot 0 over [0, 60) m, robot 1 over
// [30, 90) m, robot 2 over [60, 120) m; robots 1 and 2 start in odometry frames offset from
// the world. Exact loop closures join poses at the same place.
const Pose3 kWorldLocal[3] = {Pose3::Identity(), Pose3::FromXYYaw(30.0, 4.0, 0.3),
                              Pose3::FromXYYaw(60.0, -5.0, -0.6)};
constexpr double kStart[3] = {0.0, 30.0, 60.0};

Pose3 Local(uint32_t robot, uint64_t i) {
  return kWorldLocal[robot].Inverse() * At(kStart[robot] + double(i));
}

// Loop closures between robot a's pose i and robot b's pose j wherever they are at one place.
std::vector<Measurement> Loops(uint32_t a, uint32_t b) {
  std::vector<Measurement> out;
  for (uint64_t i = 0; i < 60; ++i) {
    const double x = kStart[a] + double(i);
    const double j = x - kStart[b];
    if (j < 0 || j >= 60) continue;
    Measurement m;
    m.from = GlobalPoseId(a, i);
    m.to = GlobalPoseId(b, uint64_t(j));
    m.T_from_to = At(x).Inverse() * At(x);
    m.information = Information();
    out.push_back(m);
  }
  return out;
}

FrameEvidenceMsg::Anchor AnchorOf(const GlobalPoseId& id) {
  return {id, Local(id.robot.value(), id.pose.value()), double(id.pose.value())};
}

// Robot 2: its odometry and its loop closures with robot 1.
PoseGraph RobotTwo() {
  PoseGraph g;
  for (uint64_t i = 0; i < 60; ++i) g.poses[GlobalPoseId(2, i)].T_world_body = Local(2, i);
  for (uint64_t i = 0; i + 1 < 60; ++i) {
    Measurement m;
    m.from = GlobalPoseId(2, i);
    m.to = GlobalPoseId(2, i + 1);
    m.T_from_to = Local(2, i).Inverse() * Local(2, i + 1);
    m.information = Information();
    m.known_inlier = true;
    g.measurements.push_back(m);
  }
  for (const Measurement& m : Loops(1, 2)) g.measurements.push_back(m);
  return g;
}

// What robot 1 knows and robot 2 does not: the loop closures between robots 0 and 1, and the
// odometry-frame poses of robots 0 and 1 that loop closures touch.
FrameEvidenceMsg FromRobotOne() {
  FrameEvidenceMsg e;
  e.robot = RobotId(1);
  e.loops = Loops(0, 1);
  for (const Measurement& m : e.loops) {
    e.anchors.push_back(AnchorOf(m.from));
    e.anchors.push_back(AnchorOf(m.to));
  }
  for (const Measurement& m : Loops(1, 2)) e.anchors.push_back(AnchorOf(m.from));
  return e;
}

// The three robots' poses in their odometry frames and their odometry (information
// `stiffness` times Information()).
PoseGraph CorridorOdometry(double stiffness) {
  PoseGraph team;
  for (uint32_t r = 0; r < 3; ++r) {
    for (uint64_t i = 0; i < 60; ++i) team.poses[GlobalPoseId(r, i)].T_world_body = Local(r, i);
    for (uint64_t i = 0; i + 1 < 60; ++i) {
      Measurement m;
      m.from = GlobalPoseId(r, i);
      m.to = GlobalPoseId(r, i + 1);
      m.T_from_to = Local(r, i).Inverse() * Local(r, i + 1);
      m.information = stiffness * Information();
      m.known_inlier = true;
      team.measurements.push_back(m);
    }
  }
  return team;
}

// One agent per robot of `team`, robot 0 in the global frame.
void MakeAgents(const PoseGraph& team, const BackendOptions& o, std::vector<Agent>* agents) {
  for (auto& [robot, g] : PerRobotGraphs(team)) {
    agents->emplace_back(robot, o);
    ASSERT_TRUE(agents->back().SetGraph(g, robot == RobotId(0)).ok());
  }
}

// The agents of `team` (team alignment, restart rounds every 5 s) on an in-memory driver.
void RestartTeam(const PoseGraph& team, std::vector<Agent>* agents,
                 std::unique_ptr<InMemoryDriver>* driver) {
  BackendOptions o = Team();
  o.restart_period_s = 5.0;
  ASSERT_NO_FATAL_FAILURE(MakeAgents(team, o, agents));
  std::vector<Agent*> ptrs;
  for (Agent& a : *agents) ptrs.push_back(&a);
  *driver = std::make_unique<InMemoryDriver>(ptrs);
}

TEST(TeamFrames, EvidenceAboutRobotsItNeverMetAlignsARobot) {
  Agent agent(RobotId(2), Team());
  ASSERT_TRUE(agent.SetGraph(RobotTwo(), false).ok());
  agent.Tick(0.0);
  EXPECT_FALSE(agent.in_global_frame());  // robot 1's frame is unknown to it
  agent.Handle({RobotId(1), RobotId(2), FromRobotOne()}, 0.5);
  agent.Tick(20.0);
  ASSERT_TRUE(agent.in_global_frame());
  const Pose3 T = agent.T_world_local();
  EXPECT_LT((T.t - kWorldLocal[2].t).norm(), 0.05);
  EXPECT_NEAR(T.Yaw(), kWorldLocal[2].Yaw(), 1e-3);
  EXPECT_EQ(agent.dropped_messages(), 0u);

  // It relays all it holds to a robot it meets, in one message at this size.
  agent.SetReachable({RobotId(3)}, 21.0);
  agent.TakeOutbox();
  agent.Tick(22.5);
  size_t loops = 0, anchors = 0;
  for (const Envelope& e : agent.TakeOutbox())
    if (const auto* m = std::get_if<FrameEvidenceMsg>(&e.message)) {
      EXPECT_EQ(e.to, RobotId(3));
      loops += m->loops.size();
      anchors += m->anchors.size();
    }
  EXPECT_EQ(loops, Loops(0, 1).size() + Loops(1, 2).size());
  EXPECT_EQ(anchors, 2 * Loops(0, 1).size() + 2 * Loops(1, 2).size());
  // ...and only once.
  agent.Tick(24.0);
  for (const Envelope& e : agent.TakeOutbox())
    EXPECT_FALSE(std::holds_alternative<FrameEvidenceMsg>(e.message));
}

TEST(TeamFrames, HostileEvidenceIsDroppedWithTheReason) {
  Agent agent(RobotId(2), Team());
  ASSERT_TRUE(agent.SetGraph(RobotTwo(), false).ok());
  FrameEvidenceMsg own = FromRobotOne();
  own.anchors.push_back({GlobalPoseId(2, 3), Pose3::FromXYYaw(500, 0, 0), 3.0});
  agent.Handle({RobotId(1), RobotId(2), own}, 0.5);
  EXPECT_EQ(agent.dropped_messages(), 1u);
  EXPECT_NE(agent.last_drop_reason().find("own pose r2:p3"), std::string::npos)
      << agent.last_drop_reason();
  FrameEvidenceMsg nan = FromRobotOne();
  nan.loops[0].T_from_to.t.x() = std::nan("");
  agent.Handle({RobotId(1), RobotId(2), nan}, 0.6);
  EXPECT_EQ(agent.dropped_messages(), 2u);
  agent.Tick(20.0);
  EXPECT_FALSE(agent.in_global_frame());  // nothing of either message was taken
  // A robot whose stage 1 is per robot says why it takes none.
  BackendOptions per_robot_options;
  per_robot_options.frame_init.team = false;
  Agent per_robot(RobotId(2), per_robot_options);
  ASSERT_TRUE(per_robot.SetGraph(RobotTwo(), false).ok());
  per_robot.Handle({RobotId(1), RobotId(2), FromRobotOne()}, 0.5);
  EXPECT_EQ(per_robot.dropped_messages(), 1u);
  EXPECT_NE(per_robot.last_drop_reason().find("frame_init.team is false"), std::string::npos);
}

// FrameInitOptions::team_solve: the frame robot 2 takes is the one SolveTeamFrames gives on
// the evidence it holds (here loop closures with a few centimetres of noise, so that the solve
// and the alignment's average differ), not the alignment's.
TEST(TeamFrames, WithTeamSolveARobotTakesTheSolvedFrame) {
  auto noisy = [](std::vector<Measurement> loops) {
    for (size_t k = 0; k < loops.size(); ++k) {
      const double e = 0.05 * std::sin(1.7 * double(k) + double(loops[k].from.robot.value()));
      loops[k].T_from_to = loops[k].T_from_to * Pose3::FromXYYaw(e, -0.6 * e, 0.2 * e);
    }
    return loops;
  };
  PoseGraph two = RobotTwo();
  std::erase_if(two.measurements, [](const Measurement& m) { return m.IsInterRobot(); });
  for (const Measurement& m : noisy(Loops(1, 2))) two.measurements.push_back(m);
  FrameEvidenceMsg evidence = FromRobotOne();
  evidence.loops = noisy(Loops(0, 1));
  BackendOptions o = Team();
  o.frame_init.team_solve = true;
  Agent agent(RobotId(2), o);
  ASSERT_TRUE(agent.SetGraph(two, false).ok());
  agent.Handle({RobotId(1), RobotId(2), evidence}, 0.5);
  agent.Tick(20.0);
  ASSERT_TRUE(agent.in_global_frame());

  // The same evidence, aligned and solved here.
  TeamFrameInput in;
  in.robots = {RobotId(0), RobotId(1), RobotId(2)};
  in.reference = RobotId(0);
  in.planar = false;
  for (const auto& loops : {evidence.loops, noisy(Loops(1, 2))})
    for (const Measurement& m : loops) {
      in.loops.push_back(m);
      for (const GlobalPoseId& id : {m.from, m.to}) {
        in.local[id] = Local(id.robot.value(), id.pose.value());
        in.path_length[id] = double(id.pose.value());
        in.order[id] = int64_t(id.pose.value());
      }
    }
  const SolverOptions cent = CentralizedEquivalent(o);
  ASSERT_TRUE(cent.robust_init.solve_frames);
  auto aligned = AlignTeamFrames(in, cent.robust_init);
  ASSERT_TRUE(aligned.ok());
  auto solved = SolveTeamFrames(in, *aligned, cent);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  ASSERT_TRUE(solved->solved.count(RobotId(2)));
  const Pose3 T = agent.T_world_local(), S = solved->frames.T_world_local.at(RobotId(2)),
              A = aligned->T_world_local.at(RobotId(2));
  EXPECT_LT((T.t - S.t).norm(), 1e-6);
  EXPECT_GT((S.t - A.t).norm(), 1e-3);  // the test tells them apart
  EXPECT_LT((T.t - kWorldLocal[2].t).norm(), 0.5);
  // Off, it takes the alignment's.
  Agent plain(RobotId(2), Team());
  ASSERT_TRUE(plain.SetGraph(two, false).ok());
  plain.Handle({RobotId(1), RobotId(2), evidence}, 0.5);
  plain.Tick(20.0);
  ASSERT_TRUE(plain.in_global_frame());
  EXPECT_LT((plain.T_world_local().t - A.t).norm(), 1e-6);
}

// The three robots of the corridor, each with its odometry and loop closures, as RestartTeam.
void CorridorRestartTeam(std::vector<Agent>* agents, std::unique_ptr<InMemoryDriver>* driver) {
  PoseGraph team = CorridorOdometry(1.0);
  for (const auto& loops : {Loops(0, 1), Loops(1, 2)})
    for (const Measurement& m : loops) team.measurements.push_back(m);
  ASSERT_NO_FATAL_FAILURE(RestartTeam(team, agents, driver));
}

// Robot 1's evidence (180 loop closures) that robot 2's odometry frame is `T_world_local2`.
FrameEvidenceMsg EvidenceOfRobot2At(const Pose3& T_world_local2) {
  FrameEvidenceMsg more;
  more.robot = RobotId(1);
  for (uint64_t i = 0; i < 60; ++i)
    for (uint64_t d = 1; d <= 3; ++d) {
      Measurement m;
      m.from = GlobalPoseId(1, i);
      m.to = GlobalPoseId(2, (i + 7 * d) % 30);
      m.T_from_to = (kWorldLocal[1] * Local(1, i)).Inverse() * T_world_local2 *
                    Local(2, m.to.pose.value());
      m.information = Information();
      more.loops.push_back(m);
    }
  return more;
}

// With restart rounds, a re-alignment after a restart round moves only the frame the next
// restart round starts from: the solved estimate stays (a frame 100 m off overwrote a restart
// round's solution at the end of a tunnels mission).
TEST(TeamFrames, AReAlignmentAfterARestartRoundKeepsTheSolvedEstimate) {
  std::vector<Agent> agents;
  std::unique_ptr<InMemoryDriver> driver;
  ASSERT_NO_FATAL_FAILURE(CorridorRestartTeam(&agents, &driver));
  driver->Run(20.0);  // past a restart period: the team's rounds are restart rounds
  driver->RunUntilQuiet(120.0);
  Agent& two = agents[2];
  ASSERT_TRUE(two.in_global_frame());
  ASSERT_FALSE(agents[0].led_rounds().empty());
  EXPECT_EQ(agents[0].led_rounds().back().members.size(), 3u);
  const PoseGraph solved = two.graph();
  const Pose3 before = two.T_world_local();
  // More evidence, and more of it, says robot 2 is 10 m further along the corridor.
  const Pose3 shifted =
      Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(10, 0, 0)) * kWorldLocal[2];
  const FrameEvidenceMsg more = EvidenceOfRobot2At(shifted);
  const double now = driver->now();
  two.Handle({RobotId(1), RobotId(2), more}, now);
  EXPECT_EQ(two.dropped_messages(), 0u) << two.last_drop_reason();
  two.Tick(now + Team().frame_init.team_period_s + 1.0);
  EXPECT_LT((two.T_world_local().t - shifted.t).norm(), 0.5);  // the stage 1 frame moved...
  EXPECT_GT((two.T_world_local().t - before.t).norm(), 5.0);
  for (const auto& [id, node] : two.graph().poses)  // ...the estimate did not
    EXPECT_LT((node.T_world_body.t - solved.pose(id).t).norm(), 1e-9) << id.ToString();
}

// A far re-alignment soon after a restart round (within its period) waits for the next restart
// round, which starts from it, and asks for that round once it may come: no round from the
// current estimate in between (it solved the same problem again), and the team run does not
// end before it (Kimera tunnels: rounds 2-6 of 7 ended at round 1's cost, and a run ended
// before the round after the last move).
TEST(TeamFrames, AFarMoveAfterARestartRoundGetsTheNextRestartRound) {
  std::vector<Agent> agents;
  std::unique_ptr<InMemoryDriver> driver;
  ASSERT_NO_FATAL_FAILURE(CorridorRestartTeam(&agents, &driver));
  Agent& zero = agents[0];
  Agent& two = agents[2];
  // Up to the end of the first restart round of the whole team.
  auto restart_ended = [&](double) {
    return !zero.led_rounds().empty() && zero.led_rounds().back().restart &&
           zero.led_rounds().back().members.size() == 3u;
  };
  driver->Run(120.0, restart_ended);
  ASSERT_TRUE(restart_ended(driver->now()));
  ASSERT_TRUE(two.in_global_frame());
  EXPECT_FALSE(two.awaits_restart_round(driver->now()));
  const size_t before = zero.led_rounds().size();
  const Pose3 shifted =
      Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(10, 0, 0)) * kWorldLocal[2];
  const FrameEvidenceMsg more = EvidenceOfRobot2At(shifted);
  two.Handle({RobotId(1), RobotId(2), more}, driver->now());
  EXPECT_EQ(two.dropped_messages(), 0u) << two.last_drop_reason();
  const double restart_end = zero.led_rounds().back().end_s;
  driver->Run(60.0, [&](double) { return (two.T_world_local().t - shifted.t).norm() < 0.5; });
  const double moved_at = driver->now();
  ASSERT_LT((two.T_world_local().t - shifted.t).norm(), 0.5) << "the stage 1 frame moved";
  ASSERT_LT(moved_at - restart_end, 5.0) << "within the restart period of the last one";
  EXPECT_TRUE(two.awaits_restart_round(moved_at));
  driver->RunUntilQuiet(120.0);
  EXPECT_FALSE(two.awaits_restart_round(driver->now()));
  size_t restarts = 0, others = 0;
  for (size_t k = before; k < zero.led_rounds().size(); ++k) {
    const RoundSummary& r = zero.led_rounds()[k];
    if (r.start_s < moved_at) continue;
    ++(r.restart ? restarts : others);
    EXPECT_EQ(r.members.size(), 3u);
  }
  EXPECT_EQ(restarts, 1u);
  EXPECT_EQ(others, 0u) << "a round from the current estimate solves the last one's problem";
}

// Robot 2, placed in the global frame by robot 1's evidence, is a member of a restart round
// led by robot 0, driven here message by message to its end; then robot 1, the owner of robot
// 2's loop closures, sends their final weights: `kept` of them 1, the others 0.
void RestartRoundKeeping(Agent& agent, size_t kept) {
  ASSERT_TRUE(agent.SetGraph(RobotTwo(), false).ok());
  agent.Handle({RobotId(1), RobotId(2), FromRobotOne()}, 0.5);
  agent.Tick(20.0);
  ASSERT_TRUE(agent.in_global_frame());
  agent.SetReachable({RobotId(0), RobotId(1)}, 20.0);
  const uint64_t id = 7;
  const std::vector<RobotId> members{RobotId(0), RobotId(1), RobotId(2)};
  agent.Handle({RobotId(0), RobotId(2), RoundProposalMsg{RobotId(0), id, members}}, 20.1);
  RoundStartMsg start;
  start.leader = RobotId(0);
  start.round_id = id;
  start.members = members;
  start.from_initial = true;
  agent.Handle({RobotId(0), RobotId(2), start}, 20.2);
  ASSERT_TRUE(agent.in_restart_round());
  for (uint32_t r : {0u, 1u}) {
    PublicPosesMsg ghosts;
    ghosts.robot = RobotId(r);
    ghosts.round_id = id;
    ghosts.in_global_frame = true;
    agent.Handle({RobotId(r), RobotId(2), ghosts}, 20.3);
  }
  CommandMsg finish;
  finish.leader = RobotId(0);
  finish.round_id = id;
  finish.finish = true;
  agent.Handle({RobotId(0), RobotId(2), finish}, 20.4);
  ASSERT_FALSE(agent.in_round());
  // The verdict waits for the owner's weights (up to peer_timeout_s).
  agent.Tick(20.45);
  EXPECT_TRUE(agent.in_global_frame());
  WeightsMsg weights;
  weights.owner = RobotId(1);
  weights.round_id = id;
  for (const Measurement& m : Loops(1, 2))
    weights.weights.push_back({{m.from, m.to, 0}, weights.weights.size() < kept ? 1.0 : 0.0});
  agent.Handle({RobotId(1), RobotId(2), weights}, 20.5);
  agent.Tick(20.6);
  EXPECT_EQ(agent.dropped_messages(), 0u) << agent.last_drop_reason();
}

// A robot none of whose loop closures a restart round kept leaves the global frame, and team
// alignment does not take it back on the same evidence; new evidence does.
TEST(TeamFrames, ARobotARestartRoundKeptNoLoopClosureOfLeavesTheGlobalFrame) {
  Agent agent(RobotId(2), Team());
  ASSERT_NO_FATAL_FAILURE(RestartRoundKeeping(agent, 0));
  EXPECT_FALSE(agent.in_global_frame());
  for (double t = 25.0; t < 120.0; t += 5.0) agent.Tick(t);
  EXPECT_FALSE(agent.in_global_frame());  // the same loop closures do not place it again

  // Loop closures the round never judged do: robot 2's true poses, 3 to 33 m from robot 1's.
  FrameEvidenceMsg more;
  more.robot = RobotId(1);
  for (uint64_t i = 0; i < 30; ++i) {
    Measurement m;
    m.from = GlobalPoseId(1, i);
    m.to = GlobalPoseId(2, i + 3);
    m.T_from_to = (kWorldLocal[1] * Local(1, i)).Inverse() * kWorldLocal[2] * Local(2, i + 3);
    m.information = Information();
    more.loops.push_back(m);
    more.anchors.push_back(AnchorOf(m.from));
  }
  agent.Handle({RobotId(1), RobotId(2), more}, 120.0);
  agent.Tick(125.0);
  ASSERT_TRUE(agent.in_global_frame());
  EXPECT_LT((agent.T_world_local().t - kWorldLocal[2].t).norm(), 0.05);
  EXPECT_EQ(agent.dropped_messages(), 0u) << agent.last_drop_reason();
}

// Two kept loop closures confirm a frame (joined_robots.h): the robot stays.
TEST(TeamFrames, ARobotARestartRoundKeptTwoLoopClosuresOfStaysInTheGlobalFrame) {
  Agent agent(RobotId(2), Team());
  ASSERT_NO_FATAL_FAILURE(RestartRoundKeeping(agent, 2));
  for (double t = 25.0; t < 60.0; t += 5.0) agent.Tick(t);
  EXPECT_TRUE(agent.in_global_frame());
}

// All kept: the robot stays, in the same frame.
TEST(TeamFrames, ARobotARestartRoundKeptAllLoopClosuresOfStaysInTheGlobalFrame) {
  Agent agent(RobotId(2), Team());
  ASSERT_NO_FATAL_FAILURE(RestartRoundKeeping(agent, Loops(1, 2).size()));
  for (double t = 25.0; t < 60.0; t += 5.0) agent.Tick(t);
  EXPECT_TRUE(agent.in_global_frame());
  EXPECT_LT((agent.T_world_local().t - kWorldLocal[2].t).norm(), 0.05);
}

// A robot a restart round kept a single loop closure of leaves the global frame: one loop
// closure is satisfied exactly by any frame of a robot nothing else holds. Robot 2's loop
// closures with robot 1 place its frame 1 to 3 m ahead of or behind the truth: they agree
// within stage 1's drift tolerance (long odometry paths) but no two agree within their own
// noise (0.1 m; the offsets are along the corridor, which neither a rotation nor a stiff
// odometry chain can take up), so the whole-team solve keeps one of them.
TEST(TeamFrames, ARobotARestartRoundKeptOneLoopClosureOfLeavesTheGlobalFrame) {
  PoseGraph team = CorridorOdometry(1e4);  // stiff: the chains cannot stretch onto the offsets
  for (const Measurement& m : Loops(0, 1)) team.measurements.push_back(m);
  const size_t first_ring = team.measurements.size();
  const double along[6] = {-3.0, 1.0, -2.0, 2.0, -1.0, 3.0};
  for (int k = 0; k < 6; ++k) {
    const Pose3 ring =
        Pose3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(along[k], 0, 0)) * kWorldLocal[2];
    Measurement m;
    m.from = GlobalPoseId(1, 50 + k);
    m.to = GlobalPoseId(2, 10 * k);
    m.T_from_to = (kWorldLocal[1] * Local(1, m.from.pose.value())).Inverse() * ring *
                  Local(2, m.to.pose.value());
    m.information = Information();
    team.measurements.push_back(m);
  }
  std::vector<Agent> agents;
  std::unique_ptr<InMemoryDriver> driver;
  ASSERT_NO_FATAL_FAILURE(RestartTeam(team, &agents, &driver));
  bool two_was_global = false;
  driver->Run(60.0, [&](double) {
    two_was_global = two_was_global || agents[2].in_global_frame();
    return false;
  });
  // Stage 1 took robot 2 into the global frame on the six...
  ASSERT_TRUE(two_was_global);
  // ...a restart round of all three solved it and kept one of the six...
  bool whole = false;
  for (const RoundSummary& r : agents[0].led_rounds()) whole = whole || r.members.size() == 3;
  ASSERT_TRUE(whole);
  const PoseGraph estimate = TeamEstimate(team, {&agents[0], &agents[1], &agents[2]});
  size_t kept = 0;
  for (size_t k = first_ring; k < estimate.measurements.size(); ++k)
    kept += estimate.measurements[k].weight >= 0.5;
  ASSERT_EQ(kept, 1u);
  // ...so robot 2 left the global frame, as the centralized rule leaves it out.
  EXPECT_FALSE(agents[2].in_global_frame());
  std::vector<double> w;
  for (const Measurement& m : estimate.measurements) w.push_back(m.weight);
  EXPECT_EQ(JoinedRobots(estimate.measurements, w, RobotId(0), {RobotId(0), RobotId(1), RobotId(2)}),
            (std::set<RobotId>{RobotId(0), RobotId(1)}));
  EXPECT_TRUE(agents[0].in_global_frame());
  EXPECT_TRUE(agents[1].in_global_frame());
  for (const Agent& a : agents) EXPECT_EQ(a.dropped_messages(), 0u) << a.last_drop_reason();
}

}  // namespace
}  // namespace chorus::distributed
