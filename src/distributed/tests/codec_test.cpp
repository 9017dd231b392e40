#include <gtest/gtest.h>

#include <random>

#include "chorus/distributed/codec.h"

namespace chorus::distributed {
namespace {

ReportMsg SampleReport() {
  ReportMsg r;
  r.robot = RobotId(3);
  r.round_id = 77;
  r.iteration = 5;
  r.cost = 12.5;
  r.cost_before_update = 13.0;
  r.gnc.candidates = 4;
  r.gnc.max_r2 = 99.0;
  r.has_prior = true;
  r.prior_pose = GlobalPoseId(3, 0);
  r.system.vars = {GlobalPoseId(3, 0), GlobalPoseId(4, 9)};
  Matrix6d H = Matrix6d::Identity();
  H(0, 1) = H(1, 0) = 0.25;
  r.system.diagonal = {H, 2 * H};
  r.system.gradient = {Vector6d::Constant(1.0), Vector6d::Constant(-2.0)};
  Matrix6d O = Matrix6d::Random();
  r.system.off_diagonal.push_back({0, 1, O});
  r.system.model_offset = -3.0;
  return r;
}

TEST(Codec, RoundTripsEveryMessage) {
  const ReportMsg r = SampleReport();
  auto back = Decode(Encode(r));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  const auto& r2 = std::get<ReportMsg>(*back);
  EXPECT_EQ(r2.robot, r.robot);
  EXPECT_EQ(r2.system.vars, r.system.vars);
  EXPECT_TRUE(r2.system.diagonal[1].isApprox(r.system.diagonal[1]));
  EXPECT_TRUE(r2.system.off_diagonal[0].H.isApprox(r.system.off_diagonal[0].H));
  EXPECT_EQ(r2.prior_pose, r.prior_pose);

  CommandMsg c;
  c.leader = RobotId(1);
  c.deltas = {Vector6d::Constant(0.5)};
  c.weights = WeightUpdate::kGnc;
  c.mu = 2.0;
  auto cb = Decode(Encode(c));
  ASSERT_TRUE(cb.ok());
  EXPECT_EQ(std::get<CommandMsg>(*cb).weights, WeightUpdate::kGnc);
  EXPECT_EQ(std::get<CommandMsg>(*cb).deltas.size(), 1u);

  PublicPosesMsg p;
  p.robot = RobotId(2);
  p.poses.push_back({GlobalPoseId(2, 4), Pose3::FromXYYaw(1, 2, 0.3)});
  auto pb = Decode(Encode(p));
  ASSERT_TRUE(pb.ok());
  EXPECT_NEAR(std::get<PublicPosesMsg>(*pb).poses[0].second.Yaw(), 0.3, 1e-12);
  EXPECT_TRUE(std::get<PublicPosesMsg>(*pb).odometry.empty());
  p.odometry.push_back({12.5, Eigen::Vector3d(1, -2, 3)});
  auto po = Decode(Encode(p));
  ASSERT_TRUE(po.ok());
  ASSERT_EQ(std::get<PublicPosesMsg>(*po).odometry.size(), 1u);
  EXPECT_EQ(std::get<PublicPosesMsg>(*po).odometry[0].path_length_m, 12.5);
  EXPECT_EQ(std::get<PublicPosesMsg>(*po).odometry[0].t_local, Eigen::Vector3d(1, -2, 3));

  WeightsMsg w;
  w.owner = RobotId(0);
  w.weights.push_back({EdgeKey{GlobalPoseId(0, 1), GlobalPoseId(1, 2), 1}, 0.0});
  auto wb = Decode(Encode(w));
  ASSERT_TRUE(wb.ok());
  EXPECT_EQ(std::get<WeightsMsg>(*wb).weights[0].first.ordinal, 1u);
  for (const Message& m : {Message(StatusMsg{}), Message(RoundProposalMsg{}),
                           Message(RoundReplyMsg{}), Message(RoundStartMsg{})})
    EXPECT_TRUE(Decode(Encode(m)).ok()) << MessageName(m);
}

TEST(Codec, StatusCarriesTheFrameProvenance) {
  StatusMsg st;
  st.robot = RobotId(5);
  st.in_global_frame = true;
  st.frame_epoch = 3;
  st.frame_ancestors = {RobotId(1), RobotId(2)};
  st.frame_root = RobotId(1);
  st.frame_root_support = 6;
  auto d = Decode(Encode(Message(st)));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const StatusMsg& back = std::get<StatusMsg>(*d);
  EXPECT_EQ(back.frame_epoch, 3u);
  EXPECT_EQ(back.frame_ancestors, st.frame_ancestors);
  EXPECT_EQ(back.frame_root, RobotId(1));
  EXPECT_EQ(back.frame_root_support, 6u);
}

TEST(Codec, RejectsBadOdometryAndGncCounts) {
  PublicPosesMsg p;
  p.robot = RobotId(2);
  p.poses.push_back({GlobalPoseId(2, 4), Pose3::Identity()});
  p.poses.push_back({GlobalPoseId(2, 5), Pose3::Identity()});
  p.odometry.push_back({1.0, Eigen::Vector3d::Zero()});  // one entry for two poses
  auto bad = Decode(Encode(p));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("odometry"), std::string::npos);
  p.odometry.push_back({-1.0, Eigen::Vector3d::Zero()});  // negative path length
  EXPECT_FALSE(Decode(Encode(p)).ok());
  p.odometry.back().path_length_m = std::nan("");
  EXPECT_FALSE(Decode(Encode(p)).ok());
  ReportMsg r = SampleReport();
  r.gnc.candidates = 2;
  r.gnc.held_out = 3;
  EXPECT_FALSE(Decode(Encode(r)).ok());
  r.gnc.held_out = 2;
  EXPECT_TRUE(Decode(Encode(r)).ok());
}

FrameEvidenceMsg SampleEvidence() {
  FrameEvidenceMsg m;
  m.robot = RobotId(2);
  Measurement l;
  l.from = GlobalPoseId(0, 7);
  l.to = GlobalPoseId(3, 11);
  l.T_from_to = Pose3::FromXYYaw(1.0, -2.0, 0.4);
  l.information = Matrix6d::Identity() * 50.0;
  l.information(0, 4) = l.information(4, 0) = 3.0;
  m.loops.push_back(l);
  m.anchors.push_back({GlobalPoseId(3, 11), Pose3::FromXYYaw(5.0, 6.0, -1.0), 42.5});
  return m;
}

TEST(Codec, FrameEvidenceRoundTripsAndRoundStartsSayFromInitial) {
  const FrameEvidenceMsg m = SampleEvidence();
  auto back = Decode(Encode(Message(m)));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  const auto& b = std::get<FrameEvidenceMsg>(*back);
  EXPECT_EQ(b.robot, RobotId(2));
  ASSERT_EQ(b.loops.size(), 1u);
  EXPECT_EQ(b.loops[0].from, m.loops[0].from);
  EXPECT_EQ(b.loops[0].to, m.loops[0].to);
  EXPECT_TRUE(b.loops[0].information.isApprox(m.loops[0].information));
  EXPECT_NEAR(b.loops[0].T_from_to.Yaw(), 0.4, 1e-12);
  ASSERT_EQ(b.anchors.size(), 1u);
  EXPECT_EQ(b.anchors[0].id, GlobalPoseId(3, 11));
  EXPECT_EQ(b.anchors[0].path_length_m, 42.5);
  EXPECT_NEAR(b.anchors[0].T_local.t.y(), 6.0, 1e-12);
  EXPECT_STREQ(MessageName(*back), "frame_evidence");
  RoundStartMsg start;
  start.from_initial = true;
  auto sb = Decode(Encode(Message(start)));
  ASSERT_TRUE(sb.ok());
  EXPECT_TRUE(std::get<RoundStartMsg>(*sb).from_initial);
}

TEST(Codec, RejectsBadFrameEvidence) {
  FrameEvidenceMsg same_robot = SampleEvidence();
  same_robot.loops[0].to = GlobalPoseId(0, 9);  // not between two robots
  auto a = Decode(Encode(Message(same_robot)));
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("not between two robots"), std::string::npos);
  FrameEvidenceMsg singular = SampleEvidence();
  singular.loops[0].information = Matrix6d::Zero();
  EXPECT_FALSE(Decode(Encode(Message(singular))).ok());
  FrameEvidenceMsg nan = SampleEvidence();
  nan.anchors[0].T_local.t.x() = std::nan("");
  EXPECT_FALSE(Decode(Encode(Message(nan))).ok());
  FrameEvidenceMsg negative = SampleEvidence();
  negative.anchors[0].path_length_m = -1.0;
  auto n = Decode(Encode(Message(negative)));
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("negative path length"), std::string::npos);
}

TEST(Codec, RejectsHostileBytes) {
  std::string bytes = Encode(SampleReport());
  EXPECT_FALSE(Decode(bytes.substr(0, bytes.size() / 2)).ok());  // truncated
  EXPECT_FALSE(Decode(bytes, 10).ok());                          // oversized
  EXPECT_FALSE(Decode("").ok());                                 // no body
  ReportMsg nan = SampleReport();
  nan.system.gradient[0][2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Decode(Encode(nan)).ok());
  ReportMsg bad_index = SampleReport();
  bad_index.system.off_diagonal[0].j = 9;
  EXPECT_FALSE(Decode(Encode(bad_index)).ok());
  // Random garbage never crashes and is (almost always) rejected.
  std::mt19937_64 rng(9);
  int accepted = 0;
  for (int k = 0; k < 2000; ++k) {
    std::string junk(1 + rng() % 200, '\0');
    for (char& ch : junk) ch = char(rng());
    accepted += Decode(junk).ok();
  }
  EXPECT_LT(accepted, 200);
}

}  // namespace
}  // namespace chorus::distributed
