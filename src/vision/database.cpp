#include "chorus/vision/database.h"

#include <algorithm>

namespace chorus::vision {

bool QueryFilter::Accepts(GlobalPoseId id) const {
  if (only_robot && id.robot != *only_robot) return false;
  if (exclude_robot && id.robot == *exclude_robot) return false;
  if (recent_robot && id.robot == *recent_robot && id.pose.value() > max_recent_pose) return false;
  if (accept && !accept(id)) return false;
  return true;
}

Result<BowDatabase::AddOutcome> BowDatabase::Add(GlobalPoseId id, const BowVector& bow) {
  CHORUS_RETURN_IF_ERROR(bow.Validate(num_words_, "BoW vector of " + id.ToString()));
  if (auto it = index_.find(id); it != index_.end()) {
    if (entries_[it->second].bow == bow) return AddOutcome::kDuplicate;
    return InvalidArgument("BoW database: " + id.ToString() +
                           " already holds a different BoW vector");
  }
  if (entries_.size() >= UINT32_MAX) return InvalidArgument("BoW database is full");
  const uint32_t e = static_cast<uint32_t>(entries_.size());
  entries_.push_back({id, bow});
  index_.emplace(id, e);
  poses_[id.robot].insert(id.pose.value());
  for (const BowEntry& b : bow.entries) postings_[b.word].push_back({e, b.weight});
  return AddOutcome::kAdded;
}

std::vector<QueryResult> BowDatabase::Query(const BowVector& query, size_t max_results,
                                            const QueryFilter& filter) const {
  std::vector<QueryResult> out;
  if (max_results == 0 || entries_.empty()) return out;
  scratch_.resize(entries_.size(), 0.f);
  touched_.clear();
  // L1 score of normalized vectors = sum over shared words of min(q_w, d_w).
  for (const BowEntry& q : query.entries) {
    if (q.word >= num_words_) continue;
    for (const Posting& p : postings_[q.word]) {
      if (scratch_[p.entry] == 0.f) touched_.push_back(p.entry);
      scratch_[p.entry] += std::min(q.weight, p.weight);
    }
  }
  out.reserve(touched_.size());
  for (uint32_t e : touched_) {
    const float s = scratch_[e];
    scratch_[e] = 0.f;
    if (!filter.Accepts(entries_[e].id)) continue;
    out.push_back({entries_[e].id, s});
  }
  auto better = [](const QueryResult& a, const QueryResult& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.id < b.id;
  };
  if (out.size() > max_results) {
    std::partial_sort(out.begin(), out.begin() + max_results, out.end(), better);
    out.resize(max_results);
  } else {
    std::sort(out.begin(), out.end(), better);
  }
  return out;
}

const BowVector* BowDatabase::Find(GlobalPoseId id) const {
  auto it = index_.find(id);
  return it == index_.end() ? nullptr : &entries_[it->second].bow;
}

std::vector<uint64_t> BowDatabase::PosesOf(RobotId robot) const {
  auto it = poses_.find(robot);
  if (it == poses_.end()) return {};
  return {it->second.begin(), it->second.end()};
}

std::optional<GlobalPoseId> BowDatabase::PreviousOf(GlobalPoseId id) const {
  auto it = poses_.find(id.robot);
  if (it == poses_.end()) return std::nullopt;
  auto p = it->second.lower_bound(id.pose.value());
  if (p == it->second.begin()) return std::nullopt;
  return GlobalPoseId(id.robot, PoseId(*std::prev(p)));
}

}  // namespace chorus::vision
