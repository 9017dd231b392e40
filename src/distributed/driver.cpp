#include "chorus/distributed/driver.h"

#include <numeric>

#include "chorus/common/check.h"
#include "chorus/distributed/codec.h"

namespace chorus::distributed {

InMemoryDriver::InMemoryDriver(std::vector<Agent*> agents, DriverOptions options)
    : agents_(std::move(agents)), options_(options) {
  std::set<RobotId> ids;
  for (Agent* a : agents_) CHORUS_CHECK_MSG(ids.insert(a->id()).second, "duplicate agent id");
  links_ = [](RobotId, RobotId, double) { return true; };
}

void InMemoryDriver::SetLinks(Links links) { links_ = std::move(links); }

void InMemoryDriver::SetResponsive(RobotId robot, bool responsive) {
  if (responsive) unresponsive_.erase(robot);
  else unresponsive_.insert(robot);
}

Agent* InMemoryDriver::Find(RobotId id) {
  for (Agent* a : agents_)
    if (a->id() == id) return a;
  return nullptr;
}

void InMemoryDriver::UpdateReachability() {
  const size_t n = agents_.size();
  std::vector<size_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      if (links_(agents_[i]->id(), agents_[j]->id(), now_)) parent[find(i)] = find(j);
  reachable_.clear();
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j)
      if (i != j && find(i) == find(j)) reachable_[agents_[i]->id()].insert(agents_[j]->id());
}

void InMemoryDriver::Collect(Agent* agent) {
  for (Envelope& e : agent->TakeOutbox()) {
    ++traffic_.messages;
    if (options_.count_bytes) {
      const size_t bytes = EncodedSize(e.message);
      traffic_.bytes += bytes;
      traffic_.bytes_by_kind[MessageName(e.message)] += bytes;
      uint64_t round = 0;
      std::visit(
          [&](const auto& m) {
            if constexpr (requires { m.round_id; }) round = m.round_id;
          },
          e.message);
      if (round) traffic_.bytes_by_round[round] += bytes;
    }
    if (!reachable_[e.from].count(e.to)) {
      ++traffic_.undeliverable;
      continue;
    }
    queue_.push_back({now_ + options_.latency_s, std::move(e)});
  }
}

double InMemoryDriver::Run(double duration_s, const std::function<bool(double)>& stop) {
  const double end = now_ + duration_s;
  while (now_ < end) {
    if (stop && stop(now_)) break;
    now_ += options_.tick_s;
    UpdateReachability();
    for (Agent* a : agents_) {
      if (unresponsive_.count(a->id())) continue;
      a->SetReachable(reachable_[a->id()], now_);
      a->Tick(now_);
      Collect(a);
    }
    // Deliver everything due; with zero latency, replies within the same tick too.
    size_t guard = 0;
    while (!queue_.empty() && queue_.front().t <= now_ + 1e-12 && guard++ < 10'000'000) {
      Pending p = std::move(queue_.front());
      queue_.pop_front();
      Agent* to = Find(p.envelope.to);
      if (!to || unresponsive_.count(p.envelope.to)) {
        ++traffic_.undeliverable;
        continue;
      }
      to->Handle(p.envelope, now_);
      Collect(to);
    }
  }
  return now_;
}

double InMemoryDriver::RunUntilQuiet(double max_s, double settle_s) {
  const double start = now_;
  double quiet_since = now_;
  size_t rounds_seen = 0;
  auto total_rounds = [&] {
    size_t n = 0;
    for (Agent* a : agents_) n += a->led_rounds().size();
    return n;
  };
  return Run(max_s, [&](double t) {
    bool busy = !queue_.empty();
    for (Agent* a : agents_)
      if (!unresponsive_.count(a->id()) && (a->in_round() || a->awaits_restart_round(t)))
        busy = true;
    const size_t r = total_rounds();
    if (busy || r != rounds_seen || t == start) {
      quiet_since = t;
      rounds_seen = r;
      return false;
    }
    return t - quiet_since >= settle_s;
  });
}

}  // namespace chorus::distributed
