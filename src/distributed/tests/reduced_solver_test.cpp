// The leader's sparse solve leaves the process's signal handlers alone: CHOLMOD's default
// analysis also tries METIS, whose METIS_NodeND swaps the SIGTERM and SIGABRT handlers and puts
// them back with SysV signal(), one-shot; a robot process then died of a normal stop's second
// SIGTERM without writing its outputs.
#include <signal.h>

#include <gtest/gtest.h>

#include "reduced_solver.h"

namespace chorus::distributed {
namespace {

void Ignore(int) {}

// A side^3 grid of 6-dof variables, each tied to its next neighbour along x, y and z: enough
// fill that CHOLMOD's default analysis goes on from AMD to METIS.
ReducedProblem Grid(int side) {
  ReducedProblem p;
  const int n = side * side * side;
  for (int k = 0; k < n; ++k) {
    p.vars.push_back(GlobalPoseId(0, uint64_t(k)));
    p.diagonal.push_back(Matrix6d::Identity() * 7.0);
    p.gradient.push_back(Vector6d::Ones());
  }
  for (int x = 0; x < side; ++x)
    for (int y = 0; y < side; ++y)
      for (int z = 0; z < side; ++z) {
        const int k = (x * side + y) * side + z;
        if (z + 1 < side) p.off_diagonal.push_back({k, k + 1, -Matrix6d::Identity()});
        if (y + 1 < side) p.off_diagonal.push_back({k, k + side, -Matrix6d::Identity()});
        if (x + 1 < side) p.off_diagonal.push_back({k, k + side * side, -Matrix6d::Identity()});
      }
  p.anchors = {0};
  return p;
}

TEST(ReducedSolver, LeavesTheSignalHandlersAlone) {
  constexpr int kSide = 14;
  struct sigaction mine{}, before_term{}, before_abrt{};
  mine.sa_handler = Ignore;
  sigemptyset(&mine.sa_mask);
  mine.sa_flags = SA_RESTART;
  ASSERT_EQ(sigaction(SIGTERM, &mine, &before_term), 0);
  ASSERT_EQ(sigaction(SIGABRT, &mine, &before_abrt), 0);
  ReducedSolver solver;
  std::vector<Vector6d> dx;
  const bool solved = solver.Solve(Grid(kSide), 1e8, &dx);
  struct sigaction term{}, abrt{};
  sigaction(SIGTERM, &before_term, &term);
  sigaction(SIGABRT, &before_abrt, &abrt);
  ASSERT_TRUE(solved);
  EXPECT_EQ(dx.size(), kSide * kSide * kSide);
  EXPECT_TRUE(dx[1].allFinite());
  for (const struct sigaction* a : {&term, &abrt}) {
    EXPECT_EQ(a->sa_handler, &Ignore);
    EXPECT_EQ(a->sa_flags & SA_RESETHAND, 0);
  }
}

// A problem with no variable has an empty solution. A round reached the solve with none (robot
// 0 at the start of a paper-size tunnels run, once rounds with nothing for GNC to judge solved)
// and CHOLMOD crashed the robot on the empty matrix.
TEST(ReducedSolver, AnEmptyProblemHasAnEmptySolution) {
  ReducedSolver solver;
  std::vector<Vector6d> dx(3, Vector6d::Ones());
  EXPECT_TRUE(solver.Solve(ReducedProblem{}, 1e8, &dx));
  EXPECT_TRUE(dx.empty());
}

}  // namespace
}  // namespace chorus::distributed
