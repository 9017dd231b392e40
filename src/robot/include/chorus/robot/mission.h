#pragma once
// One robot's share of a pose-graph-level mission written by `chorus simulate` (sim/mission_io.h):
// its odometry poses in time order and the loop closures it is responsible for, with the time
// each becomes detectable, so that a robot process can replay them in (scaled) real time.
//
// Who adds a loop closure (as the distributed front-end does): an intra-robot one is found by its
// robot; an inter-robot one by the robot with the smaller id of the two (it runs place
// recognition on the other's BoW vectors), which sends it to the other robot; both add it to
// their graphs once the other acknowledged it.

#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/robot/store.h"

namespace chorus::robot {

// Team-unique loop-closure ids: the detecting robot in the top 16 bits, its own sequence number
// (here: the measurement's index in the mission graph) below.
uint64_t MakeLoopClosureId(RobotId detector, uint64_t sequence);
RobotId LoopClosureDetector(uint64_t id);

struct MissionLoopClosure {
  LoopClosureRecord record;  // acked = false
  RobotId other;             // the other robot (== record.detector for intra-robot ones)
  bool inter_robot = false;
  bool outlier = false;      // ground truth from loop_closures.csv (for evaluation only)
};

struct RobotMission {
  RobotId robot;
  std::vector<RobotId> team;          // every robot of the mission
  std::vector<OdometryRecord> poses;  // in pose order; T_odom_body composes the odometry
  // Loop closures this robot detects, sorted by detection time.
  std::vector<MissionLoopClosure> detects;
  // Ids of the inter-robot loop closures other robots detect and send to this robot.
  std::vector<uint64_t> receives;
  int64_t end_t_ns = 0;  // detection time of the last event of the whole team
};

// Reads DIR/graph.g2o, DIR/loop_closures.csv and DIR/gt/robot<K>.tum (pose timestamps). Errors
// name the file and line (a loop closure row that does not match the graph's edge, a robot
// that is not in the mission, a broken odometry chain, ...).
Result<RobotMission> LoadRobotMission(const std::string& dir, RobotId robot);

}  // namespace chorus::robot
