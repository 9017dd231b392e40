// BaseStation: options, keyframes in, place recognition, candidates, verification.

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "base_station_impl.h"

namespace chorus::robot {
namespace {

// The latest non-empty vector of `id.robot` in `db` before `id` (the normalizer of a query), as
// the front-end's PreviousIn.
const vision::BowVector* PreviousIn(const vision::BowDatabase& db, GlobalPoseId id) {
  std::optional<GlobalPoseId> prev = db.PreviousOf(id);
  while (prev) {
    const vision::BowVector* v = db.Find(*prev);
    if (v != nullptr && !v->empty()) return v;
    prev = db.PreviousOf(*prev);
  }
  return nullptr;
}

}  // namespace

bool BaseStationOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (!frontend.IsValid(&sub)) return fail("frontend: " + sub);
  const KeyframeOdometryNoise& n = odometry;
  for (double v : {n.translation_sigma_fraction, n.yaw_sigma_rad_per_sqrt_m, n.rotation_sigma_per_rad})
    if (!(v >= 0) || !std::isfinite(v)) return fail("odometry: sigma factors must be >= 0");
  for (double v : {n.min_translation_sigma_m, n.min_rotation_sigma_rad})
    if (!(v > 0) || !std::isfinite(v)) return fail("odometry: minimum sigmas must be > 0");
  if (!backend.IsValid(&sub)) return fail("backend: " + sub);
  if (!lm.IsValid(&sub)) return fail("lm: " + sub);
  if (!(solve_max_time_s > 0) || !std::isfinite(solve_max_time_s))
    return fail("solve_max_time_s must be > 0");
  if (!(solve_period_s > 0) || !std::isfinite(solve_period_s))
    return fail("solve_period_s must be > 0");
  if (max_verifications_per_tick == 0) return fail("max_verifications_per_tick must be > 0");
  return true;
}

SolverOptions CentralSolverOptions(const BaseStationOptions& o) {
  SolverOptions so = distributed::CentralizedEquivalent(o.backend);
  so.lm = o.lm;
  so.max_time_s = o.solve_max_time_s;
  return so;
}

uint64_t RecentKeyframesExcluded(double distance_m, const std::vector<Pose3>& T_odom_body,
                                 uint64_t fallback) {
  if (!(distance_m >= 0) || T_odom_body.size() < 2) return fallback;
  std::vector<double> d;
  d.reserve(T_odom_body.size() - 1);
  for (size_t k = 1; k < T_odom_body.size(); ++k)
    d.push_back((T_odom_body[k].t - T_odom_body[k - 1].t).norm());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  const double spacing = d[d.size() / 2];
  if (!(spacing > 0) || !std::isfinite(spacing)) return fallback;
  return static_cast<uint64_t>(std::ceil(distance_m / spacing - 1e-9));  // as KeyframeNode
}

// --- stats -----------------------------------------------------------------------------------

int BaseStationStats::iterations_max() const {
  int m = 0;
  for (const BaseSolveRecord& s : solves) m = std::max(m, s.lm_iterations);
  return m;
}

double BaseStationStats::iterations_median() const {
  if (solves.empty()) return 0;
  std::vector<int> v;
  for (const BaseSolveRecord& s : solves) v.push_back(s.lm_iterations);
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double BaseStationStats::opt_time_max_s() const {
  double m = 0;
  for (const BaseSolveRecord& s : solves) m = std::max(m, s.time_s);
  return m;
}

double BaseStationStats::opt_time_avg_s() const {
  if (solves.empty()) return 0;
  double sum = 0;
  for (const BaseSolveRecord& s : solves) sum += s.time_s;
  return sum / static_cast<double>(solves.size());
}

std::string BaseStationStats::BriefReport() const {
  std::ostringstream o;
  o << "kf " << keyframes << " (" << keyframes_by_robot.size() << " robots), matches "
    << bow_matches << ", verified " << verified << "/" << verifications << " (intra "
    << loop_closures_intra << ", inter " << loop_closures_inter << ", internal "
    << loop_closures_internal << "), queue " << candidate_queue << ", " << solves.size()
    << " solves (max " << opt_time_max_s() << " s)";
  return o.str();
}

const char* ToString(BaseStationEvent::Kind kind) {
  switch (kind) {
    case BaseStationEvent::Kind::kLoopClosure: return "loop_closure";
    case BaseStationEvent::Kind::kSolve: return "solve";
    case BaseStationEvent::Kind::kStreamEnded: return "stream_ended";
  }
  return "?";
}

// --- construction ----------------------------------------------------------------------------

BaseStation::BaseStation(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BaseStation::BaseStation(BaseStation&&) noexcept = default;
BaseStation& BaseStation::operator=(BaseStation&&) noexcept = default;
BaseStation::~BaseStation() = default;

Result<BaseStation> BaseStation::Create(std::vector<RobotId> team, size_t num_words,
                                        const BaseStationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgument("base station options: " + why);
  if (team.empty()) return InvalidArgument("base station: empty team");
  if (num_words == 0) return InvalidArgument("base station: vocabulary without words");
  std::sort(team.begin(), team.end());
  if (std::adjacent_find(team.begin(), team.end()) != team.end())
    return InvalidArgument("base station: a robot appears twice in the team");
  for (const auto& [r, n] : options.recent_keyframes_excluded) {
    (void)n;
    if (!std::binary_search(team.begin(), team.end(), r))
      return InvalidArgument("base station: recent_keyframes_excluded names robot " +
                             std::to_string(r.value()) + ", not in the team");
  }
  auto impl = std::make_unique<Impl>();
  impl->team = team;
  impl->num_words = num_words;
  impl->options = options;
  impl->solver = CentralSolverOptions(options);
  if (!impl->solver.IsValid(&why)) return InvalidArgument("base station solver options: " + why);
  for (RobotId r : team) {
    vision::PlaceRecognitionOptions all = options.frontend.place;
    auto it = options.recent_keyframes_excluded.find(r);
    if (it != options.recent_keyframes_excluded.end()) all.recent_keyframes_excluded = it->second;
    impl->robots.emplace(std::piecewise_construct, std::forward_as_tuple(r),
                         std::forward_as_tuple(r, num_words, all, options.frontend.place,
                                               options.frontend.coarsening));
    impl->stats.keyframes_by_robot[r] = 0;
  }
  return BaseStation(std::move(impl));
}

const std::vector<RobotId>& BaseStation::team() const { return impl_->team; }

// --- keyframes in ----------------------------------------------------------------------------

Status BaseStation::AddKeyframe(RobotId robot, uint64_t index, const Pose3& T_odom_body,
                                vision::Keyframe keyframe, double now_s) {
  Impl& d = *impl_;
  const std::string where =
      "base station: keyframe " + std::to_string(robot.value()) + ":" + std::to_string(index);
  auto it = d.robots.find(robot);
  if (it == d.robots.end()) return InvalidArgument(where + ": robot not in the team");
  BaseRobot& r = it->second;
  if (index < r.keyframes.size()) {
    ++d.stats.duplicate_keyframes;
    return Status::Ok();
  }
  if (index > r.keyframes.size())
    return InvalidArgument(where + ": out of order (expected index " +
                           std::to_string(r.keyframes.size()) + ")");
  if (r.announced && index >= *r.announced)
    return InvalidArgument(where + ": beyond the announced end of the stream (" +
                           std::to_string(*r.announced) + " keyframes)");
  if (keyframe.id != GlobalPoseId(robot, PoseId(index)))
    return InvalidArgument(where + ": the keyframe's id is " + keyframe.id.ToString());
  if (!T_odom_body.AllFinite()) return InvalidArgument(where + ": T_odom_body is not finite");
  CHORUS_RETURN_IF_ERROR(keyframe.Validate(where));
  CHORUS_RETURN_IF_ERROR(keyframe.bow.Validate(d.num_words, where + " BoW"));
  if (keyframe.bow.empty() && !keyframe.descriptors.empty())
    return InvalidArgument(where + ": features but no BoW vector");
  CHORUS_ASSIGN_OR_RETURN(frontend::CoarseAnchor anchor,
                          r.coarsener.Add(PoseId(index), T_odom_body));
  const int64_t t_ns = keyframe.t_ns;
  r.keyframes.push_back(BaseKeyframe{std::move(keyframe), T_odom_body, anchor});
  if (r.node_t_ns.size() < r.coarsener.num_nodes()) r.node_t_ns.push_back(t_ns);
  ++d.stats.keyframes;
  ++d.stats.keyframes_by_robot[robot];
  d.stats.coarse_nodes = 0;
  for (const auto& [id, rr] : d.robots) d.stats.coarse_nodes += rr.coarsener.num_nodes();
  d.pending.push_back(GlobalPoseId(robot, PoseId(index)));
  CHORUS_RETURN_IF_ERROR(d.AddNodeEdges(robot, index));
  (void)now_s;
  return Status::Ok();
}

Status BaseStation::EndOfStream(RobotId robot, uint64_t num_keyframes, double now_s) {
  Impl& d = *impl_;
  const std::string where = "base station: end of robot " + std::to_string(robot.value()) +
                            "'s stream (" + std::to_string(num_keyframes) + " keyframes)";
  auto it = d.robots.find(robot);
  if (it == d.robots.end()) return InvalidArgument(where + ": robot not in the team");
  BaseRobot& r = it->second;
  if (r.announced) {
    if (*r.announced == num_keyframes) return Status::Ok();
    return InvalidArgument(where + ": announced " + std::to_string(*r.announced) + " before");
  }
  if (num_keyframes < r.keyframes.size())
    return InvalidArgument(where + ": " + std::to_string(r.keyframes.size()) +
                           " keyframes already received");
  r.announced = num_keyframes;
  (void)now_s;
  return Status::Ok();
}

bool BaseStation::StreamsComplete() const {
  for (const auto& [id, r] : impl_->robots)
    if (!r.announced || r.keyframes.size() < *r.announced) return false;
  return true;
}

bool BaseStation::Idle() const {
  const Impl& d = *impl_;
  return d.pending.empty() && d.queue.empty() && !d.changed;
}

// --- place recognition -----------------------------------------------------------------------

void BaseStation::Impl::Offer(const BaseCandidate& c) {
  ++stats.candidates;
  if (!seen_pairs.insert({c.own, c.other}).second) {
    ++stats.candidates_repeated;
    return;
  }
  ++stats.bow_matches;
  queue.insert(c);
  while (queue.size() > options.frontend.max_candidate_queue) {
    queue.erase(std::prev(queue.end()));  // the least promising
    ++stats.candidates_dropped;
  }
}

void BaseStation::Impl::Process(const GlobalPoseId& id) {
  const frontend::FrontendOptions& fo = options.frontend;
  const size_t k = fo.max_candidates_per_query;
  BaseRobot& r = robots.at(id.robot);
  const vision::BowVector& bow = r.keyframes[id.pose.value()].keyframe.bow;
  // As the robot's own keyframe (FrontendAgent::AddKeyframe -> QueryOwnKeyframe): intra-robot
  // against its earlier keyframes, inter-robot against the published vectors of larger robots.
  if (fo.intra_robot) {
    ++stats.place_queries;
    std::vector<vision::PlaceCandidate> found = r.all_db.Query(id, bow);
    for (size_t i = 0; i < found.size() && i < k; ++i) Offer({id, found[i].id, found[i].normalized_score});
  }
  if (fo.inter_robot) {
    if (const vision::BowVector* previous = PreviousIn(r.all_db.database(), id)) {
      for (auto& [peer, p] : robots) {
        if (peer <= id.robot) continue;
        ++stats.place_queries;
        std::vector<vision::PlaceCandidate> found = p.published_db.Query(id, bow, previous);
        for (size_t i = 0; i < found.size() && i < k; ++i)
          Offer({id, found[i].id, found[i].normalized_score});
      }
    }
  }
  (void)r.all_db.Add(id, bow);  // validated on arrival; ids are new
  // As a published vector (every n_b-th keyframe): smaller robots' keyframes are scored
  // against it (FrontendAgent's QueryPeerVector), normalized by this robot's previous published
  // vector; the first one has none and is never queried, as in the front-end.
  if (id.pose.value() % fo.bow_every_n != 0) return;
  (void)r.published_db.Add(id, bow);
  if (!fo.inter_robot) return;
  const vision::BowVector* previous = PreviousIn(r.published_db.database(), id);
  if (previous == nullptr) return;
  for (auto& [peer, p] : robots) {
    if (peer >= id.robot) break;
    ++stats.place_queries;
    std::vector<vision::PlaceCandidate> found = p.all_db.Query(id, bow, previous);
    for (size_t i = 0; i < found.size() && i < k; ++i)
      Offer({found[i].id, id, found[i].normalized_score});
  }
}

// --- verification ----------------------------------------------------------------------------

void BaseStation::Impl::Verify(const BaseCandidate& c, double now_s) {
  ++stats.verifications;
  const BaseKeyframe& a = robots.at(c.own.robot).keyframes[c.own.pose.value()];
  const BaseKeyframe& b = robots.at(c.other.robot).keyframes[c.other.pose.value()];
  Result<vision::VerificationResult> r =
      vision::VerifyKeyframes(a.keyframe, b.keyframe, options.frontend.verification);
  if (!r.ok()) {
    ++stats.verification_errors;
    ++stats.rejected;
    return;
  }
  stats.verification_time_s += r->time_s;
  if (!r->verified() || !r->metric) {
    ++stats.rejected;
    return;
  }
  // Body-frame relative pose and information, as the front-end's Verify: vision's covariance
  // is over the decoupled perturbation (t + dt, R Exp(w)) of T_a_b; the measurement's
  // information weighs Between(Z, Z_hat) = [R^T dt; w], so the translation block is rotated
  // into the measurement's frame, then composed with the (constant) extrinsics.
  const Pose3& X = a.keyframe.T_body_sensor;
  const Pose3& Y = b.keyframe.T_body_sensor;
  Matrix6d P = Matrix6d::Identity();
  P.topLeftCorner<3, 3>() = r->T_a_b.R().transpose();
  const Matrix6d info_sensor = (P * r->covariance * P.transpose()).inverse();
  Measurement m;
  m.from = c.own;
  m.to = c.other;
  m.T_from_to = X * r->T_a_b * Y.Inverse();
  m.information = frontend::ComposeInformation(Y, info_sensor);
  std::string why;
  if (!m.T_from_to.AllFinite() || !IsValidInformation(m.information, &why)) {
    ++stats.rejected;
    return;
  }
  ++stats.verified;
  frontend::LoopClosure lc;
  lc.id = {c.own.robot, next_loop_closure++};
  lc.measurement = m;
  lc.from_anchor = a.anchor;
  lc.to_anchor = b.anchor;
  lc.score = c.score;
  lc.inliers = r->stereo_inliers;
  lc.intra_robot = c.intra();
  lc.time_s = now_s;
  if (lc.intra_robot) {
    ++stats.loop_closures_intra;
  } else {
    ++stats.loop_closures_inter;
  }
  loop_closures.emplace(lc.id, lc);
  AddLoopClosure(lc, now_s);
}

void BaseStation::Impl::VerifyNext(double now_s) {
  for (size_t n = 0; n < options.max_verifications_per_tick && !queue.empty(); ++n) {
    const BaseCandidate c = *queue.begin();
    queue.erase(queue.begin());
    Verify(c, now_s);
  }
}

Status BaseStation::Tick(double now_s) {
  Impl& d = *impl_;
  if (!d.have_time) {
    d.have_time = true;
    d.next_solve_s = now_s + d.options.solve_period_s;
  }
  for (size_t n = 0; !d.pending.empty() && (d.options.max_place_queries_per_tick == 0 ||
                                            n < d.options.max_place_queries_per_tick);
       ++n) {
    const GlobalPoseId id = d.pending.front();
    d.pending.pop_front();
    d.Process(id);
  }
  d.VerifyNext(now_s);
  for (auto& [id, r] : d.robots) {
    if (r.ended_event || !r.announced || r.keyframes.size() < *r.announced) continue;
    r.ended_event = true;
    BaseStationEvent e;
    e.kind = BaseStationEvent::Kind::kStreamEnded;
    e.t_s = now_s;
    e.robot = id;
    e.num_keyframes = *r.announced;
    d.events.push_back(e);
  }
  const bool final_solve = StreamsComplete() && d.pending.empty() && d.queue.empty();
  if (d.changed && (now_s >= d.next_solve_s || final_solve)) {
    CHORUS_RETURN_IF_ERROR(d.Solve(now_s));
    d.next_solve_s = now_s + d.options.solve_period_s;
  }
  return Status::Ok();
}

Status BaseStation::SolveIfChanged(double now_s) {
  return impl_->changed ? impl_->Solve(now_s) : Status::Ok();
}

const std::map<frontend::LoopClosureId, frontend::LoopClosure>& BaseStation::loop_closures()
    const {
  return impl_->loop_closures;
}

BaseStationStats BaseStation::stats() const {
  BaseStationStats s = impl_->stats;
  s.pending_keyframes = impl_->pending.size();
  s.candidate_queue = impl_->queue.size();
  return s;
}

std::vector<BaseStationEvent> BaseStation::TakeEvents() { return std::exchange(impl_->events, {}); }

}  // namespace chorus::robot
