#include "chorus/frontend/options.h"

#include <cmath>
#include <sstream>

namespace chorus::frontend {

bool FrontendOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (bow_every_n == 0) return fail("bow_every_n must be >= 1");
  if (max_bow_per_message == 0 || max_bow_per_message > 4096) {
    return fail("max_bow_per_message must be in [1, 4096]");
  }
  if (!(bow_flush_period_s >= 0) || !std::isfinite(bow_flush_period_s)) {
    return fail("bow_flush_period_s must be finite and >= 0");
  }
  if (!positive(bow_heartbeat_period_s)) return fail("bow_heartbeat_period_s must be > 0");
  if (!positive(resend_period_s)) return fail("resend_period_s must be > 0");
  if (max_resend_vectors == 0) return fail("max_resend_vectors must be >= 1");
  std::string sub;
  if (!place.IsValid(&sub)) return fail("place: " + sub);
  if (max_candidates_per_query == 0) return fail("max_candidates_per_query must be >= 1");
  if (!verification.IsValid(&sub)) return fail("verification: " + sub);
  if (verification.mode != vision::VerificationMode::kMonoThenStereo) {
    return fail("verification.mode must be mono-then-stereo (loop closures must be metric)");
  }
  if (max_candidate_queue == 0) return fail("max_candidate_queue must be >= 1");
  if (max_keyframe_requests_in_flight == 0) {
    return fail("max_keyframe_requests_in_flight must be >= 1");
  }
  if (!positive(keyframe_request_timeout_s)) return fail("keyframe_request_timeout_s must be > 0");
  if (max_keyframe_attempts < 1) return fail("max_keyframe_attempts must be >= 1");
  if (max_intra_verifications_per_tick == 0) {
    return fail("max_intra_verifications_per_tick must be >= 1");
  }
  if (!positive(loop_closure_resend_s)) return fail("loop_closure_resend_s must be > 0");
  if (max_own_keyframes == 0) return fail("max_own_keyframes must be >= 1");
  if (max_published_kept == 0) return fail("max_published_kept must be >= 1");
  if (max_peer_vectors == 0) return fail("max_peer_vectors must be >= 1");
  if (!coarsening.IsValid(&sub)) return fail(sub);
  return true;
}

uint64_t FrontendStats::BytesSent() const {
  uint64_t b = 0;
  for (const MessageCounter& c : sent) b += c.bytes;
  return b;
}

std::string FrontendStats::TrafficReport() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  auto list = [&](const char* label, const std::array<MessageCounter, kNumMessageTypes>& c) {
    s << label << ":";
    bool any = false;
    for (size_t i = 0; i < kNumMessageTypes; ++i) {
      if (c[i].messages == 0) continue;
      s << (any ? ", " : " ") << MessageName(i) << " " << c[i].messages << " msgs "
        << c[i].bytes / 1000.0 << " kB";
      any = true;
    }
    if (!any) s << " none";
  };
  list("sent", sent);
  s << "; ";
  list("received", received);
  return s.str();
}

std::string FrontendStats::BriefReport() const {
  std::ostringstream s;
  s << "kf " << keyframes_added << ", bow pub " << bow_published << " rx " << bow_received
    << " (missing " << bow_missing << ", recovered " << bow_recovered << "), cand "
    << candidates_queued << ", verified " << verified << "/" << verifications << ", lc intra "
    << loop_closures_intra << " sent " << loop_closures_sent << " acked " << loop_closures_acked
    << " rx " << loop_closures_received << ", dropped msgs " << messages_dropped << ", tx "
    << BytesSent() << " B";
  return s.str();
}

}  // namespace chorus::frontend
