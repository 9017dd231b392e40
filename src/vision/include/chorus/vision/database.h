#pragma once
// BoW database with an inverted index (word -> entries holding it), for place recognition over
// the keyframes of this robot and of its peers. Entries are keyed by robot + keyframe id and may
// arrive in any order, duplicated or late (the network reorders and repeats): query results do not
// depend on insertion order (ties are broken by id).

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/graph/ids.h"
#include "chorus/vision/types.h"

namespace chorus::vision {

struct QueryResult {
  GlobalPoseId id;
  double score = 0.0;  // L1 score in [0, 1]
};

// Which entries a query may return. All set conditions must hold.
struct QueryFilter {
  // Only entries of this robot / never entries of this robot.
  std::optional<RobotId> only_robot;
  std::optional<RobotId> exclude_robot;
  // For entries of `recent_robot`: only keyframes with pose id <= max_recent_pose (e.g. the
  // query's own recent keyframes are excluded: DBoW2's max_id, Kimera-Multi's dist_local).
  std::optional<RobotId> recent_robot;
  uint64_t max_recent_pose = 0;
  // Arbitrary extra predicate (true = keep).
  std::function<bool(GlobalPoseId)> accept;

  bool Accepts(GlobalPoseId id) const;
};

class BowDatabase {
 public:
  // `num_words`: vocabulary size; BoW vectors with larger word ids are rejected.
  explicit BowDatabase(size_t num_words) : num_words_(num_words), postings_(num_words) {}

  enum class AddOutcome { kAdded, kDuplicate };
  // Adds (or re-adds) the BoW vector of keyframe `id`. Re-adding an identical vector is a no-op
  // (kDuplicate); a different vector under an existing id, or an invalid vector, is an error.
  Result<AddOutcome> Add(GlobalPoseId id, const BowVector& bow);

  // The `max_results` entries with the highest L1 score against `query` that pass `filter`,
  // best first (ties: smaller robot id, then smaller pose id). Entries sharing no word with the
  // query are never returned.
  std::vector<QueryResult> Query(const BowVector& query, size_t max_results,
                                 const QueryFilter& filter = {}) const;

  const BowVector* Find(GlobalPoseId id) const;
  bool Contains(GlobalPoseId id) const { return index_.count(id) > 0; }
  size_t size() const { return entries_.size(); }
  size_t num_words() const { return num_words_; }
  // Pose ids present for one robot, sorted (to find the keyframes a peer still has to send).
  std::vector<uint64_t> PosesOf(RobotId robot) const;
  // The entry of `id.robot` with the largest pose id below id.pose, if any.
  std::optional<GlobalPoseId> PreviousOf(GlobalPoseId id) const;

 private:
  struct Posting {
    uint32_t entry;
    float weight;
  };
  struct Entry {
    GlobalPoseId id;
    BowVector bow;
  };
  size_t num_words_;
  std::vector<std::vector<Posting>> postings_;
  std::vector<Entry> entries_;
  std::unordered_map<GlobalPoseId, uint32_t> index_;
  std::map<RobotId, std::set<uint64_t>> poses_;
  // Query scratch (mutable: Query is logically const; not thread-safe across concurrent queries).
  mutable std::vector<float> scratch_;
  mutable std::vector<uint32_t> touched_;
};

}  // namespace chorus::vision
