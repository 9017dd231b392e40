#pragma once
// Clocks for the comms layer. Every timer of the transport (heartbeats, retransmissions, injected
// delays, connectivity scenarios) reads one Clock chosen by the application, so experiments can
// replay missions faster than real time and scale all scenario times consistently. ENet's own
// protocol timers (its retransmission timeout) always run in real time.

#include <atomic>
#include <cstdint>

namespace chorus::comms {

class Clock {
 public:
  virtual ~Clock() = default;
  // Nanoseconds on this clock (monotonic, arbitrary origin).
  virtual int64_t NowNs() const = 0;
  // How many clock nanoseconds pass per real nanosecond (1 for real time, 0 for a manual clock
  // that only moves when told). The ENet transport uses it to convert waits to real time.
  virtual double Rate() const = 0;
};

// CLOCK_MONOTONIC: the same origin for every process on one machine, so send timestamps of
// different robot processes on loopback can be compared.
class SteadyClock final : public Clock {
 public:
  int64_t NowNs() const override;
  double Rate() const override { return 1.0; }
};

// origin_ns + rate * (steady_now - start): a mission clock running `rate` times faster than real
// time. Processes that share origin_ns, start_steady_ns and rate agree on the time.
class ScaledClock final : public Clock {
 public:
  ScaledClock(double rate, int64_t start_steady_ns, int64_t origin_ns = 0)
      : rate_(rate), start_steady_ns_(start_steady_ns), origin_ns_(origin_ns) {}
  int64_t NowNs() const override;
  double Rate() const override { return rate_; }

 private:
  double rate_;
  int64_t start_steady_ns_;
  int64_t origin_ns_;
};

// A clock that moves only when the application (or a test) advances it.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(int64_t start_ns = 0) : now_ns_(start_ns) {}
  int64_t NowNs() const override { return now_ns_.load(); }
  double Rate() const override { return 0.0; }
  void Advance(int64_t dt_ns) { now_ns_ += dt_ns; }
  void Set(int64_t t_ns) { now_ns_ = t_ns; }

 private:
  std::atomic<int64_t> now_ns_;
};

constexpr int64_t kNsPerSecond = 1'000'000'000;
constexpr int64_t kNsPerMs = 1'000'000;
inline int64_t SecondsToNs(double s) { return static_cast<int64_t>(s * 1e9); }
inline double NsToSeconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

}  // namespace chorus::comms
