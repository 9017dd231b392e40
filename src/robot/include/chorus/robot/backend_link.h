#pragma once
// Carries one robot's distributed back-end (distributed::Agent) over the comms transport.
//
// Every envelope the agent emits is encoded (distributed/codec.h) and published on one reliable
// topic at the highest priority (7), so that keyframe and other bulk traffic on lower
// priorities never delays it on a link; what arrives is decoded, checked (the transport
// authenticated the origin; the envelope's sender is the origin and its recipient this robot)
// and handed to the agent. The robots the transport can reach (directly or through relays)
// become the agent's reachable set, and a peer whose process restarted is briefly taken out of
// it so that the agent resends it everything (public poses) it needs. Bad bytes from the
// network are counted and logged with their origin and topic, never crash, never reach the
// agent.
//
//   BackendLink link(transport.get(), &agent, {});
//   CHORUS_RETURN_IF_ERROR(link.Start());
//   while (running) { transport->Poll(0.005); CHORUS_RETURN_IF_ERROR(link.Step(now_s)); }

#include <map>
#include <set>
#include <string>

#include "chorus/comms/transport.h"
#include "chorus/distributed/agent.h"

namespace chorus::robot {

struct BackendLinkOptions {
  // Topic of the back-end's envelopes (same on every robot).
  std::string topic = "backend";
  // Link priority 0..7; 7 (the highest) so that back-end messages go first.
  int priority = 7;
  // Largest encoded envelope accepted (a leader's reduced systems of big clusters can be MBs).
  size_t max_message_bytes = 16u << 20;
  // Per-link budget of the topic in bytes/s; 0 = unlimited (the back-end is small and urgent).
  double budget_bytes_per_s = 0.0;
  // Envelopes to robots the transport cannot reach now are dropped (and counted), as the
  // in-process driver does: the agents' protocol tolerates loss, and queueing rounds' messages
  // for a disconnected robot would only deliver stale ones later.
  bool drop_unreachable = true;
  // Robots of the roster that are not back-end peers (the base station of the centralized
  // baseline): never in the agent's reachable set, so rounds do not wait for their status.
  std::set<RobotId> ignored_peers;

  bool IsValid(std::string* why) const;
};

struct BackendLinkStats {
  uint64_t sent_messages = 0, sent_bytes = 0;
  uint64_t received_messages = 0, received_bytes = 0;
  uint64_t undeliverable = 0;      // addressed to an unreachable robot (dropped)
  uint64_t undecodable = 0;        // bytes that did not decode (dropped)
  uint64_t misaddressed = 0;       // decoded, but not from the origin / not for this robot
  uint64_t publish_failures = 0;   // the transport refused (outbox full, ...)
  uint64_t reachability_changes = 0;
  uint64_t peer_restarts = 0;
  std::map<std::string, uint64_t> sent_bytes_by_kind;
  std::string last_error;  // the last dropped message: why, origin and topic
};

class BackendLink {
 public:
  // Both must outlive the link.
  BackendLink(comms::Transport* transport, distributed::Agent* agent,
              BackendLinkOptions options = {});

  // Registers the topic. Errors: invalid options, the transport refusing the topic.
  Status Start();
  // Hands received envelopes to the agent, updates its reachable set, ticks it and publishes
  // its outbox. Call after every transport Poll. Errors only for a broken transport.
  Status Step(double now_s);
  // From now on `peer` is not a back-end peer (it left the team): out of the agent's reachable
  // set at the next Step, as options().ignored_peers, so that no round waits for it.
  void IgnorePeer(RobotId peer) { options_.ignored_peers.insert(peer); }

  const BackendLinkStats& stats() const { return stats_; }
  const std::set<RobotId>& reachable() const { return reachable_; }
  // Robots whose process restarted (transport kRestarted events) seen by the last Step.
  const std::set<RobotId>& restarted() const { return restarted_; }

 private:
  void Receive(double now_s);
  void Publish();

  comms::Transport* transport_;
  distributed::Agent* agent_;
  BackendLinkOptions options_;
  bool started_ = false;
  std::set<RobotId> reachable_;
  std::set<RobotId> restarted_;
  BackendLinkStats stats_;
};

}  // namespace chorus::robot
