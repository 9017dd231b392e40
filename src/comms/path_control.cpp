#include "chorus/comms/path_control.h"

#include <algorithm>
#include <cmath>

namespace chorus::comms {
namespace {

// Base RTT: the minimum over the current and the previous kBaseBuckets - 1 buckets of 10 s
// (2 minutes). A shorter history would take a standing queue that lasts longer than it for the
// path's base and stop seeing it (LEDBAT keeps 10 minutes for the same reason).
constexpr int64_t kBucketNs = 10'000'000'000;

}  // namespace

bool PathOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(initial_rto_s) || !pos(min_rto_s) || !pos(max_rto_s))
    return fail("path: initial_rto_s, min_rto_s and max_rto_s must be > 0");
  if (min_rto_s > max_rto_s) return fail("path: min_rto_s must be <= max_rto_s");
  if (max_backoff < 1 || max_backoff > 1024 || (max_backoff & (max_backoff - 1)) != 0)
    return fail("path: max_backoff must be a power of two in [1, 1024]");
  if (min_window_bytes < 1024) return fail("path: min_window_bytes must be >= 1024");
  if (initial_window_bytes < min_window_bytes || initial_window_bytes > max_window_bytes)
    return fail("path: need min_window_bytes <= initial_window_bytes <= max_window_bytes");
  if (!pos(target_queue_delay_s)) return fail("path: target_queue_delay_s must be > 0");
  return true;
}

PathControl::PathControl(const PathOptions& options, size_t segment_bytes, double ack_delay_s)
    : options_(options),
      segment_(static_cast<double>(std::max<size_t>(segment_bytes, 1))),
      ack_delay_s_(ack_delay_s),
      window_(static_cast<double>(options.initial_window_bytes)) {
  base_.fill(-1);
}

void PathControl::Reset() {
  recent_n_ = 0;
  base_.fill(-1);
  base_n_ = 0;
  bucket_start_ns_ = -1;
  window_ = static_cast<double>(options_.initial_window_bytes);
  slow_start_ = true;
  window_limited_ = false;
  backoff_ = 1;
  last_decrease_ns_ = -1;
}

void PathControl::OnRttSample(double r, int64_t now_ns) {
  if (!std::isfinite(r) || r <= 0) return;
  if (samples_ == 0) {
    srtt_ = r;
    rttvar_ = r / 2;
  } else {
    rttvar_ = 0.75 * rttvar_ + 0.25 * std::abs(srtt_ - r);
    srtt_ = 0.875 * srtt_ + 0.125 * r;
  }
  ++samples_;
  recent_[recent_n_ % recent_.size()] = r;
  ++recent_n_;
  if (bucket_start_ns_ < 0 || now_ns - bucket_start_ns_ >= kBucketNs) {
    base_[base_n_ % base_.size()] = r;
    ++base_n_;
    bucket_start_ns_ = now_ns;
  } else {
    double& cur = base_[(base_n_ - 1) % base_.size()];
    cur = std::min(cur, r);
  }
}

double PathControl::BaseRtt() const {
  double m = -1;
  for (double b : base_)
    if (b >= 0 && (m < 0 || b < m)) m = b;
  return m;
}

double PathControl::CurrentRtt() const {
  const size_t n = std::min(recent_n_, recent_.size());
  if (n == 0) return -1;
  return *std::min_element(recent_.begin(), recent_.begin() + static_cast<std::ptrdiff_t>(n));
}

void PathControl::OnAcked(uint64_t bytes, int64_t now_ns) {
  if (bytes == 0) return;
  backoff_ = 1;
  const bool limited = window_limited_;
  window_limited_ = false;
  const double base = BaseRtt(), cur = CurrentRtt();
  const double b = static_cast<double>(bytes);
  const double target = options_.target_queue_delay_s;
  const double queue = base >= 0 && cur >= 0 ? cur - base : 0.0;
  if (queue <= target) {
    if (limited) window_ += slow_start_ ? b : 2.0 * b * segment_ / window_;
  } else {
    slow_start_ = false;
    const int64_t rtt_ns = static_cast<int64_t>(std::max(srtt_, 0.01) * 1e9);
    if (queue > 2 * target && (last_decrease_ns_ < 0 || now_ns - last_decrease_ns_ >= rtt_ns)) {
      window_ *= 0.7;
      last_decrease_ns_ = now_ns;
    } else {
      window_ -= std::min(1.0, (queue - target) / target) * b * segment_ / window_;
    }
  }
  window_ = std::clamp(window_, static_cast<double>(options_.min_window_bytes),
                       static_cast<double>(options_.max_window_bytes));
}

void PathControl::OnTimeout(int64_t now_ns) {
  (void)now_ns;
  ++timeouts_;
  backoff_ = std::min(options_.max_backoff, 2 * backoff_);
}

double PathControl::rto_s() const {
  double base = options_.initial_rto_s;
  if (samples_ > 0) base = srtt_ + std::max(4 * rttvar_, 0.01) + ack_delay_s_;
  base = std::clamp(base, options_.min_rto_s, options_.max_rto_s);
  const double rto = std::min(options_.max_rto_s, base * backoff_);
  // Never time out a chunk that is merely waiting in a queue the RTT samples have seen: when a
  // capped link's queue holds the RTT above max_rto_s, a clamped timeout would resend every
  // chunk several times into that same queue (congestion collapse: 10x the bytes, seen at a
  // 13.9 kB/s cap). max_rto_s bounds the wait only for silence (stalls, dead routes).
  if (samples_ == 0) return rto;
  return std::max(rto, 1.25 * srtt_ + ack_delay_s_);
}

double PathControl::reorder_window_s() const {
  if (samples_ == 0) return 0.01;
  const double base = BaseRtt();
  const double w = std::max({rttvar_, base > 0 ? base / 4 : 0.0, 0.002});
  return std::min(w, std::max(srtt_, 0.002));
}

PathStats PathControl::stats() const {
  PathStats s;
  s.srtt_s = srtt_;
  s.rttvar_s = rttvar_;
  s.base_rtt_s = std::max(0.0, BaseRtt());
  const double cur = CurrentRtt();
  s.queue_delay_s = cur >= 0 && BaseRtt() >= 0 ? cur - BaseRtt() : 0.0;
  s.rto_s = rto_s();
  s.window_bytes = window_bytes();
  s.backoff = backoff_;
  s.slow_start = slow_start_;
  s.rtt_samples = samples_;
  s.timeouts = timeouts_;
  return s;
}

}  // namespace chorus::comms
