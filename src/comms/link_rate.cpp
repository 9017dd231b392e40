#include "chorus/comms/link_rate.h"

#include <algorithm>
#include <cmath>

namespace chorus::comms {
namespace {

constexpr int64_t kBucketNs = 10'000'000'000;

}  // namespace

bool LinkRateOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  if (!pos(target_queue_delay_s)) return fail("adaptive pacing: target_queue_delay_s must be > 0");
  if (!(decrease_factor > 0 && decrease_factor < 1))
    return fail("adaptive pacing: decrease_factor must be in (0, 1)");
  if (!(increase_factor > 1 && std::isfinite(increase_factor)))
    return fail("adaptive pacing: increase_factor must be > 1");
  if (!pos(rate_window_s)) return fail("adaptive pacing: rate_window_s must be > 0");
  if (!pos(min_rate_bytes_per_s) || min_rate_bytes_per_s < 1000)
    return fail("adaptive pacing: min_rate_bytes_per_s must be >= 1000");
  return true;
}

void DelayFilter::Reset() {
  recent_n_ = 0;
  base_set_.fill(false);
  base_n_ = 0;
  bucket_start_ns_ = -1;
}

void DelayFilter::Add(double d, int64_t now_ns) {
  if (!std::isfinite(d)) return;
  recent_[recent_n_ % recent_.size()] = d;
  ++recent_n_;
  if (bucket_start_ns_ < 0 || now_ns - bucket_start_ns_ >= kBucketNs) {
    const size_t i = base_n_ % base_.size();
    base_[i] = d;
    base_set_[i] = true;
    ++base_n_;
    bucket_start_ns_ = now_ns;
  } else {
    double& cur = base_[(base_n_ - 1) % base_.size()];
    cur = std::min(cur, d);
  }
}

double DelayFilter::queue_delay_s() const {
  const size_t n = std::min(recent_n_, recent_.size());
  if (n == 0) return 0.0;
  double base = 0;
  bool have = false;
  for (size_t i = 0; i < base_.size(); ++i)
    if (base_set_[i] && (!have || base_[i] < base)) {
      base = base_[i];
      have = true;
    }
  const double cur =
      *std::min_element(recent_.begin(), recent_.begin() + static_cast<std::ptrdiff_t>(n));
  return std::max(0.0, cur - base);
}

void LinkRateControl::Reset() {
  incoming_.Reset();
  reports_.clear();
  outgoing_queue_delay_s_ = 0;
  delivery_rate_ = 0;
  rate_ = 0;
  last_report_ns_ = -1;
}

void LinkRateControl::OnPeerHeartbeat(int64_t peer_sent_ns, int64_t now_ns) {
  // Clock offset included; it cancels against the base.
  incoming_.Add(static_cast<double>(now_ns - peer_sent_ns) * 1e-9, now_ns);
}

void LinkRateControl::OnReport(double queue_delay_s, uint64_t bytes_received, int64_t now_ns) {
  if (!std::isfinite(queue_delay_s) || queue_delay_s < 0) return;
  // A smaller count: the peer restarted and counts from 0 again.
  if (!reports_.empty() && bytes_received < reports_.back().received) reports_.clear();
  const double since_s =
      last_report_ns_ >= 0 ? std::min(1.0, static_cast<double>(now_ns - last_report_ns_) * 1e-9) : 0.0;
  last_report_ns_ = now_ns;
  reports_.push_back({now_ns, bytes_received, sent_});
  const int64_t window_ns = static_cast<int64_t>(options_.rate_window_s * 1e9);
  while (reports_.size() > 2 && now_ns - reports_[1].t_ns >= window_ns) reports_.pop_front();
  outgoing_queue_delay_s_ = queue_delay_s;
  const Report& old = reports_.front();
  const double dt = static_cast<double>(now_ns - old.t_ns) * 1e-9;
  if (dt < 0.5 * options_.rate_window_s) return;  // not enough history to act on
  delivery_rate_ = static_cast<double>(bytes_received - old.received) / dt;
  const double sent_rate = static_cast<double>(sent_ - old.sent) / dt;
  const double target = options_.target_queue_delay_s;
  if (queue_delay_s > 2 * target) {
    // A long queue is drained faster: x0.85 at 0.1 s, x0.6 at 1 s, x0.5 from 1.4 s on.
    const double factor = std::max(0.5, options_.decrease_factor - 0.25 * queue_delay_s);
    double r = std::max(options_.min_rate_bytes_per_s, factor * delivery_rate_);
    if (rate_ > 0) r = std::min(r, rate_);
    if (r != rate_) ++decreases_;
    rate_ = r;
  } else if (queue_delay_s < target && rate_ > 0) {
    rate_ *= std::pow(options_.increase_factor, since_s);
    if (rate_ > 2 * std::max(sent_rate, options_.min_rate_bytes_per_s)) rate_ = 0;
  }
}

}  // namespace chorus::comms
