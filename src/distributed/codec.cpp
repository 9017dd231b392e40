#include "chorus/distributed/codec.h"

#include <cmath>

#include "chorus/distributed/messages.pb.h"

namespace chorus::distributed {
namespace {

// --- encoding --------------------------------------------------------------------------------

void Put(const GlobalPoseId& id, pb::PoseIds* ids) {
  ids->add_robot(id.robot.value());
  ids->add_pose(id.pose.value());
}

void Put(const Pose3& T, google::protobuf::RepeatedField<double>* out) {
  for (double v : {T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()}) out->Add(v);
}

template <typename Vec>
void PutMembers(const Vec& members, google::protobuf::RepeatedField<uint32_t>* out) {
  for (RobotId r : members) out->Add(r.value());
}

void Put(const ReducedSystem& s, pb::ReducedSystem* out) {
  for (const GlobalPoseId& id : s.vars) Put(id, out->mutable_vars());
  for (const Matrix6d& H : s.diagonal)
    for (int r = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c) out->add_diagonal(H(r, c));
  for (const Vector6d& g : s.gradient)
    for (int k = 0; k < 6; ++k) out->add_gradient(g[k]);
  for (const auto& o : s.off_diagonal) {
    out->add_off_i(o.i);
    out->add_off_j(o.j);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) out->add_off_blocks(o.H(r, c));
  }
  out->set_model_offset(s.model_offset);
}

pb::Message ToProto(const Message& message) {
  pb::Message out;
  out.set_version(kWireVersion);
  std::visit(
      [&](const auto& m) {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, StatusMsg>) {
          auto* p = out.mutable_status();
          p->set_robot(m.robot.value());
          p->set_in_global_frame(m.in_global_frame);
          p->set_num_poses(m.num_poses);
          p->set_graph_version(m.graph_version);
          p->set_round_id(m.round_id);
          p->set_frame_epoch(m.frame_epoch);
          for (RobotId r : m.frame_ancestors) p->add_frame_ancestors(r.value());
          p->set_frame_root(m.frame_root.value());
          p->set_frame_root_support(m.frame_root_support);
        } else if constexpr (std::is_same_v<T, PublicPosesMsg>) {
          auto* p = out.mutable_public_poses();
          p->set_robot(m.robot.value());
          p->set_round_id(m.round_id);
          p->set_in_global_frame(m.in_global_frame);
          for (const auto& [id, T_w] : m.poses) {
            Put(id, p->mutable_ids());
            Put(T_w, p->mutable_poses());
          }
          for (const PoseOdometry& o : m.odometry) {
            p->add_odometry(o.path_length_m);
            for (int k = 0; k < 3; ++k) p->add_odometry(o.t_local[k]);
          }
        } else if constexpr (std::is_same_v<T, RoundProposalMsg>) {
          auto* p = out.mutable_proposal();
          p->set_leader(m.leader.value());
          p->set_round_id(m.round_id);
          PutMembers(m.members, p->mutable_members());
        } else if constexpr (std::is_same_v<T, RoundReplyMsg>) {
          auto* p = out.mutable_reply();
          p->set_robot(m.robot.value());
          p->set_round_id(m.round_id);
          p->set_accept(m.accept);
        } else if constexpr (std::is_same_v<T, RoundStartMsg>) {
          auto* p = out.mutable_start();
          p->set_leader(m.leader.value());
          p->set_round_id(m.round_id);
          PutMembers(m.members, p->mutable_members());
          p->set_from_initial(m.from_initial);
        } else if constexpr (std::is_same_v<T, ReportMsg>) {
          auto* p = out.mutable_report();
          p->set_robot(m.robot.value());
          p->set_round_id(m.round_id);
          p->set_iteration(m.iteration);
          p->set_cost_before_update(m.cost_before_update);
          p->set_cost(m.cost);
          p->set_max_translation_change_m(m.max_translation_change_m);
          p->set_model_decrease(m.model_decrease);
          p->set_has_prior(m.has_prior);
          p->set_prior_robot(m.prior_pose.robot.value());
          p->set_prior_pose(m.prior_pose.pose.value());
          auto* g = p->mutable_gnc();
          g->set_candidates(m.gnc.candidates);
          g->set_non_binary(m.gnc.non_binary);
          g->set_changed(m.gnc.changed);
          g->set_inliers(m.gnc.inliers);
          g->set_max_r2(m.gnc.max_r2);
          g->set_held_out(m.gnc.held_out);
          Put(m.system, p->mutable_system());
        } else if constexpr (std::is_same_v<T, CommandMsg>) {
          auto* p = out.mutable_command();
          p->set_leader(m.leader.value());
          p->set_round_id(m.round_id);
          p->set_iteration(m.iteration);
          p->set_rollback(m.rollback);
          for (const Vector6d& d : m.deltas)
            for (int k = 0; k < 6; ++k) p->add_deltas(d[k]);
          p->set_weights(static_cast<uint32_t>(m.weights));
          p->set_mu(m.mu);
          p->set_c2(m.c2);
          p->set_finish(m.finish);
          p->set_stop_reason(static_cast<uint32_t>(m.stop_reason));
          p->set_damping(m.damping);
        } else if constexpr (std::is_same_v<T, WeightsMsg>) {
          auto* p = out.mutable_weights();
          p->set_owner(m.owner.value());
          p->set_round_id(m.round_id);
          for (const auto& [key, w] : m.weights) {
            Put(key.from, p->mutable_from());
            Put(key.to, p->mutable_to());
            p->add_ordinal(key.ordinal);
            p->add_weight(w);
          }
        } else if constexpr (std::is_same_v<T, FrameEvidenceMsg>) {
          auto* p = out.mutable_frame_evidence();
          p->set_robot(m.robot.value());
          for (const Measurement& l : m.loops) {
            Put(l.from, p->mutable_loop_from());
            Put(l.to, p->mutable_loop_to());
            Put(l.T_from_to, p->mutable_loop_poses());
            for (int r = 0; r < 6; ++r)
              for (int c = r; c < 6; ++c) p->add_loop_information(l.information(r, c));
          }
          for (const auto& a : m.anchors) {
            Put(a.id, p->mutable_anchor_ids());
            Put(a.T_local, p->mutable_anchor_poses());
            p->add_anchor_path(a.path_length_m);
          }
        }
      },
      message);
  return out;
}

// --- decoding --------------------------------------------------------------------------------

Status Bad(const char* what, const std::string& detail) {
  return ParseError(std::string(what) + ": " + detail);
}

template <typename Field>
bool AllFinite(const Field& f) {
  for (double v : f)
    if (!std::isfinite(v)) return false;
  return true;
}

Result<std::vector<GlobalPoseId>> Get(const pb::PoseIds& ids, const char* what) {
  if (ids.robot_size() != ids.pose_size()) return Bad(what, "pose id arrays differ in length");
  std::vector<GlobalPoseId> out;
  out.reserve(ids.robot_size());
  for (int k = 0; k < ids.robot_size(); ++k) out.emplace_back(ids.robot(k), ids.pose(k));
  return out;
}

Pose3 GetPose(const google::protobuf::RepeatedField<double>& v, int k) {
  const double* p = v.data() + 7 * k;
  return Pose3(Eigen::Quaterniond(p[6], p[3], p[4], p[5]), Eigen::Vector3d(p[0], p[1], p[2]));
}

bool UnitQuaternions(const google::protobuf::RepeatedField<double>& v) {
  for (int k = 0; k + 7 <= v.size(); k += 7) {
    const double n = std::sqrt(v[k + 3] * v[k + 3] + v[k + 4] * v[k + 4] + v[k + 5] * v[k + 5] +
                               v[k + 6] * v[k + 6]);
    if (std::abs(n - 1.0) > 1e-6) return false;
  }
  return true;
}

template <typename Members>
std::vector<RobotId> GetMembers(const Members& m) {
  std::vector<RobotId> out;
  for (uint32_t r : m) out.emplace_back(r);
  return out;
}

Result<ReducedSystem> Get(const pb::ReducedSystem& p) {
  ReducedSystem s;
  CHORUS_ASSIGN_OR_RETURN(s.vars, Get(p.vars(), "report system"));
  const size_t n = s.vars.size();
  if (size_t(p.diagonal_size()) != 21 * n || size_t(p.gradient_size()) != 6 * n)
    return Bad("report system", "block arrays do not match " + std::to_string(n) + " variables");
  if (p.off_i_size() != p.off_j_size() || size_t(p.off_blocks_size()) != 36 * size_t(p.off_i_size()))
    return Bad("report system", "off-diagonal arrays differ in length");
  if (!AllFinite(p.diagonal()) || !AllFinite(p.gradient()) || !AllFinite(p.off_blocks()) ||
      !std::isfinite(p.model_offset()))
    return Bad("report system", "non-finite entries");
  s.diagonal.resize(n);
  s.gradient.resize(n);
  for (size_t v = 0; v < n; ++v) {
    const double* d = p.diagonal().data() + 21 * v;
    for (int r = 0, k = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c, ++k) s.diagonal[v](r, c) = s.diagonal[v](c, r) = d[k];
    for (int k = 0; k < 6; ++k) s.gradient[v][k] = p.gradient(int(6 * v + k));
  }
  s.off_diagonal.resize(p.off_i_size());
  for (int b = 0; b < p.off_i_size(); ++b) {
    auto& o = s.off_diagonal[b];
    o.i = p.off_i(b);
    o.j = p.off_j(b);
    if (o.i >= n || o.j >= n || o.i >= o.j)
      return Bad("report system", "off-diagonal block (" + std::to_string(o.i) + ", " +
                                      std::to_string(o.j) + ") out of range");
    const double* h = p.off_blocks().data() + 36 * b;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) o.H(r, c) = h[6 * r + c];
  }
  s.model_offset = p.model_offset();
  return s;
}

}  // namespace

std::string Encode(const Message& message) { return ToProto(message).SerializeAsString(); }

size_t EncodedSize(const Message& message) { return ToProto(message).ByteSizeLong(); }

Result<Message> Decode(const std::string& bytes, size_t max_bytes) {
  if (bytes.size() > max_bytes)
    return ParseError("message of " + std::to_string(bytes.size()) + " bytes exceeds the limit of " +
                      std::to_string(max_bytes));
  pb::Message p;
  if (!p.ParseFromString(bytes)) return ParseError("not a valid back-end message (protobuf)");
  if (p.version() != kWireVersion)
    return ParseError("wire version " + std::to_string(p.version()) + ", expected " +
                      std::to_string(kWireVersion));
  switch (p.body_case()) {
    case pb::Message::kStatus: {
      const auto& s = p.status();
      StatusMsg m;
      m.robot = RobotId(s.robot());
      m.in_global_frame = s.in_global_frame();
      m.num_poses = s.num_poses();
      m.graph_version = s.graph_version();
      m.round_id = s.round_id();
      m.frame_epoch = s.frame_epoch();
      for (uint32_t r : s.frame_ancestors()) m.frame_ancestors.push_back(RobotId(r));
      m.frame_root = RobotId(s.frame_root());
      m.frame_root_support = s.frame_root_support();
      return Message(m);
    }
    case pb::Message::kPublicPoses: {
      const auto& s = p.public_poses();
      PublicPosesMsg m;
      m.robot = RobotId(s.robot());
      m.round_id = s.round_id();
      m.in_global_frame = s.in_global_frame();
      CHORUS_ASSIGN_OR_RETURN(std::vector<GlobalPoseId> ids, Get(s.ids(), "public poses"));
      if (size_t(s.poses_size()) != 7 * ids.size())
        return Bad("public poses", "pose array does not match the ids");
      if (!AllFinite(s.poses()) || !UnitQuaternions(s.poses()))
        return Bad("public poses", "non-finite pose or non-unit quaternion");
      for (size_t k = 0; k < ids.size(); ++k) m.poses.push_back({ids[k], GetPose(s.poses(), int(k))});
      if (s.odometry_size() != 0) {
        if (size_t(s.odometry_size()) != 4 * ids.size())
          return Bad("public poses", "odometry array does not match the ids");
        if (!AllFinite(s.odometry())) return Bad("public poses", "non-finite odometry");
        for (size_t k = 0; k < ids.size(); ++k) {
          PoseOdometry o;
          o.path_length_m = s.odometry(int(4 * k));
          if (o.path_length_m < 0.0) return Bad("public poses", "negative odometry path length");
          for (int i = 0; i < 3; ++i) o.t_local[i] = s.odometry(int(4 * k) + 1 + i);
          m.odometry.push_back(o);
        }
      }
      return Message(m);
    }
    case pb::Message::kProposal: {
      RoundProposalMsg m;
      m.leader = RobotId(p.proposal().leader());
      m.round_id = p.proposal().round_id();
      m.members = GetMembers(p.proposal().members());
      return Message(m);
    }
    case pb::Message::kReply: {
      RoundReplyMsg m;
      m.robot = RobotId(p.reply().robot());
      m.round_id = p.reply().round_id();
      m.accept = p.reply().accept();
      return Message(m);
    }
    case pb::Message::kStart: {
      RoundStartMsg m;
      m.leader = RobotId(p.start().leader());
      m.round_id = p.start().round_id();
      m.members = GetMembers(p.start().members());
      m.from_initial = p.start().from_initial();
      return Message(m);
    }
    case pb::Message::kReport: {
      const auto& s = p.report();
      ReportMsg m;
      m.robot = RobotId(s.robot());
      m.round_id = s.round_id();
      m.iteration = s.iteration();
      m.cost_before_update = s.cost_before_update();
      m.cost = s.cost();
      m.max_translation_change_m = s.max_translation_change_m();
      m.model_decrease = s.model_decrease();
      m.has_prior = s.has_prior();
      m.prior_pose = GlobalPoseId(s.prior_robot(), s.prior_pose());
      m.gnc.candidates = s.gnc().candidates();
      m.gnc.non_binary = s.gnc().non_binary();
      m.gnc.changed = s.gnc().changed();
      m.gnc.inliers = s.gnc().inliers();
      m.gnc.max_r2 = s.gnc().max_r2();
      m.gnc.held_out = s.gnc().held_out();
      if (!std::isfinite(m.cost) || !std::isfinite(m.cost_before_update) ||
          !std::isfinite(m.max_translation_change_m) || !std::isfinite(m.gnc.max_r2) ||
          !std::isfinite(m.model_decrease))
        return Bad("report", "non-finite cost or statistic");
      if (m.gnc.held_out > m.gnc.candidates)
        return Bad("report", "more loop closures held out than candidates");
      CHORUS_ASSIGN_OR_RETURN(m.system, Get(s.system()));
      return Message(m);
    }
    case pb::Message::kCommand: {
      const auto& s = p.command();
      CommandMsg m;
      m.leader = RobotId(s.leader());
      m.round_id = s.round_id();
      m.iteration = s.iteration();
      m.rollback = s.rollback();
      if (s.deltas_size() % 6 != 0) return Bad("command", "increments are not 6-vectors");
      if (!AllFinite(s.deltas()) || !std::isfinite(s.mu()) || !std::isfinite(s.c2()) ||
          !(s.damping() >= 0.0) || !std::isfinite(s.damping()))
        return Bad("command", "non-finite values");
      for (int k = 0; k < s.deltas_size(); k += 6)
        m.deltas.push_back(Eigen::Map<const Vector6d>(s.deltas().data() + k));
      if (s.weights() > uint32_t(WeightUpdate::kClassify))
        return Bad("command", "unknown weight update " + std::to_string(s.weights()));
      if (s.stop_reason() > uint32_t(RoundStopReason::kNumericalFailure))
        return Bad("command", "unknown stop reason " + std::to_string(s.stop_reason()));
      m.weights = static_cast<WeightUpdate>(s.weights());
      m.mu = s.mu();
      m.c2 = s.c2();
      m.damping = s.damping();
      m.finish = s.finish();
      m.stop_reason = static_cast<RoundStopReason>(s.stop_reason());
      return Message(m);
    }
    case pb::Message::kWeights: {
      const auto& s = p.weights();
      WeightsMsg m;
      m.owner = RobotId(s.owner());
      m.round_id = s.round_id();
      CHORUS_ASSIGN_OR_RETURN(std::vector<GlobalPoseId> from, Get(s.from(), "weights"));
      CHORUS_ASSIGN_OR_RETURN(std::vector<GlobalPoseId> to, Get(s.to(), "weights"));
      if (from.size() != to.size() || size_t(s.ordinal_size()) != from.size() ||
          size_t(s.weight_size()) != from.size())
        return Bad("weights", "arrays differ in length");
      for (size_t k = 0; k < from.size(); ++k) {
        const double w = s.weight(int(k));
        if (!(w >= 0.0 && w <= 1.0)) return Bad("weights", "weight outside [0, 1]");
        m.weights.push_back({EdgeKey{from[k], to[k], s.ordinal(int(k))}, w});
      }
      return Message(m);
    }
    case pb::Message::kFrameEvidence: {
      const auto& s = p.frame_evidence();
      FrameEvidenceMsg m;
      m.robot = RobotId(s.robot());
      CHORUS_ASSIGN_OR_RETURN(std::vector<GlobalPoseId> from,
                              Get(s.loop_from(), "frame evidence"));
      CHORUS_ASSIGN_OR_RETURN(std::vector<GlobalPoseId> to, Get(s.loop_to(), "frame evidence"));
      if (from.size() != to.size() || size_t(s.loop_poses_size()) != 7 * from.size() ||
          size_t(s.loop_information_size()) != 21 * from.size())
        return Bad("frame evidence", "loop closure arrays differ in length");
      if (!AllFinite(s.loop_poses()) || !UnitQuaternions(s.loop_poses()) ||
          !AllFinite(s.loop_information()))
        return Bad("frame evidence", "non-finite loop closure or non-unit quaternion");
      for (size_t k = 0; k < from.size(); ++k) {
        Measurement l;
        l.from = from[k];
        l.to = to[k];
        if (!l.IsInterRobot())
          return Bad("frame evidence", "loop closure " + l.from.ToString() + " -> " +
                                           l.to.ToString() + " is not between two robots");
        l.T_from_to = GetPose(s.loop_poses(), int(k));
        const double* d = s.loop_information().data() + 21 * k;
        for (int r = 0, i = 0; r < 6; ++r)
          for (int c = r; c < 6; ++c, ++i) l.information(r, c) = l.information(c, r) = d[i];
        std::string why;
        if (!IsValidInformation(l.information, &why))
          return Bad("frame evidence", "loop closure " + l.from.ToString() + " -> " +
                                           l.to.ToString() + ": " + why);
        m.loops.push_back(l);
      }
      CHORUS_ASSIGN_OR_RETURN(std::vector<GlobalPoseId> ids,
                              Get(s.anchor_ids(), "frame evidence"));
      if (size_t(s.anchor_poses_size()) != 7 * ids.size() ||
          size_t(s.anchor_path_size()) != ids.size())
        return Bad("frame evidence", "anchor arrays differ in length");
      if (!AllFinite(s.anchor_poses()) || !UnitQuaternions(s.anchor_poses()) ||
          !AllFinite(s.anchor_path()))
        return Bad("frame evidence", "non-finite anchor pose or non-unit quaternion");
      for (size_t k = 0; k < ids.size(); ++k) {
        const double path = s.anchor_path(int(k));
        if (path < 0.0)
          return Bad("frame evidence",
                     "anchor " + ids[k].ToString() + " has a negative path length");
        m.anchors.push_back({ids[k], GetPose(s.anchor_poses(), int(k)), path});
      }
      return Message(m);
    }
    case pb::Message::BODY_NOT_SET: break;
  }
  return ParseError("back-end message without a body");
}

}  // namespace chorus::distributed
