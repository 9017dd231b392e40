#include "chorus/comms/memory_transport.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <queue>

#include "core.h"

namespace chorus::comms {

bool MemoryNetworkOptions::IsValid(std::string* why) const {
  if (!(connect_delay_s >= 0) || !std::isfinite(connect_delay_s)) {
    if (why) *why = "connect_delay_s must be >= 0";
    return false;
  }
  return true;
}

using internal::DriverEvent;
using internal::DriverLinkCounters;

struct MemoryNetwork::Impl {
  struct InFlight {
    int64_t release_ns;
    uint64_t order;
    RobotId from;
    uint64_t conn;
    std::vector<uint8_t> bytes;
    bool operator>(const InFlight& o) const {
      return release_ns != o.release_ns ? release_ns > o.release_ns : order > o.order;
    }
  };
  struct Endpoint {
    bool alive = false;
    FaultProfile faults;
    std::map<RobotId, bool> allowed;
    std::priority_queue<InFlight, std::vector<InFlight>, std::greater<InFlight>> inbox;
    std::vector<DriverEvent> events;
  };
  struct Conn {
    uint64_t id = 0;
    bool up = false;
    int64_t up_at_ns = 0;
  };
  struct Directed {
    std::unique_ptr<LinkShaper> shaper;
    uint64_t bytes = 0, datagrams = 0;
    bool override_faults = false;
    FaultProfile faults;
  };

  const Clock* clock;
  MemoryNetworkOptions options;
  std::mutex mu;
  std::condition_variable cv;
  std::map<RobotId, Endpoint> endpoints;
  std::map<std::pair<RobotId, RobotId>, Conn> conns;  // (min, max)
  std::map<std::pair<RobotId, RobotId>, Directed> links;  // (from, to)
  uint64_t next_conn = 1, next_order = 1;

  static std::pair<RobotId, RobotId> Key(RobotId a, RobotId b) {
    return a < b ? std::make_pair(a, b) : std::make_pair(b, a);
  }
  Directed& Link(RobotId from, RobotId to) {
    Directed& d = links[{from, to}];
    if (!d.shaper) {
      const FaultProfile f = d.override_faults ? d.faults : endpoints[to].faults;
      d.shaper = std::make_unique<LinkShaper>(f, (uint64_t{from.value()} << 32) ^ to.value() ^ 0x5bd1e995);
    }
    return d;
  }
  void Update(RobotId a, RobotId b, int64_t t) {
    auto key = Key(a, b);
    Endpoint& ea = endpoints[a];
    Endpoint& eb = endpoints[b];
    const bool want = ea.alive && eb.alive && ea.allowed[b] && eb.allowed[a];
    auto it = conns.find(key);
    if (want && it == conns.end()) {
      conns[key] = Conn{next_conn++, false, t + SecondsToNs(options.connect_delay_s)};
    } else if (!want && it != conns.end()) {
      if (it->second.up) {
        if (ea.alive) ea.events.push_back({DriverEvent::Kind::kDisconnected, b, {}});
        if (eb.alive) eb.events.push_back({DriverEvent::Kind::kDisconnected, a, {}});
      }
      conns.erase(it);
    }
  }
};

namespace {

class MemoryDriver final : public internal::LinkDriver {
 public:
  MemoryDriver(std::shared_ptr<MemoryNetwork::Impl> hub, RobotId self) : hub_(std::move(hub)), self_(self) {}
  ~MemoryDriver() override { Shutdown(); }

  void SetLinkAllowed(RobotId peer, bool allowed, int64_t t_ns) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    hub_->endpoints[self_].allowed[peer] = allowed;
    hub_->Update(self_, peer, t_ns);
  }
  void Reset(RobotId peer) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    auto& allowed = hub_->endpoints[self_].allowed[peer];
    const bool was = allowed;
    const int64_t t = hub_->clock->NowNs();
    allowed = false;
    hub_->Update(self_, peer, t);
    allowed = was;
    hub_->Update(self_, peer, t);
  }
  bool Send(RobotId peer, std::vector<uint8_t> frame) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    auto c = hub_->conns.find(MemoryNetwork::Impl::Key(self_, peer));
    if (c == hub_->conns.end() || !c->second.up) return false;
    const int64_t now = hub_->clock->NowNs();
    auto& d = hub_->Link(self_, peer);
    releases_.clear();
    d.shaper->Admit(now, frame.size(), true, &releases_);
    d.bytes += frame.size();
    d.datagrams += 1;
    auto& inbox = hub_->endpoints[peer].inbox;
    for (size_t i = 0; i < releases_.size(); ++i)
      inbox.push({releases_[i], hub_->next_order++, self_, c->second.id,
                  i + 1 == releases_.size() ? std::move(frame) : frame});
    hub_->cv.notify_all();
    return true;
  }
  // Frames go onto the simulated wire at once.
  uint64_t QueuedBytes(RobotId) const override { return 0; }
  void Wait(int64_t max_wait_ns) override {
    if (hub_->clock->Rate() <= 0 || max_wait_ns <= 0) return;
    std::unique_lock<std::mutex> lock(hub_->mu);
    const int64_t now = hub_->clock->NowNs();
    int64_t until = now + max_wait_ns;
    auto& e = hub_->endpoints[self_];
    if (!e.events.empty()) return;
    if (!e.inbox.empty()) until = std::min(until, e.inbox.top().release_ns);
    for (const auto& [key, c] : hub_->conns)
      if (!c.up && (key.first == self_ || key.second == self_)) until = std::min(until, c.up_at_ns);
    if (until <= now) return;
    const double real_ns = static_cast<double>(until - now) / hub_->clock->Rate();
    hub_->cv.wait_for(lock, std::chrono::nanoseconds(static_cast<int64_t>(real_ns)));
  }
  void Service(int64_t t_ns, std::vector<DriverEvent>* events) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    for (auto& [key, c] : hub_->conns) {
      if (c.up || t_ns < c.up_at_ns) continue;
      c.up = true;
      for (RobotId r : {key.first, key.second}) {
        auto& ep = hub_->endpoints[r];
        if (ep.alive)
          ep.events.push_back({DriverEvent::Kind::kConnected, r == key.first ? key.second : key.first, {}});
      }
    }
    auto& e = hub_->endpoints[self_];
    for (DriverEvent& ev : e.events) events->push_back(std::move(ev));
    e.events.clear();
    while (!e.inbox.empty() && e.inbox.top().release_ns <= t_ns) {
      MemoryNetwork::Impl::InFlight f = std::move(const_cast<MemoryNetwork::Impl::InFlight&>(e.inbox.top()));
      e.inbox.pop();
      auto c = hub_->conns.find(MemoryNetwork::Impl::Key(self_, f.from));
      if (c == hub_->conns.end() || c->second.id != f.conn || !c->second.up) continue;
      received_[f.from].first += f.bytes.size();
      received_[f.from].second += 1;
      events->push_back({DriverEvent::Kind::kFrame, f.from, std::move(f.bytes)});
    }
  }
  DriverLinkCounters Counters(RobotId peer) const override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    DriverLinkCounters c;
    auto out = hub_->links.find({self_, peer});
    if (out != hub_->links.end()) {
      c.bytes_sent = out->second.bytes;
      c.datagrams_sent = out->second.datagrams;
    }
    auto in = hub_->links.find({peer, self_});
    if (in != hub_->links.end()) {
      // Socket-level receive counts are before injection, as for ENet.
      c.bytes_received = in->second.bytes;
      c.datagrams_received = in->second.datagrams;
      if (in->second.shaper) c.injected = in->second.shaper->counters();
    }
    return c;
  }
  void HostCounters(StatsSnapshot* s) const override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    for (const auto& [key, d] : hub_->links) {
      if (key.first == self_) {
        s->host_bytes_sent += d.bytes;
        s->host_datagrams_sent += d.datagrams;
      }
      if (key.second == self_) {
        s->host_bytes_received += d.bytes;
        s->host_datagrams_received += d.datagrams;
      }
    }
  }
  void Shutdown() override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    auto& e = hub_->endpoints[self_];
    if (!e.alive) return;
    e.alive = false;
    const int64_t t = hub_->clock->NowNs();
    for (auto& [peer, allowed] : e.allowed) hub_->Update(self_, peer, t);
    e.events.clear();
    while (!e.inbox.empty()) e.inbox.pop();
  }

 private:
  std::shared_ptr<MemoryNetwork::Impl> hub_;
  RobotId self_;
  std::map<RobotId, std::pair<uint64_t, uint64_t>> received_;
  std::vector<int64_t> releases_;
};

}  // namespace

MemoryNetwork::MemoryNetwork(const Clock* clock, MemoryNetworkOptions options)
    : impl_(std::make_shared<Impl>()) {
  impl_->clock = clock;
  impl_->options = options;
}

MemoryNetwork::~MemoryNetwork() = default;

void MemoryNetwork::SetLinkFaults(RobotId from, RobotId to, const FaultProfile& faults) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  auto& d = impl_->links[{from, to}];
  d.override_faults = true;
  d.faults = faults;
  d.shaper = std::make_unique<LinkShaper>(faults, (uint64_t{from.value()} << 32) ^ to.value() ^ 0x5bd1e995);
}

Result<std::unique_ptr<Transport>> MemoryNetwork::CreateEndpoint(const TransportOptions& options) {
  std::string why;
  if (!impl_->options.IsValid(&why)) return InvalidArgument("memory network: " + why);
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    if (impl_->endpoints[options.self].alive)
      return FailedPrecondition("memory network: robot " + std::to_string(options.self.value()) +
                                " already has a live endpoint");
  }
  CHORUS_ASSIGN_OR_RETURN(auto core, internal::TransportCore::Create(options, impl_->clock));
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    auto& e = impl_->endpoints[options.self];
    e = Impl::Endpoint{};
    e.alive = true;
    e.faults = options.faults;
    for (auto& [key, d] : impl_->links)
      if (key.second == options.self && !d.override_faults) d.shaper.reset();
  }
  core->SetDriver(std::make_unique<MemoryDriver>(impl_, options.self));
  return std::unique_ptr<Transport>(std::move(core));
}

}  // namespace chorus::comms
