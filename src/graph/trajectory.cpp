#include "chorus/graph/trajectory.h"

#include <charconv>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "text_parse.h"

namespace chorus {

bool ParseSecondsToNs(std::string_view text, int64_t* t_ns) {
  text = text::Trim(text);
  bool negative = false;
  if (!text.empty() && (text.front() == '-' || text.front() == '+')) {
    negative = text.front() == '-';
    text.remove_prefix(1);
  }
  if (text.empty()) return false;
  const size_t dot = text.find('.');
  const std::string_view whole = text.substr(0, dot);
  std::string_view frac = dot == std::string_view::npos ? std::string_view() : text.substr(dot + 1);
  if (whole.empty() && frac.empty()) return false;
  int64_t sec = 0;
  if (!whole.empty()) {
    auto [p, ec] = std::from_chars(whole.data(), whole.data() + whole.size(), sec);
    if (ec != std::errc() || p != whole.data() + whole.size()) return false;
    if (sec > 9'000'000'000LL) return false;  // would overflow int64 nanoseconds
  }
  int64_t ns = 0;
  int digits = 0;
  for (char c : frac) {
    if (c < '0' || c > '9') return false;
    if (digits < 9) {
      ns = ns * 10 + (c - '0');
      ++digits;
    }
  }
  for (; digits < 9; ++digits) ns *= 10;
  *t_ns = (negative ? -1 : 1) * (sec * 1'000'000'000LL + ns);
  return true;
}

std::string FormatNsAsSeconds(int64_t t_ns) {
  const bool negative = t_ns < 0;
  const uint64_t a = negative ? uint64_t(-(t_ns + 1)) + 1 : uint64_t(t_ns);
  std::ostringstream os;
  os << (negative ? "-" : "") << a / 1'000'000'000ULL << '.' << std::setw(9) << std::setfill('0')
     << a % 1'000'000'000ULL;
  return os.str();
}

Result<Trajectory> ReadTum(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  return ParseTum(in, path);
}

Result<Trajectory> ParseTum(std::istream& in, const std::string& source) {
  Trajectory out;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const text::Location where{&source, line_no};
    const std::string_view view = text::Trim(line);
    if (view.empty() || view.front() == '#') continue;
    const auto f = text::Split(view, " \t,");
    if (f.size() != 8)
      return where.Error("expected 8 fields (t tx ty tz qx qy qz qw), got " +
                         std::to_string(f.size()));
    StampedPose sp;
    if (!ParseSecondsToNs(f[0], &sp.t_ns))
      return where.Error("bad timestamp '" + std::string(f[0].substr(0, 40)) + "'");
    double x[7];
    CHORUS_RETURN_IF_ERROR(text::ParseDoubles(f, 1, 7, where, "pose", x));
    const Eigen::Quaterniond q(x[6], x[3], x[4], x[5]);
    if (std::abs(q.norm() - 1.0) > 1e-2)
      return where.Error("quaternion norm is " + std::to_string(q.norm()) + ", expected 1");
    sp.T_world_body = Pose3(q, Eigen::Vector3d(x[0], x[1], x[2]));
    if (!out.empty() && sp.t_ns <= out.back().t_ns)
      return where.Error("timestamp " + std::string(f[0]) + " is not after the previous one");
    out.push_back(sp);
  }
  if (in.bad()) return IoError(source + ": read error");
  if (out.empty()) return ParseError(source + ": no poses");
  return out;
}

Status WriteTum(const Trajectory& trajectory, std::ostream& out) {
  out << std::setprecision(17);
  for (const StampedPose& sp : trajectory) {
    const Pose3& T = sp.T_world_body;
    out << FormatNsAsSeconds(sp.t_ns) << ' ' << T.t.x() << ' ' << T.t.y() << ' ' << T.t.z() << ' '
        << T.q.x() << ' ' << T.q.y() << ' ' << T.q.z() << ' ' << T.q.w() << '\n';
  }
  if (!out) return IoError("write failed");
  return Status::Ok();
}

Status WriteTum(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out(path);
  if (!out) return IoError("cannot open " + path + " for writing");
  CHORUS_RETURN_IF_ERROR(WriteTum(trajectory, out));
  out.flush();
  if (!out) return IoError("write to " + path + " failed");
  return Status::Ok();
}

Trajectory TrajectoryOf(const PoseGraph& graph, RobotId robot) {
  Trajectory out;
  for (const GlobalPoseId& id : graph.PosesOf(robot)) {
    const PoseNode& node = graph.poses.at(id);
    const int64_t t =
        node.t_ns != kNoTimestamp ? node.t_ns : int64_t(id.pose.value()) * 1'000'000'000LL;
    out.push_back({t, node.T_world_body});
  }
  return out;
}

}  // namespace chorus
