#include "chorus/solver/chordal.h"

#include "chordal_system.h"
#include "chorus/common/timer.h"

namespace chorus {

bool ChordalOptions::IsValid(std::string* why) const {
  if (!(min_weight >= -1.0 && min_weight < 1.0)) {
    if (why) *why = "min_weight must be in [-1, 1)";
    return false;
  }
  return true;
}

Status ChordalInitialize(PoseGraph* graph, const ChordalOptions& options,
                         ChordalSummary* summary) {
  Timer timer;
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("ChordalOptions: " + why);
  CHORUS_RETURN_IF_ERROR(graph->Validate());
  const size_t m = graph->measurements.size();
  std::vector<bool> participating(m);
  std::vector<double> weights(m);
  for (size_t k = 0; k < m; ++k) {
    const Measurement& meas = graph->measurements[k];
    participating[k] = meas.known_inlier || meas.weight > options.min_weight;
    weights[k] = options.use_weights ? meas.weight : 1.0;
    if (meas.known_inlier && !(weights[k] > 0.0)) weights[k] = 1.0;
  }
  solver_internal::ChordalSystem system(*graph, participating);
  std::vector<Pose3> poses;
  CHORUS_RETURN_IF_ERROR(system.Solve(weights, nullptr, &poses));
  size_t p = 0;
  for (auto& [id, node] : graph->poses) node.T_world_body = poses[p++];
  if (summary) {
    summary->num_free_poses = system.num_free_poses();
    summary->num_anchors = system.num_anchors();
    summary->num_measurements = system.num_participating();
    summary->time_s = timer.ElapsedSeconds();
  }
  return Status::Ok();
}

}  // namespace chorus
