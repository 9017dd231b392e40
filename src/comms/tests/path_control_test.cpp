// PathControl: the retransmission timeout under a standing queue and the base-RTT history.
#include "chorus/comms/path_control.h"

#include <gtest/gtest.h>

namespace chorus::comms {
namespace {

constexpr int64_t kSecondNs = 1'000'000'000;

TEST(PathControl, TimeoutNeverUndercutsAQueueTheRttHasSeen) {
  PathOptions o;  // max_rto_s = 4
  PathControl p(o, 1200, 0.01);
  int64_t t = 0;
  for (int i = 0; i < 50; ++i, t += kSecondNs / 10) p.OnRttSample(37.0, t);
  // A 37 s RTT (a full 512 kB queue at 13.9 kB/s): the timeout must wait for it.
  EXPECT_GE(p.rto_s(), 37.0);
  // Silence (a stall) still backs off from there, not from max_rto_s down.
  p.OnTimeout(t);
  EXPECT_GE(p.rto_s(), 37.0);
  // A short RTT keeps the usual clamp to [min_rto_s, max_rto_s].
  PathControl q(o, 1200, 0.01);
  q.OnRttSample(0.001, 0);
  EXPECT_DOUBLE_EQ(q.rto_s(), o.min_rto_s);
  for (int i = 0; i < 10; ++i) q.OnTimeout(0);
  EXPECT_DOUBLE_EQ(q.rto_s(), o.min_rto_s * o.max_backoff);
}

// Feeds one ack per 100 ms for `seconds` with the given RTT; window-limited throughout.
void Drive(PathControl* p, int64_t* t, double seconds, double rtt) {
  for (int i = 0; i < static_cast<int>(seconds * 10); ++i, *t += kSecondNs / 10) {
    p->OnRttSample(rtt, *t);
    p->OnWindowLimited();
    p->OnAcked(1200, *t);
  }
}

TEST(PathControl, AStandingQueueOfAMinuteStillShrinksTheWindow) {
  PathOptions o;
  PathControl p(o, 1200, 0.01);
  int64_t t = 0;
  Drive(&p, &t, 5, 0.002);  // the empty path: base RTT 2 ms
  const uint64_t grown = p.window_bytes();
  EXPECT_GT(grown, o.initial_window_bytes);
  // A queue of 3 s that lasts a minute: the base must not drift up to it.
  Drive(&p, &t, 60, 3.0);
  EXPECT_NEAR(p.stats().base_rtt_s, 0.002, 1e-9);
  EXPECT_NEAR(p.stats().queue_delay_s, 3.0 - 0.002, 1e-9);
  EXPECT_EQ(p.window_bytes(), o.min_window_bytes);
  // Two minutes later the old minimum has aged out: a route that really got slower is
  // accepted as the new base.
  Drive(&p, &t, 130, 3.0);
  EXPECT_NEAR(p.stats().base_rtt_s, 3.0, 1e-9);
  EXPECT_NEAR(p.stats().queue_delay_s, 0.0, 1e-9);
}

TEST(PathControl, ResetForgetsTheBase) {
  PathOptions o;
  PathControl p(o, 1200, 0.01);
  int64_t t = 0;
  Drive(&p, &t, 2, 0.002);
  p.Reset();
  EXPECT_EQ(p.window_bytes(), o.initial_window_bytes);
  Drive(&p, &t, 1, 0.5);
  EXPECT_NEAR(p.stats().base_rtt_s, 0.5, 1e-9);
}

}  // namespace
}  // namespace chorus::comms
