#pragma once
// TORO pose-graph files (Grisetti et al.): VERTEX2/EDGE2 (2D) and VERTEX3/EDGE3 (3D).
//
//   VERTEX2 id x y theta
//   EDGE2   from to dx dy dtheta  Ixx Ixy Iyy Itt Ixt Iyt          (TORO's order, not g2o's)
//   VERTEX3 id x y z roll pitch yaw
//   EDGE3   from to dx dy dz droll dpitch dyaw  I11 I12 .. I16 I22 .. I66  (upper triangle, row
//           major, over [x y z roll pitch yaw])
//
// Angles: R = Rz(yaw) Ry(pitch) Rx(roll). The 2D information is over (x, y, theta) exactly like
// g2o's EDGE_SE2 (only the order of the six numbers differs). The 3D information is over
// perturbations of the Euler angles; Chorus measures rotation errors as rotation vectors (right
// perturbations, see pose_graph.h), so the rotation rows and columns are converted with the
// Euler-rate Jacobian at the measurement: d(rpy) = E(roll, pitch)^-1 d(omega). This is exact to
// first order, and the writer applies the inverse, so write(read(f)) reproduces f. A 3D edge at
// gimbal lock (|cos(pitch)| < 1e-9) has no such conversion and is rejected (reader) or refused
// (writer). Ids are plain integers (one robot). Files with edges only get an initial guess by
// chaining. TORO has no FIX lines and no robust weights: the writer leaves graph.fixed and
// Measurement::weight out, and the reader flags consecutive edges as odometry. Every read error
// names the file and line.

#include <iosfwd>
#include <string>

#include "chorus/common/status.h"
#include "chorus/graph/pose_graph.h"

namespace chorus {

struct ToroReadOptions {
  // Edges between consecutive poses are odometry (known inliers).
  bool consecutive_edges_are_odometry = true;

  bool IsValid(std::string* why) const;  // every setting is valid
};

Result<PoseGraph> ReadToro(const std::string& path, const ToroReadOptions& options = {});
// `source` names the stream in error messages.
Result<PoseGraph> ParseToro(std::istream& in, const std::string& source,
                            const ToroReadOptions& options = {});

// Writes 2D (VERTEX2/EDGE2) when graph.planar, else 3D. Only robot 0 (TORO ids are plain).
Status WriteToro(const PoseGraph& graph, const std::string& path);
Status WriteToro(const PoseGraph& graph, std::ostream& out);

// R = Rz(yaw) Ry(pitch) Rx(roll) and its inverse (pitch in [-pi/2, pi/2]).
Eigen::Quaterniond QuaternionFromRollPitchYaw(double roll, double pitch, double yaw);
Eigen::Vector3d RollPitchYawFromQuaternion(const Eigen::Quaterniond& q);

// Information over [t; d(roll, pitch, yaw)] at a measurement with the given Euler angles ->
// information over [t; omega] (Chorus convention), and back. Fail (return false) at gimbal lock.
bool EulerInformationToTangent(const Matrix6d& info_euler, const Eigen::Vector3d& rpy,
                               Matrix6d* info_tangent);
bool TangentInformationToEuler(const Matrix6d& info_tangent, const Eigen::Vector3d& rpy,
                               Matrix6d* info_euler);

}  // namespace chorus
