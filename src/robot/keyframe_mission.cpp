#include "chorus/robot/keyframe_mission.h"

#include <algorithm>
#include <filesystem>

#include "chorus/sim/keyframe_stream.h"

namespace chorus::robot {
namespace {

namespace fs = std::filesystem;

std::string StreamPath(const std::string& dir, RobotId robot) {
  return (fs::path(dir) / ("robot" + std::to_string(robot.value())) / "keyframes.chkf").string();
}

// Robots with a stream under `dir` (directories robot<K> holding keyframes.chkf).
std::vector<RobotId> TeamOf(const std::string& dir) {
  std::vector<RobotId> team;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= 5 || name.compare(0, 5, "robot") != 0) continue;
    const std::string digits = name.substr(5);
    if (digits.size() > 5 || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
    const unsigned long k = std::stoul(digits);
    if (k > kMaxRobotId || std::to_string(k) != digits) continue;
    if (fs::exists(e.path() / "keyframes.chkf", ec)) team.push_back(RobotId(uint32_t(k)));
  }
  std::sort(team.begin(), team.end());
  return team;
}

}  // namespace

double KeyframeMission::MedianSpacingM() const {
  if (keyframes.size() < 2) return 0.0;
  std::vector<double> d;
  d.reserve(keyframes.size() - 1);
  for (size_t k = 1; k < keyframes.size(); ++k)
    d.push_back((keyframes[k].T_odom_body.t - keyframes[k - 1].T_odom_body.t).norm());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

Trajectory KeyframeMission::GroundTruth() const {
  Trajectory t;
  t.reserve(keyframes.size());
  for (const MissionKeyframe& k : keyframes) t.push_back({k.keyframe.t_ns, k.T_world_body});
  return t;
}

Status ValidateKeyframeMission(const KeyframeMission& m) {
  const std::string where = (m.dir.empty() ? std::string("keyframe mission") : m.dir) + " robot " +
                            std::to_string(m.robot.value());
  if (!m.vocabulary) return InvalidArgument(where + ": no vocabulary");
  if (std::find(m.team.begin(), m.team.end(), m.robot) == m.team.end())
    return InvalidArgument(where + ": the robot is not in the team");
  if (!std::is_sorted(m.team.begin(), m.team.end()) ||
      std::adjacent_find(m.team.begin(), m.team.end()) != m.team.end())
    return InvalidArgument(where + ": team ids must be sorted and distinct");
  for (size_t k = 0; k < m.keyframes.size(); ++k) {
    const MissionKeyframe& mk = m.keyframes[k];
    const std::string at = where + " keyframe " + std::to_string(k);
    if (mk.keyframe.id != GlobalPoseId(m.robot, PoseId(k)))
      return InvalidArgument(at + ": id is " + mk.keyframe.id.ToString() + ", expected " +
                             GlobalPoseId(m.robot, PoseId(k)).ToString());
    if (k > 0 && mk.keyframe.t_ns <= m.keyframes[k - 1].keyframe.t_ns)
      return InvalidArgument(at + ": timestamps must increase");
    if (!mk.T_odom_body.AllFinite() || !mk.T_world_body.AllFinite())
      return InvalidArgument(at + ": pose is not finite");
    CHORUS_RETURN_IF_ERROR(mk.keyframe.Validate(at));
    if (!mk.keyframe.bow.empty())
      CHORUS_RETURN_IF_ERROR(mk.keyframe.bow.Validate(m.vocabulary->num_words(), at + " BoW"));
  }
  return Status::Ok();
}

Result<KeyframeMission> LoadKeyframeMission(const std::string& dir, RobotId robot) {
  KeyframeMission m;
  m.robot = robot;
  m.dir = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFound(dir + ": not a directory");
  m.team = TeamOf(dir);
  if (std::find(m.team.begin(), m.team.end(), robot) == m.team.end())
    return NotFound(StreamPath(dir, robot) + ": no keyframe stream for robot " +
                    std::to_string(robot.value()));
  const std::string voc_path = (fs::path(dir) / "vocabulary.voc").string();
  Result<vision::Vocabulary> voc = vision::Vocabulary::Load(voc_path);
  if (!voc.ok()) return Status(voc.status().code(), voc_path + ": " + voc.status().message());
  m.vocabulary = std::make_shared<const vision::Vocabulary>(std::move(voc).value());

  for (RobotId r : m.team) {
    const std::string path = StreamPath(dir, r);
    CHORUS_ASSIGN_OR_RETURN(sim::KeyframeStreamReader reader,
                            sim::KeyframeStreamReader::Open(path));
    if (reader.robot() != r)
      return InvalidArgument(path + ": the stream is robot " +
                             std::to_string(reader.robot().value()) + "'s");
    sim::KeyframeRecord rec;
    int64_t last_t_ns = 0;
    while (true) {
      CHORUS_ASSIGN_OR_RETURN(bool more, reader.Next(&rec));
      if (!more) break;
      const uint64_t index = reader.records_read() - 1;
      const std::string at = path + " record " + std::to_string(index);
      if (rec.keyframe.id != GlobalPoseId(r, PoseId(index)))
        return InvalidArgument(at + ": keyframe id " + rec.keyframe.id.ToString() + ", expected " +
                               GlobalPoseId(r, PoseId(index)).ToString());
      if (index > 0 && rec.keyframe.t_ns <= last_t_ns)
        return InvalidArgument(at + ": timestamp " + std::to_string(rec.keyframe.t_ns) +
                               " ns does not increase");
      last_t_ns = rec.keyframe.t_ns;
      if (!rec.keyframe.bow.empty()) {
        Status st = rec.keyframe.bow.Validate(m.vocabulary->num_words(), at + " BoW");
        if (!st.ok()) return st;
      }
      if (r == robot)
        m.keyframes.push_back({std::move(rec.keyframe), rec.T_odom_body, rec.T_world_body});
    }
    m.end_t_ns = std::max(m.end_t_ns, last_t_ns);
  }
  CHORUS_RETURN_IF_ERROR(ValidateKeyframeMission(m));
  return m;
}

}  // namespace chorus::robot
