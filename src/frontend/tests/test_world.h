#pragma once
// Test helpers: a small hand-made world of distinct "places" (landmark clusters with ORB-like
// descriptors) that robots visit, giving keyframes on which the real vision code (vocabulary,
// BoW, place recognition, RANSAC verification) runs, with known true poses; and an in-memory
// multi-agent harness with a lossy, reordering, disconnecting link model.

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <vector>

#include "chorus/frontend/agent.h"
#include "chorus/frontend/codec.h"
#include "chorus/geometry/random.h"
#include "chorus/vision/vocabulary.h"

namespace chorus::frontend::testing {

inline vision::Descriptor RandomDescriptor(std::mt19937_64& rng) {
  vision::Descriptor d;
  for (auto& b : d) b = static_cast<uint8_t>(rng() & 0xff);
  return d;
}

inline vision::Descriptor Flip(vision::Descriptor d, int bits, std::mt19937_64& rng) {
  std::uniform_int_distribution<int> bit(0, 255);
  for (int i = 0; i < bits; ++i) {
    const int b = bit(rng);
    d[b / 8] ^= static_cast<uint8_t>(1u << (b % 8));
  }
  return d;
}

// Camera looking along body x: sensor z = body x, sensor x = -body y, sensor y = -body z,
// mounted 0.2 m ahead and 0.5 m above the body origin.
inline Pose3 TestTBodySensor() {
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return Pose3(R, Eigen::Vector3d(0.2, 0, 0.5));
}

struct Landmark {
  Eigen::Vector3d p_world;
  vision::Descriptor descriptor;
};

struct SimKf {
  vision::Keyframe keyframe;
  Pose3 T_world_body;
};

class TestWorld {
 public:
  // `num_places` places 100 m apart along world x, `landmarks` each, ahead of the place origin.
  TestWorld(int num_places, int landmarks, uint64_t seed) : rng_(seed) {
    std::uniform_real_distribution<double> x(5, 14), y(-4, 4), z(-1.0, 2.5);
    places_.resize(num_places);
    for (int p = 0; p < num_places; ++p) {
      for (int i = 0; i < landmarks; ++i) {
        places_[p].push_back({PlaceOrigin(p).t + Eigen::Vector3d(x(rng_), y(rng_), z(rng_)),
                              RandomDescriptor(rng_)});
      }
    }
    camera_ = vision::PinholeCamera{400, 400, 319.5, 239.5, 640, 480};
  }

  static Pose3 PlaceOrigin(int p) { return Pose3::FromXYYaw(100.0 * p, 0, 0); }

  // A robot's keyframes: `per_place` keyframes 0.3 m apart at each place of `route`, each
  // place entered at `entry` (in the place's frame).
  std::vector<SimKf> Route(RobotId robot, const std::vector<int>& route, int per_place,
                           const Pose3& entry = Pose3::Identity()) {
    std::vector<SimKf> out;
    std::normal_distribution<double> lateral(0, 0.3), yaw(0, 0.05);
    for (int p : route) {
      const double y0 = lateral(rng_);
      for (int k = 0; k < per_place; ++k) {
        const Pose3 T = PlaceOrigin(p) * entry * Pose3::FromXYYaw(0.3 * k, y0, yaw(rng_));
        out.push_back({Observe(GlobalPoseId(robot, PoseId(out.size())), T, p), T});
      }
    }
    return out;
  }

  vision::Keyframe Observe(GlobalPoseId id, const Pose3& T_world_body, int place) {
    vision::Keyframe kf;
    kf.id = id;
    kf.t_ns = static_cast<int64_t>(id.pose.value()) * 500000000;
    kf.T_body_sensor = TestTBodySensor();
    kf.camera = camera_;
    const Pose3 T_sensor_world = (T_world_body * kf.T_body_sensor).Inverse();
    std::normal_distribution<double> px(0, 0.5), rel(0, 0.005);
    std::uniform_int_distribution<int> flips(0, 10);
    auto add = [&](const Eigen::Vector3d& p_s, const vision::Descriptor& d) {
      if (p_s.z() < 0.5) return;
      Eigen::Vector2d uv = camera_.Project(p_s);
      if (uv.x() < 2 || uv.x() > 637 || uv.y() < 2 || uv.y() > 477) return;
      uv += Eigen::Vector2d(px(rng_), px(rng_));
      vision::Keypoint k;
      k.x = static_cast<float>(uv.x());
      k.y = static_cast<float>(uv.y());
      k.response = 1.f;
      const Eigen::Vector3d b = camera_.Bearing(uv.x(), uv.y());
      kf.keypoints.push_back(k);
      kf.descriptors.push_back(Flip(d, flips(rng_), rng_));
      kf.bearings.push_back(b.cast<float>());
      const double z = p_s.z() * (1.0 + rel(rng_));
      kf.points_3d.push_back((b * (z / b.z())).cast<float>());
    };
    for (const Landmark& l : places_[place]) add(T_sensor_world * l.p_world, l.descriptor);
    // Clutter: features seen once.
    std::uniform_real_distribution<double> u(-1, 1), depth(3, 10);
    for (int i = 0; i < 30; ++i) {
      const double zz = depth(rng_);
      add(Eigen::Vector3d(u(rng_) * zz * 0.7, u(rng_) * zz * 0.5, zz), RandomDescriptor(rng_));
    }
    return kf;
  }

  // A vocabulary trained on every place's descriptors (and clutter).
  vision::Vocabulary TrainVocabulary() {
    std::vector<std::vector<vision::Descriptor>> images;
    for (const auto& place : places_) {
      std::vector<vision::Descriptor> img;
      for (const Landmark& l : place) img.push_back(Flip(l.descriptor, 5, rng_));
      for (int i = 0; i < 30; ++i) img.push_back(RandomDescriptor(rng_));
      images.push_back(std::move(img));
    }
    vision::VocabularyTrainOptions o;
    o.k = 8;
    o.L = 3;
    Result<vision::Vocabulary> v = vision::Vocabulary::Train(images, o);
    EXPECT_TRUE(v.ok()) << v.status().ToString();
    return std::move(v).value();
  }

 private:
  std::mt19937_64 rng_;
  std::vector<std::vector<Landmark>> places_;
  vision::PinholeCamera camera_;
};

// --- harness ---------------------------------------------------------------------------------

struct LinkModel {
  double loss = 0.0;           // probability that a best-effort message is lost
  double max_delay_s = 0.3;    // uniform delay (reorders messages)
  double duplicate = 0.0;      // probability that a delivered message is delivered twice
  bool lose_reliable = false;  // also lose / duplicate "reliable" topics (no comms guarantee)
  double mean_up_s = 0;        // > 0: random disconnections, exponential up / down periods
  double mean_down_s = 10;
  bool through_bytes = true;  // encode + decode every message (the codec on the path)
};

class Harness {
 public:
  Harness(std::vector<FrontendAgent> agents, const LinkModel& link, uint64_t seed)
      : agents_(std::move(agents)), link_(link), rng_(seed) {
    const size_t n = agents_.size();
    up_.assign(n * n, true);
    next_toggle_.assign(n * n, 0.0);
    received_.resize(n);
    if (link_.mean_up_s > 0) {
      for (size_t i = 0; i < n * n; ++i) next_toggle_[i] = Exp(link_.mean_up_s);
    }
  }

  FrontendAgent& agent(size_t i) { return agents_[i]; }
  size_t size() const { return agents_.size(); }
  // Loop closures each robot got from TakeLoopClosures, in order (duplicates would show here).
  const std::vector<LoopClosure>& received(size_t i) const { return received_[i]; }
  bool LinkUp(size_t a, size_t b) const { return a == b || up_[Pair(a, b)]; }
  void SetDisconnections(bool on) { disconnections_ = on; }

  // Advances to `now_s`: connectivity, deliveries due, ticks, outboxes.
  void Step(double now_s) {
    const size_t n = agents_.size();
    if (link_.mean_up_s > 0 && disconnections_) {
      for (size_t a = 0; a < n; ++a)
        for (size_t b = a + 1; b < n; ++b) {
          const size_t k = Pair(a, b);
          while (next_toggle_[k] <= now_s) {
            up_[k] = !up_[k];
            next_toggle_[k] += Exp(up_[k] ? link_.mean_up_s : link_.mean_down_s);
          }
        }
    } else {
      std::fill(up_.begin(), up_.end(), true);
    }
    for (size_t a = 0; a < n; ++a) {
      std::set<RobotId> reach;
      for (size_t b = 0; b < n; ++b)
        if (b != a && LinkUp(a, b)) reach.insert(RobotId(static_cast<uint32_t>(b)));
      agents_[a].SetReachable(reach, now_s);
    }
    // Deliveries due (in time order; reliable ones wait for the link).
    std::vector<InFlight> still;
    std::sort(flight_.begin(), flight_.end(),
              [](const InFlight& x, const InFlight& y) { return x.due_s < y.due_s; });
    for (InFlight& f : flight_) {
      const size_t to = f.envelope.to.value(), from = f.envelope.from.value();
      if (f.due_s > now_s || (f.reliable && !LinkUp(from, to))) {
        still.push_back(std::move(f));
        continue;
      }
      if (!f.reliable && !LinkUp(from, to)) continue;  // lost with the link
      Deliver(f.envelope, now_s);
    }
    flight_ = std::move(still);
    for (size_t a = 0; a < n; ++a) {
      agents_[a].Tick(now_s);
      Collect(a, now_s);
    }
  }

  void AddKeyframe(size_t robot, const SimKf& kf, double now_s) {
    Status st = agents_[robot].AddKeyframe(kf.keyframe, kf.T_world_body, now_s);
    ASSERT_TRUE(st.ok()) << st.ToString();
    Collect(robot, now_s);
  }

  // Replaces robot i's agent (a restarted process). Messages it sent that are still in flight
  // die with it (nothing guarantees them), messages to it stay in flight.
  void Restart(size_t i, FrontendAgent agent) {
    agents_[i] = std::move(agent);
    std::erase_if(flight_, [&](const InFlight& f) { return f.envelope.from.value() == i; });
  }

  uint64_t lost = 0, duplicated = 0, delivered = 0;
  uint64_t handle_errors = 0;

 private:
  struct InFlight {
    Envelope envelope;
    double due_s;
    bool reliable;
  };
  size_t Pair(size_t a, size_t b) const { return std::min(a, b) * agents_.size() + std::max(a, b); }
  double Exp(double mean) { return std::exponential_distribution<double>(1.0 / mean)(rng_); }
  double U() { return std::uniform_real_distribution<double>(0, 1)(rng_); }

  void Collect(size_t a, double now_s) {
    for (LoopClosure& lc : agents_[a].TakeLoopClosures()) received_[a].push_back(std::move(lc));
    for (Envelope& e : agents_[a].TakeOutbox()) {
      const bool reliable = TopicOf(e.message).reliable && !link_.lose_reliable;
      const size_t to = e.to.value();
      if (!reliable && (!LinkUp(a, to) || U() < link_.loss)) {
        ++lost;
        continue;
      }
      const int copies = (!reliable && U() < link_.duplicate) ? 2 : 1;
      if (copies == 2) ++duplicated;
      for (int c = 0; c < copies; ++c) {
        flight_.push_back({e, now_s + U() * link_.max_delay_s, reliable});
      }
    }
  }

  void Deliver(const Envelope& e, double now_s) {
    ++delivered;
    FrontendAgent& dst = agents_[e.to.value()];
    Status st = link_.through_bytes ? dst.HandleBytes(e.from, Encode(e.message), now_s)
                                    : dst.Handle(e, now_s);
    if (!st.ok()) ++handle_errors;
  }

  std::vector<FrontendAgent> agents_;
  LinkModel link_;
  std::mt19937_64 rng_;
  std::vector<bool> up_;
  std::vector<double> next_toggle_;
  bool disconnections_ = true;
  std::vector<InFlight> flight_;
  std::vector<std::vector<LoopClosure>> received_;
};

}  // namespace chorus::frontend::testing
