#pragma once
// Disjoint closed ranges [first, last] of chunk numbers, kept merged: what a receiver holds
// beyond its in-order frontier, reported in selective acknowledgements.

#include <cstdint>
#include <iterator>
#include <map>

namespace chorus::comms::internal {

class RangeSet {
 public:
  // Adds x; false if it was already there.
  bool Insert(uint64_t x) {
    auto next = ranges_.upper_bound(x);  // first range starting after x
    if (next != ranges_.begin()) {
      auto prev = std::prev(next);
      if (x <= prev->second) return false;
      if (prev->second + 1 == x) {
        prev->second = x;
        if (next != ranges_.end() && next->first == x + 1) {
          prev->second = next->second;
          ranges_.erase(next);
        }
        return true;
      }
    }
    if (next != ranges_.end() && next->first == x + 1) {
      const uint64_t last = next->second;
      ranges_.erase(next);
      ranges_[x] = last;
      return true;
    }
    ranges_[x] = x;
    return true;
  }
  // Removes every value <= x.
  void EraseUpTo(uint64_t x) {
    while (!ranges_.empty() && ranges_.begin()->first <= x) {
      auto first = ranges_.begin();
      const uint64_t last = first->second;
      ranges_.erase(first);
      if (last > x) {
        ranges_[x + 1] = last;
        break;
      }
    }
  }
  void Clear() { ranges_.clear(); }
  bool empty() const { return ranges_.empty(); }
  // first -> last, ascending.
  const std::map<uint64_t, uint64_t>& ranges() const { return ranges_; }

 private:
  std::map<uint64_t, uint64_t> ranges_;
};

}  // namespace chorus::comms::internal
