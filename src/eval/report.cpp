#include "chorus/eval/report.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace chorus::eval {

using nlohmann::json;

json ToJson(const ErrorStats& s, const std::string& unit) {
  const std::string u = "_" + unit;
  return json{{"count", s.count},       {"rmse" + u, s.rmse},   {"mean" + u, s.mean},
              {"median" + u, s.median}, {"std" + u, s.std_dev}, {"min" + u, s.min},
              {"max" + u, s.max}};
}

namespace {

json AlignmentJson(const Alignment& a) {
  const Pose3& T = a.T_ref_est;
  return json{{"translation_m", {T.t.x(), T.t.y(), T.t.z()}},
              {"quaternion_xyzw", {T.q.x(), T.q.y(), T.q.z(), T.q.w()}},
              {"scale", a.scale}};
}

}  // namespace

json ToJson(const AteResult& ate) {
  json robots = json::array();
  for (const RobotAte& r : ate.robots) {
    json j{{"robot", r.robot.value()},
           {"pairs", r.num_pairs},
           {"unmatched_est", r.unmatched_est},
           {"team_aligned", ToJson(r.team_aligned, "m")},
           {"rotation", ToJson(r.rotation_deg, "deg")},
           {"self_aligned", ToJson(r.self_aligned, "m")},
           {"self_alignment", AlignmentJson(r.self_alignment)}};
    if (!r.errors_m.empty()) j["errors_m"] = r.errors_m;
    robots.push_back(std::move(j));
  }
  json missing = json::array();
  for (RobotId r : ate.robots_missing_in_reference) missing.push_back(r.value());
  return json{{"association", ToString(ate.association)},
              {"alignment", ToString(ate.alignment)},
              {"ate_m", ate.team.rmse},
              {"pairs", ate.num_pairs},
              {"unmatched_est", ate.unmatched_est},
              {"team", ToJson(ate.team, "m")},
              {"team_rotation", ToJson(ate.team_rotation_deg, "deg")},
              {"team_alignment", AlignmentJson(ate.team_alignment)},
              {"robots", robots},
              {"robots_missing_in_reference", missing}};
}

json ToJson(const RpeResult& rpe) {
  json robots = json::array();
  for (const RobotRpe& r : rpe.robots) {
    json j{{"robot", r.robot.value()},
           {"translation", ToJson(r.translation_m, "m")},
           {"rotation", ToJson(r.rotation_deg, "deg")}};
    if (rpe.mode == RpeMode::kDistance) j["translation_pct"] = ToJson(r.translation_pct, "pct");
    robots.push_back(std::move(j));
  }
  json out{{"mode", ToString(rpe.mode)},
           {"translation", ToJson(rpe.translation_m, "m")},
           {"rotation", ToJson(rpe.rotation_deg, "deg")},
           {"robots", robots}};
  if (rpe.mode == RpeMode::kDistance) {
    out["distance_m"] = rpe.distance_m;
    out["translation_pct"] = ToJson(rpe.translation_pct, "pct");
  } else {
    out["index_delta"] = rpe.index_delta;
  }
  return out;
}

json ToJson(const LoopClosureClassification& loops, bool include_verdicts) {
  json out{{"loop_closures", loops.verdicts.size()},
           {"inliers", loops.num_inliers},
           {"outliers", loops.num_outliers},
           {"inlier_fraction", loops.InlierFraction()},
           {"inter_robot", loops.num_inter_robot},
           {"inter_robot_inliers", loops.num_inter_robot_inliers}};
  if (include_verdicts) {
    json v = json::array();
    for (const LoopClosureVerdict& l : loops.verdicts)
      v.push_back({{"measurement", l.measurement_index},
                   {"from", l.from.ToString()},
                   {"to", l.to.ToString()},
                   {"translation_error_m", l.translation_error_m},
                   {"rotation_error_deg", l.rotation_error_deg},
                   {"inlier", l.inlier}});
    out["verdicts"] = std::move(v);
  }
  return out;
}

json ToJson(const InlierDecisionScore& s) {
  return json{{"true_positives", s.true_positives},
              {"false_positives", s.false_positives},
              {"false_negatives", s.false_negatives},
              {"true_negatives", s.true_negatives},
              {"precision", s.precision},
              {"recall", s.recall}};
}

json ToJson(const std::vector<AteOverTimePoint>& series) {
  json out = json::array();
  for (const AteOverTimePoint& p : series)
    out.push_back({{"t_s", double(p.t_ns) * 1e-9},
                   {"pairs", p.num_pairs},
                   {"unmatched_est", p.unmatched_est},
                   {"ate_m", p.team.rmse},
                   {"team", ToJson(p.team, "m")}});
  return out;
}

std::string FormatFixed(double value, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

std::string FormatTable(const std::vector<std::string>& header,
                        const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width(header.size(), 0);
  for (size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const auto& row : rows)
    for (size_t c = 0; c < row.size() && c < width.size(); ++c)
      width[c] = std::max(width[c], row[c].size());
  auto line = [&](const std::vector<std::string>& cells) {
    std::string s;
    for (size_t c = 0; c < width.size(); ++c) {
      const std::string cell = c < cells.size() ? cells[c] : "";
      if (c > 0) s += "  ";
      // First column left-aligned (names), the others right-aligned (numbers).
      if (c == 0)
        s += cell + std::string(width[c] - cell.size(), ' ');
      else
        s += std::string(width[c] - cell.size(), ' ') + cell;
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s + "\n";
  };
  std::string out = line(header);
  size_t total = 0;
  for (size_t w : width) total += w;
  out += std::string(total + 2 * (width.size() - 1), '-') + "\n";
  for (const auto& row : rows) out += line(row);
  return out;
}

std::string FormatAteTable(const AteResult& ate) {
  std::vector<std::vector<std::string>> rows;
  for (const RobotAte& r : ate.robots)
    rows.push_back({"robot " + std::to_string(r.robot.value()), std::to_string(r.num_pairs),
                    FormatFixed(r.team_aligned.rmse, 3), FormatFixed(r.team_aligned.mean, 3),
                    FormatFixed(r.team_aligned.median, 3), FormatFixed(r.team_aligned.max, 3),
                    FormatFixed(r.rotation_deg.rmse, 2), FormatFixed(r.self_aligned.rmse, 3)});
  rows.push_back({"team", std::to_string(ate.num_pairs), FormatFixed(ate.team.rmse, 3),
                  FormatFixed(ate.team.mean, 3), FormatFixed(ate.team.median, 3),
                  FormatFixed(ate.team.max, 3), FormatFixed(ate.team_rotation_deg.rmse, 2), "-"});
  std::string title = "ATE after " + std::string(ToString(ate.alignment)) +
                      " alignment (association by " + ToString(ate.association) + ", " +
                      std::to_string(ate.unmatched_est) + " unmatched estimated poses";
  if (ate.alignment == AlignmentType::kSim3)
    title += ", team scale " + FormatFixed(ate.team_alignment.scale, 4);
  title += ")\n";
  return title + FormatTable({"", "poses", "rmse_m", "mean_m", "median_m", "max_m", "rot_rmse_deg",
                              "self_aligned_rmse_m"},
                             rows);
}

std::string FormatRpeTable(const RpeResult& rpe) {
  const bool dist = rpe.mode == RpeMode::kDistance;
  std::vector<std::vector<std::string>> rows;
  auto row = [&](const std::string& name, const ErrorStats& t, const ErrorStats& r,
                 const ErrorStats& pct) {
    std::vector<std::string> cells{name,
                                   std::to_string(t.count),
                                   FormatFixed(t.rmse, 3),
                                   FormatFixed(t.median, 3),
                                   FormatFixed(t.max, 3),
                                   FormatFixed(r.rmse, 3),
                                   FormatFixed(r.max, 3)};
    if (dist) cells.push_back(FormatFixed(pct.mean, 2));
    rows.push_back(std::move(cells));
  };
  for (const RobotRpe& r : rpe.robots)
    row("robot " + std::to_string(r.robot.value()), r.translation_m, r.rotation_deg,
        r.translation_pct);
  row("team", rpe.translation_m, rpe.rotation_deg, rpe.translation_pct);
  std::vector<std::string> header{"",        "pairs",      "t_rmse_m", "t_median_m",
                                  "t_max_m", "r_rmse_deg", "r_max_deg"};
  if (dist) header.push_back("t_mean_pct");
  const std::string title =
      dist ? "RPE over " + FormatFixed(rpe.distance_m, 1) + " m of reference path\n"
           : "RPE over a delta of " + std::to_string(rpe.index_delta) + " poses\n";
  return title + FormatTable(header, rows);
}

std::string FormatLoopClosureTable(const LoopClosureClassification& loops) {
  const size_t intra = loops.verdicts.size() - loops.num_inter_robot;
  const size_t intra_in = loops.num_inliers - loops.num_inter_robot_inliers;
  auto pct = [](size_t a, size_t b) { return b ? FormatFixed(100.0 * a / b, 1) : "-"; };
  return "Loop closures against ground truth\n" +
         FormatTable(
             {"", "loops", "inliers", "outliers", "inliers_pct"},
             {{"intra-robot", std::to_string(intra), std::to_string(intra_in),
               std::to_string(intra - intra_in), pct(intra_in, intra)},
              {"inter-robot", std::to_string(loops.num_inter_robot),
               std::to_string(loops.num_inter_robot_inliers),
               std::to_string(loops.num_inter_robot - loops.num_inter_robot_inliers),
               pct(loops.num_inter_robot_inliers, loops.num_inter_robot)},
              {"all", std::to_string(loops.verdicts.size()), std::to_string(loops.num_inliers),
               std::to_string(loops.num_outliers), pct(loops.num_inliers, loops.verdicts.size())}});
}

std::string FormatInlierDecisionTable(const InlierDecisionScore& s) {
  return "Inlier decisions against ground truth\n" +
         FormatTable(
             {"", "tp", "fp", "fn", "tn", "precision", "recall"},
             {{"loop closures", std::to_string(s.true_positives), std::to_string(s.false_positives),
               std::to_string(s.false_negatives), std::to_string(s.true_negatives),
               FormatFixed(s.precision, 4), FormatFixed(s.recall, 4)}});
}

}  // namespace chorus::eval
