#pragma once
// One robot's share of a keyframe-level mission written by `chorus simulate --keyframes -o DIR`
// (sim/keyframe_stream.h): its keyframes in capture order, each with its odometry pose (the
// robot's own frame), and the vocabulary every robot of the mission uses. A robot process
// replays the keyframes in (scaled) real time: a keyframe is due once its timestamp is.
//
//   DIR/robot<K>/keyframes.chkf   one stream per robot (the team = the robots present)
//   DIR/vocabulary.voc            the shared vocabulary (vision::Vocabulary::Load)
//
// The ground-truth pose of each keyframe (global frame) is in the stream too; it is kept for
// evaluation only (ATE of the recovered trajectory) and never reaches the robot's algorithms.

#include <memory>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/geometry/pose.h"
#include "chorus/graph/ids.h"
#include "chorus/graph/trajectory.h"
#include "chorus/vision/keyframe.h"
#include "chorus/vision/vocabulary.h"

namespace chorus::robot {

struct MissionKeyframe {
  vision::Keyframe keyframe;  // id = (robot, k), k = 0, 1, ... in capture order; t_ns its time
  Pose3 T_odom_body;          // odometry, the robot's own frame (identity at its first keyframe)
  Pose3 T_world_body;         // ground truth, global frame: evaluation only
};

struct KeyframeMission {
  RobotId robot;
  std::vector<RobotId> team;  // every robot with a stream in the mission directory, sorted
  std::vector<MissionKeyframe> keyframes;
  std::shared_ptr<const vision::Vocabulary> vocabulary;
  int64_t end_t_ns = 0;  // timestamp of the last keyframe of the whole team
  std::string dir;       // where it was loaded from (empty when built in memory)

  // Median distance between consecutive keyframes' odometry positions, metres (0 with fewer
  // than two keyframes). Used to turn distance settings into keyframe counts.
  double MedianSpacingM() const;
  // Ground truth of the keyframes (global frame), for evaluation.
  Trajectory GroundTruth() const;
};

// Reads DIR/robot<robot>/keyframes.chkf (every record, checked: the stream's robot, keyframe ids
// 0, 1, 2, ... of that robot, increasing timestamps), DIR/vocabulary.voc and the team (every
// DIR/robot<K>/keyframes.chkf present; the last keyframe time of each). Errors name the file and
// the record (index and byte offset, from the stream reader).
Result<KeyframeMission> LoadKeyframeMission(const std::string& dir, RobotId robot);

// The same checks on a mission built in memory (tests: keyframes from sim::SimulateKeyframes).
Status ValidateKeyframeMission(const KeyframeMission& mission);

}  // namespace chorus::robot
