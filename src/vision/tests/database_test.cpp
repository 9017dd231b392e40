#include "chorus/vision/database.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace chorus::vision {
namespace {

// A random L1-normalized BoW vector over `words` words with `n` entries.
BowVector RandomBow(std::mt19937_64& rng, size_t words, size_t n) {
  std::vector<WordId> ids(words);
  for (WordId w = 0; w < words; ++w) ids[w] = w;
  std::shuffle(ids.begin(), ids.end(), rng);
  ids.resize(n);
  std::sort(ids.begin(), ids.end());
  std::uniform_real_distribution<float> u(0.1f, 1.f);
  BowVector v;
  float sum = 0;
  for (WordId w : ids) {
    v.entries.push_back({w, u(rng)});
    sum += v.entries.back().weight;
  }
  for (auto& e : v.entries) e.weight /= sum;
  return v;
}

TEST(BowDatabase, QueryMatchesBruteForceScores) {
  std::mt19937_64 rng(42);
  BowDatabase db(500);
  std::vector<BowVector> vs;
  for (int i = 0; i < 200; ++i) {
    vs.push_back(RandomBow(rng, 500, 60));
    ASSERT_TRUE(db.Add(GlobalPoseId(i % 3, i), vs.back()).ok());
  }
  const BowVector q = RandomBow(rng, 500, 60);
  const auto res = db.Query(q, 10);
  ASSERT_EQ(res.size(), 10u);
  std::vector<double> brute;
  for (const auto& v : vs) brute.push_back(ScoreL1(q, v));
  std::sort(brute.rbegin(), brute.rend());
  for (size_t k = 0; k < res.size(); ++k) {
    EXPECT_NEAR(res[k].score, brute[k], 1e-5);
    EXPECT_NEAR(res[k].score, ScoreL1(q, *db.Find(res[k].id)), 1e-5);
    if (k > 0) {
      EXPECT_GE(res[k - 1].score, res[k].score);
    }
  }
}

TEST(BowDatabase, ResultsDoNotDependOnArrivalOrder) {
  std::mt19937_64 rng(7);
  std::vector<std::pair<GlobalPoseId, BowVector>> entries;
  for (int r = 0; r < 4; ++r) {
    for (int p = 0; p < 50; ++p) entries.emplace_back(GlobalPoseId(r, p), RandomBow(rng, 300, 40));
  }
  entries.emplace_back(GlobalPoseId(9, 1), entries[5].second);  // an exact tie
  const BowVector q = entries[5].second;
  BowDatabase in_order(300), shuffled(300);
  for (const auto& [id, v] : entries) ASSERT_TRUE(in_order.Add(id, v).ok());
  std::shuffle(entries.begin(), entries.end(), rng);
  for (const auto& [id, v] : entries) ASSERT_TRUE(shuffled.Add(id, v).ok());
  const auto a = in_order.Query(q, 25), b = shuffled.Query(q, 25);
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].id, b[k].id);
    EXPECT_FLOAT_EQ(a[k].score, b[k].score);
  }
  // The tie is broken by id: robot 0 before robot 9.
  EXPECT_EQ(a[0].id, GlobalPoseId(0, 5));
  EXPECT_EQ(a[1].id, GlobalPoseId(9, 1));
}

TEST(BowDatabase, DuplicatesFiltersAndBadVectors) {
  std::mt19937_64 rng(3);
  BowDatabase db(100);
  const BowVector v = RandomBow(rng, 100, 20);
  auto first = db.Add(GlobalPoseId(1, 4), v);
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(*first, BowDatabase::AddOutcome::kAdded);
  auto again = db.Add(GlobalPoseId(1, 4), v);  // a repeated network message
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(*again, BowDatabase::AddOutcome::kDuplicate);
  EXPECT_EQ(db.size(), 1u);
  EXPECT_FALSE(db.Add(GlobalPoseId(1, 4), RandomBow(rng, 100, 20)).ok());  // conflicting
  BowVector bad = v;
  bad.entries.back().word = 100;  // beyond the vocabulary
  EXPECT_FALSE(db.Add(GlobalPoseId(2, 0), bad).ok());
  bad = v;
  std::swap(bad.entries[0], bad.entries[1]);  // unsorted
  EXPECT_FALSE(db.Add(GlobalPoseId(2, 1), bad).ok());
  bad = v;
  bad.entries[0].weight = NAN;
  EXPECT_FALSE(db.Add(GlobalPoseId(2, 2), bad).ok());
  EXPECT_EQ(db.size(), 1u);

  for (int p = 0; p < 10; ++p)
    ASSERT_TRUE(db.Add(GlobalPoseId(0, p), RandomBow(rng, 100, 20)).ok());
  QueryFilter f;
  f.exclude_robot = RobotId(1);
  for (const auto& r : db.Query(v, 100, f)) EXPECT_NE(r.id.robot, RobotId(1));
  f = {};
  f.recent_robot = RobotId(0);
  f.max_recent_pose = 4;
  for (const auto& r : db.Query(v, 100, f)) {
    if (r.id.robot == RobotId(0)) {
      EXPECT_LE(r.id.pose.value(), 4u);
    }
  }
  EXPECT_EQ(db.PosesOf(RobotId(0)).size(), 10u);
  EXPECT_EQ(db.PreviousOf(GlobalPoseId(0, 7)), GlobalPoseId(0, 6));
  EXPECT_FALSE(db.PreviousOf(GlobalPoseId(0, 0)).has_value());
  EXPECT_TRUE(db.Query(BowVector{}, 10).empty());
}

}  // namespace
}  // namespace chorus::vision
