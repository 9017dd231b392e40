// Cost of the authenticated frame path per message size: SealFrame (HMAC-SHA-512-256) and the
// receive gate (MAC check + replay window) plus protobuf decoding of a Data chunk.
#include <benchmark/benchmark.h>

#include "chorus/comms/frame.h"
#include "chorus/comms/wire.pb.h"
#include "wire_check.h"

namespace chorus::comms {
namespace {

std::string DataBody(size_t n) {
  wire::LinkMessage m;
  auto* d = m.mutable_data();
  d->set_origin(1);
  d->set_destination(0);
  d->set_topic_id(7);
  d->set_reliable(true);
  d->set_stream_epoch(5);
  d->set_seq(1);
  d->set_base_seq(1);
  d->set_message_index(1);
  d->set_chunk_count(1);
  d->set_message_bytes(n);
  d->set_payload(std::string(n, 'x'));
  return m.SerializeAsString();
}

void BM_Seal(benchmark::State& state) {
  const TeamKey key = TeamKeyFromPassphrase("bench");
  const std::string body = DataBody(static_cast<size_t>(state.range(0)));
  FrameHeader h;
  h.sender = RobotId(1);
  h.receiver = RobotId(0);
  h.sender_incarnation = 1;
  for (auto _ : state) {
    ++h.counter;
    benchmark::DoNotOptimize(SealFrame(h, {reinterpret_cast<const uint8_t*>(body.data()), body.size()}, key));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * state.range(0));
}

void BM_OpenAndDecode(benchmark::State& state) {
  const TeamKey key = TeamKeyFromPassphrase("bench");
  const std::string body = DataBody(static_cast<size_t>(state.range(0)));
  FrameHeader h;
  h.sender = RobotId(1);
  h.receiver = RobotId(0);
  h.sender_incarnation = 1;
  h.receiver_incarnation = 9;
  std::vector<std::vector<uint8_t>> frames;
  for (int i = 0; i < 4096; ++i) {
    h.counter = static_cast<uint64_t>(i + 1);
    frames.push_back(SealFrame(h, {reinterpret_cast<const uint8_t*>(body.data()), body.size()}, key));
  }
  size_t i = 0;
  FrameGate gate(RobotId(0), 9, key, 1 << 22);
  for (auto _ : state) {
    if (i == frames.size()) {
      state.PauseTiming();
      gate = FrameGate(RobotId(0), 9, key, 1 << 22);
      i = 0;
      state.ResumeTiming();
    }
    FrameGate::Accepted acc;
    benchmark::DoNotOptimize(gate.Check(frames[i++], &acc));
    wire::LinkMessage m;
    m.ParseFromArray(acc.body.data(), static_cast<int>(acc.body.size()));
    benchmark::DoNotOptimize(internal::CheckLinkMessage(m, 1 << 22, nullptr));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * state.range(0));
}

BENCHMARK(BM_Seal)->Arg(200)->Arg(16 << 10)->Arg(200 << 10);
BENCHMARK(BM_OpenAndDecode)->Arg(200)->Arg(16 << 10)->Arg(200 << 10);

}  // namespace
}  // namespace chorus::comms

BENCHMARK_MAIN();
