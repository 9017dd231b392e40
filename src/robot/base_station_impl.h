#pragma once
// Private state of BaseStation (base_station.cpp: keyframes, place recognition, verification;
// base_station_graph.cpp: coarse graph, solves, estimates).

#include <deque>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include "chorus/frontend/coarsening.h"
#include "chorus/robot/base_station.h"
#include "chorus/vision/place_recognition.h"

namespace chorus::robot {

struct BaseCandidate {
  GlobalPoseId own;    // the querying side's keyframe (inter-robot: the smaller robot's)
  GlobalPoseId other;  // the matched keyframe
  double score = 0;    // normalized score (the queue's order)
  bool intra() const { return own.robot == other.robot; }
};
// Best score first; ties by ids (deterministic), as the front-end's queue.
struct BaseCandidateOrder {
  bool operator()(const BaseCandidate& a, const BaseCandidate& b) const {
    if (a.score != b.score) return a.score > b.score;
    if (a.own != b.own) return a.own < b.own;
    return a.other < b.other;
  }
};

struct BaseKeyframe {
  vision::Keyframe keyframe;
  Pose3 T_odom_body;
  frontend::CoarseAnchor anchor;
};

// One robot's stream at the base.
struct BaseRobot {
  BaseRobot(RobotId robot, size_t num_words, const vision::PlaceRecognitionOptions& all,
            const vision::PlaceRecognitionOptions& published,
            const frontend::CoarseningOptions& coarsening)
      : all_db(num_words, all), published_db(num_words, published), coarsener(robot, coarsening) {}
  std::vector<BaseKeyframe> keyframes;  // index = keyframe index
  size_t processed = 0;                 // keyframes through place recognition
  std::optional<uint64_t> announced;    // end-of-stream count
  bool ended_event = false;             // kStreamEnded emitted
  vision::PlaceRecognizer all_db;        // every keyframe (intra-robot; peers' vectors query it)
  vision::PlaceRecognizer published_db;  // every n_b-th keyframe (what the robot publishes)
  frontend::Coarsener coarsener;
  std::vector<int64_t> node_t_ns;  // anchor keyframe timestamp per coarse node
};

// A coarse measurement of the graph: odometry (no loop-closure id) or a loop closure.
struct BaseEdge {
  Measurement measurement;
  std::optional<frontend::LoopClosureId> loop_closure;
};

struct BaseStation::Impl {
  std::vector<RobotId> team;  // sorted
  size_t num_words = 0;
  BaseStationOptions options;
  SolverOptions solver;
  std::map<RobotId, BaseRobot> robots;
  std::deque<GlobalPoseId> pending;  // received, not yet through place recognition

  std::set<BaseCandidate, BaseCandidateOrder> queue;
  std::set<std::pair<GlobalPoseId, GlobalPoseId>> seen_pairs;
  uint64_t next_loop_closure = 0;
  std::map<frontend::LoopClosureId, frontend::LoopClosure> loop_closures;

  // Coarse graph.
  std::vector<BaseEdge> edges;
  // Last solve: node estimates, weights parallel to edges[0 .. solved_edges), global frame.
  std::map<GlobalPoseId, Pose3> solved;
  std::vector<double> solved_weights;
  size_t solved_edges = 0;
  std::set<RobotId> in_global;
  bool changed = false;  // nodes or edges added since the last solve
  double next_solve_s = 0;
  bool have_time = false;

  BaseStationStats stats;
  std::vector<BaseStationEvent> events;

  // base_station.cpp
  void Process(const GlobalPoseId& id);
  void Offer(const BaseCandidate& c);
  void VerifyNext(double now_s);
  void Verify(const BaseCandidate& c, double now_s);
  // base_station_graph.cpp
  Status AddNodeEdges(RobotId robot, size_t index);
  void AddLoopClosure(const frontend::LoopClosure& lc, double now_s);
  PoseGraph BuildGraph() const;
  Status Solve(double now_s);
  Pose3 Estimate(const GlobalPoseId& node) const;
};

}  // namespace chorus::robot
