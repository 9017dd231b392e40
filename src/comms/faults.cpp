#include "chorus/comms/faults.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "chorus/comms/clock.h"

namespace chorus::comms {

bool FaultProfile::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  auto prob = [](double p) { return std::isfinite(p) && p >= 0.0 && p <= 1.0; };
  if (!prob(loss) || loss >= 1.0) return fail("loss must be in [0, 1)");
  if (!prob(duplicate)) return fail("duplicate must be in [0, 1]");
  if (!prob(reorder)) return fail("reorder must be in [0, 1]");
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!nonneg(reorder_delay_s)) return fail("reorder_delay_s must be >= 0");
  if (!nonneg(delay_base_s)) return fail("delay_base_s must be >= 0");
  if (!nonneg(delay_jitter_s)) return fail("delay_jitter_s must be >= 0");
  if (!nonneg(delay_max_s)) return fail("delay_max_s must be >= 0");
  if (delay_max_s > 0 && delay_base_s > delay_max_s) return fail("delay_base_s must be <= delay_max_s");
  if (!nonneg(stall_rate_per_min)) return fail("stall_rate_per_min must be >= 0");
  if (stall_rate_per_min > 0 && delay_max_s <= 0) return fail("stalls need delay_max_s > 0");
  if (!prob(stall_min_fraction)) return fail("stall_min_fraction must be in [0, 1]");
  if (!nonneg(bandwidth_bytes_per_s)) return fail("bandwidth_bytes_per_s must be >= 0");
  if (queue_limit_bytes < 2048) return fail("queue_limit_bytes must be >= 2048");
  return true;
}

bool FaultProfile::IsIdentity() const {
  return loss == 0 && duplicate == 0 && reorder == 0 && delay_base_s == 0 && delay_jitter_s == 0 &&
         stall_rate_per_min == 0 && bandwidth_bytes_per_s == 0;
}

std::string FaultProfile::ToString() const {
  std::ostringstream os;
  os << "loss=" << loss << " dup=" << duplicate << " reorder=" << reorder << " delay=" << delay_base_s
     << "+exp(" << delay_jitter_s << ")<=" << delay_max_s << "s stalls=" << stall_rate_per_min
     << "/min cap=" << bandwidth_bytes_per_s << "B/s";
  return os.str();
}

LinkShaper::LinkShaper(const FaultProfile& profile, uint64_t seed)
    : profile_(profile), rng_(seed ^ (profile.seed * 0x9E3779B97F4A7C15ull)) {}

bool LinkShaper::DrawLoss() {
  if (profile_.loss <= 0) return false;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < profile_.loss;
}

int64_t LinkShaper::DrawDelayNs() {
  double d = profile_.delay_base_s;
  if (profile_.delay_jitter_s > 0) {
    d += std::exponential_distribution<double>(1.0 / profile_.delay_jitter_s)(rng_);
  }
  if (profile_.delay_max_s > 0) d = std::min(d, profile_.delay_max_s);
  return SecondsToNs(d);
}

void LinkShaper::AdvanceStalls(int64_t t_ns) {
  if (profile_.stall_rate_per_min <= 0) return;
  const double rate_per_s = profile_.stall_rate_per_min / 60.0;
  if (next_stall_start_ns_ < 0) {
    next_stall_start_ns_ =
        t_ns + SecondsToNs(std::exponential_distribution<double>(rate_per_s)(rng_));
  }
  while (t_ns >= next_stall_start_ns_) {
    const double len = std::uniform_real_distribution<double>(
        profile_.stall_min_fraction * profile_.delay_max_s, profile_.delay_max_s)(rng_);
    stall_end_ns_ = std::max(stall_end_ns_, next_stall_start_ns_ + SecondsToNs(len));
    ++counters_.stalls;
    next_stall_start_ns_ =
        stall_end_ns_ + SecondsToNs(std::exponential_distribution<double>(rate_per_s)(rng_));
  }
}

void LinkShaper::Admit(int64_t t_ns, size_t bytes, bool allow_dup_reorder,
                       std::vector<int64_t>* releases) {
  ++counters_.admitted;
  counters_.admitted_bytes += bytes;
  AdvanceStalls(t_ns);
  if (allow_dup_reorder && DrawLoss()) {
    ++counters_.lost;
    return;
  }
  // Bottleneck: serialization at bandwidth_bytes_per_s behind what is already queued.
  int64_t depart = t_ns;
  if (profile_.bandwidth_bytes_per_s > 0) {
    if (QueuedBytes(t_ns) + bytes > profile_.queue_limit_bytes) {
      ++counters_.queue_dropped;
      return;
    }
    const int64_t start = std::max(t_ns, bottleneck_free_ns_);
    depart = start + SecondsToNs(static_cast<double>(bytes) / profile_.bandwidth_bytes_per_s);
    bottleneck_free_ns_ = depart;
  }
  const int copies =
      allow_dup_reorder && profile_.duplicate > 0 &&
              std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < profile_.duplicate
          ? 2
          : 1;
  if (copies == 2) ++counters_.duplicated;
  for (int c = 0; c < copies; ++c) {
    int64_t release = depart + DrawDelayNs();
    if (allow_dup_reorder && profile_.reorder > 0 &&
        std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < profile_.reorder) {
      release += SecondsToNs(profile_.reorder_delay_s);
      ++counters_.reordered;
    }
    if (stall_end_ns_ > t_ns && release < stall_end_ns_) {
      release = stall_end_ns_;
      ++counters_.stalled;
    }
    releases->push_back(release);
  }
}

size_t LinkShaper::QueuedBytes(int64_t t_ns) const {
  if (profile_.bandwidth_bytes_per_s <= 0 || bottleneck_free_ns_ <= t_ns) return 0;
  return static_cast<size_t>(NsToSeconds(bottleneck_free_ns_ - t_ns) *
                             profile_.bandwidth_bytes_per_s);
}

}  // namespace chorus::comms
