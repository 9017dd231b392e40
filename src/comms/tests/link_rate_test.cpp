// LinkRateControl: one-way queueing delay, the rate cut to the delivery rate, growth, release.
#include "chorus/comms/link_rate.h"

#include <gtest/gtest.h>

#include <limits>

namespace chorus::comms {
namespace {

constexpr int64_t kMs = 1'000'000;

TEST(DelayFilter, QueueDelayIsRecentMinimumOverBaseAndTheClockOffsetCancels) {
  DelayFilter f;
  EXPECT_EQ(f.queue_delay_s(), 0.0);
  const double offset = -1234.5;  // the peer's clock is far from ours
  int64_t t = 0;
  for (int i = 0; i < 20; ++i, t += 250 * kMs) f.Add(offset + 0.002, t);
  EXPECT_NEAR(f.queue_delay_s(), 0.0, 1e-9);
  // One late heartbeat (jitter) does not make a queue; three do.
  f.Add(offset + 0.5, t);
  EXPECT_NEAR(f.queue_delay_s(), 0.0, 1e-9);
  f.Add(offset + 0.6, t += 250 * kMs);
  f.Add(offset + 0.7, t += 250 * kMs);
  EXPECT_NEAR(f.queue_delay_s(), 0.5 - 0.002, 1e-9);
  f.Reset();
  EXPECT_EQ(f.queue_delay_s(), 0.0);
}

// The peer reports every 250 ms; the link delivers `delivered` bytes/s of ours.
struct Feed {
  LinkRateControl c;
  int64_t t = 0;
  uint64_t received = 0;
  void Run(double seconds, double queue_s, double delivered, double sent) {
    for (int i = 0; i < static_cast<int>(seconds * 4); ++i) {
      t += 250 * kMs;
      received += static_cast<uint64_t>(delivered / 4);
      c.OnSent(static_cast<size_t>(sent / 4));
      c.OnReport(queue_s, received, t);
    }
  }
};

TEST(LinkRateControl, AQueueCutsTheRateBelowTheDeliveryRateAndItComesBack) {
  Feed f;
  f.Run(2, 0.0, 50e3, 50e3);
  EXPECT_EQ(f.c.rate(), 0.0);  // no queue: no pacing
  // A 14 kB/s bottleneck with a 0.3 s queue: paced below 14 kB/s.
  f.Run(1, 0.3, 14e3, 40e3);
  EXPECT_GT(f.c.rate(), 0.5 * 14e3);
  EXPECT_LT(f.c.rate(), 14e3);
  EXPECT_GE(f.c.decreases(), 1u);
  EXPECT_NEAR(f.c.delivery_rate_bytes_per_s(), 14e3, 1e3);
  // A long queue drains faster: half the delivery rate.
  Feed g;
  g.Run(2, 0.0, 50e3, 50e3);
  g.Run(1, 3.0, 14e3, 40e3);
  EXPECT_NEAR(g.c.rate(), 0.5 * 14e3, 1e3);
  // Between target and twice the target: the rate holds.
  const double held = f.c.rate();
  f.Run(1, 0.07, 14e3, held);
  EXPECT_DOUBLE_EQ(f.c.rate(), held);
  // The queue is gone: the rate grows (x1.5 per second) ...
  f.Run(1, 0.0, held, held);
  EXPECT_NEAR(f.c.rate(), held * 1.5, held * 0.01);
  // ... and pacing stops once the application sends far less than the rate.
  f.Run(3, 0.0, 2e3, 2e3);
  EXPECT_EQ(f.c.rate(), 0.0);
}

TEST(LinkRateControl, NeverBelowTheMinimumAndAPeerRestartStartsOver) {
  Feed f;
  f.Run(2, 0.0, 10e3, 10e3);
  f.Run(2, 5.0, 0.0, 10e3);  // a stall: nothing delivered
  EXPECT_DOUBLE_EQ(f.c.rate(), LinkRateOptions().min_rate_bytes_per_s);
  // The peer restarted (its byte count starts again): no delivery rate from the old count.
  f.received = 0;
  f.Run(0.25, 0.0, 10e3, 10e3);
  EXPECT_DOUBLE_EQ(f.c.rate(), LinkRateOptions().min_rate_bytes_per_s);
  f.c.Reset();
  EXPECT_EQ(f.c.rate(), 0.0);
  // Hostile reports are ignored.
  f.c.OnReport(-1.0, 0, f.t + 1);
  f.c.OnReport(std::numeric_limits<double>::quiet_NaN(), 0, f.t + 2);
  EXPECT_EQ(f.c.rate(), 0.0);
}

TEST(LinkRateOptions, Validation) {
  LinkRateOptions o;
  EXPECT_TRUE(o.IsValid(nullptr));
  std::string why;
  o.decrease_factor = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("decrease_factor"), std::string::npos);
  o = LinkRateOptions();
  o.min_rate_bytes_per_s = 10;
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
}  // namespace chorus::comms
