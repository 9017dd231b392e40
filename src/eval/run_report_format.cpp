// Run reports as JSON (summary.json), Markdown and HTML; sweep tables (see run_report.h).
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chorus/eval/report.h"
#include "chorus/eval/run_report.h"

namespace chorus::eval {

using nlohmann::json;

namespace {

// NaN (not measured) as JSON null.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Cell(double v, int decimals) {
  return std::isfinite(v) ? FormatFixed(v, decimals) : "n/a";
}

Status ReadNum(const json& j, const char* key, const std::string& where, double* out) {
  const auto it = j.find(key);
  if (it == j.end()) return ParseError(where + ": missing \"" + key + "\"");
  if (it->is_null()) {
    *out = kNotMeasured;
    return Status::Ok();
  }
  if (!it->is_number()) return ParseError(where + ": \"" + key + "\" is not a number");
  *out = it->get<double>();
  return Status::Ok();
}

template <typename T>
Status ReadCount(const json& j, const char* key, const std::string& where, T* out) {
  double v = 0;
  CHORUS_RETURN_IF_ERROR(ReadNum(j, key, where, &v));
  if (!(v >= 0) || v != std::floor(v))
    return ParseError(where + ": \"" + key + "\" is not a non-negative integer");
  *out = static_cast<T>(v);
  return Status::Ok();
}

json LinkJson(const LinkRow& r) {
  return {{"from", r.from.value()},
          {"to", r.to.value()},
          {"samples", r.samples},
          {"delay_max_s", Num(r.delay_max_s)},
          {"delay_avg_s", Num(r.delay_avg_s)},
          {"delay_source", r.delay_source},
          {"bandwidth_max_bytes_per_s", r.bandwidth_max_bytes_per_s},
          {"bandwidth_avg_bytes_per_s", r.bandwidth_avg_bytes_per_s},
          {"bandwidth_max_mb_per_s", r.bandwidth_max_bytes_per_s * 1e-6},
          {"bandwidth_avg_mb_per_s", r.bandwidth_avg_bytes_per_s * 1e-6},
          {"packet_drop_pct", Num(r.packet_drop_pct)}};
}

Status LinkFromJson(const json& j, const std::string& where, LinkRow* r) {
  if (!j.is_object()) return ParseError(where + ": not an object");
  uint32_t from = 0, to = 0;
  if (j.contains("from")) CHORUS_RETURN_IF_ERROR(ReadCount(j, "from", where, &from));
  if (j.contains("to")) CHORUS_RETURN_IF_ERROR(ReadCount(j, "to", where, &to));
  r->from = RobotId(from);
  r->to = RobotId(to);
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "samples", where, &r->samples));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "delay_max_s", where, &r->delay_max_s));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "delay_avg_s", where, &r->delay_avg_s));
  CHORUS_RETURN_IF_ERROR(
      ReadNum(j, "bandwidth_max_bytes_per_s", where, &r->bandwidth_max_bytes_per_s));
  CHORUS_RETURN_IF_ERROR(
      ReadNum(j, "bandwidth_avg_bytes_per_s", where, &r->bandwidth_avg_bytes_per_s));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "packet_drop_pct", where, &r->packet_drop_pct));
  if (j.contains("delay_source") && j["delay_source"].is_string())
    r->delay_source = j["delay_source"].get<std::string>();
  return Status::Ok();
}

json AteSeriesJson(const std::vector<AteTimePoint>& s) {
  json out = json::array();
  for (const AteTimePoint& p : s)
    out.push_back({{"t_s", p.t_s},
                   {"ate_m", p.ate_m},
                   {"robots_estimated", p.robots_estimated},
                   {"robots_total", p.robots_total},
                   {"pairs", p.pairs}});
  return out;
}

Status AteSeriesFromJson(const json& j, const std::string& where, std::vector<AteTimePoint>* s) {
  if (!j.is_array()) return ParseError(where + ": not an array");
  for (const json& p : j) {
    AteTimePoint a;
    if (!p.is_object()) return ParseError(where + ": an entry is not an object");
    CHORUS_RETURN_IF_ERROR(ReadNum(p, "t_s", where, &a.t_s));
    CHORUS_RETURN_IF_ERROR(ReadNum(p, "ate_m", where, &a.ate_m));
    CHORUS_RETURN_IF_ERROR(ReadCount(p, "robots_estimated", where, &a.robots_estimated));
    CHORUS_RETURN_IF_ERROR(ReadCount(p, "robots_total", where, &a.robots_total));
    CHORUS_RETURN_IF_ERROR(ReadCount(p, "pairs", where, &a.pairs));
    s->push_back(a);
  }
  return Status::Ok();
}

Status SystemFromJson(const json& j, const std::string& where, SystemRow* r) {
  if (!j.is_object()) return ParseError(where + ": not an object");
  if (!j.contains("system") || !j["system"].is_string())
    return ParseError(where + ": missing \"system\"");
  r->system = j["system"].get<std::string>();
  if (j.contains("label") && j["label"].is_string()) r->label = j["label"].get<std::string>();
  if (j.contains("source") && j["source"].is_string()) r->source = j["source"].get<std::string>();
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "bow_matches", where, &r->bow_matches));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "loops", where, &r->loops));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "inlier_fraction", where, &r->inlier_fraction));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "poses", where, &r->poses));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "optimizations", where, &r->optimization.count));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "iterations_max", where, &r->optimization.iterations_max));
  CHORUS_RETURN_IF_ERROR(
      ReadNum(j, "iterations_median", where, &r->optimization.iterations_median));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "opt_time_max_s", where, &r->optimization.time_max_s));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "opt_time_avg_s", where, &r->optimization.time_avg_s));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "ate_m", where, &r->ate_m));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "backlog_at_end", where, &r->backlog_at_end));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "robots", where, &r->robots));
  CHORUS_RETURN_IF_ERROR(ReadCount(j, "robots_in_global_frame", where, &r->robots_in_global_frame));
  return Status::Ok();
}

}  // namespace

json ToJson(const SystemRow& r) {
  return {{"system", r.system},
          {"source", r.source},
          {"label", r.label},
          {"bow_matches", r.bow_matches},
          {"loops", r.loops},
          {"inlier_fraction", Num(r.inlier_fraction)},
          {"poses", r.poses},
          {"optimizations", r.optimization.count},
          {"iterations_max", r.optimization.iterations_max},
          {"iterations_median", r.optimization.iterations_median},
          {"opt_time_max_s", r.optimization.time_max_s},
          {"opt_time_avg_s", r.optimization.time_avg_s},
          {"ate_m", Num(r.ate_m)},
          {"backlog_at_end", r.backlog_at_end},
          {"robots", r.robots},
          {"robots_in_global_frame", r.robots_in_global_frame}};
}

json ToJson(const RunReport& r) {
  json links = json::array();
  for (const LinkRow& l : r.links) links.push_back(LinkJson(l));
  json bandwidth = json::array();
  for (const LinkSeries& s : r.bandwidth)
    bandwidth.push_back(
        {{"from", s.from.value()}, {"to", s.to.value()}, {"t_s", s.t_s}, {"bytes_per_s", s.bytes_per_s}});
  json settings = json::object();
  for (const auto& [k, v] : r.settings) settings[k] = v;
  json dist = ToJson(r.dist);
  json cent = ToJson(r.cent);
  dist["links"] = links;
  dist["link_average"] = LinkJson(r.link_average);
  return {{"title", r.title},
          {"settings", settings},
          {"mission_end_s", r.mission_end_s},
          {"stopped_at_s", r.stopped_at_s},
          {"stop_reason", r.stop_reason},
          {"dist", dist},
          {"cent", cent},
          {"links", links},
          {"link_average", LinkJson(r.link_average)},
          {"series",
           {{"dist_ate", AteSeriesJson(r.dist_ate)},
            {"cent_ate", AteSeriesJson(r.cent_ate)},
            {"loops_t_s", r.loops_t_s},
            {"bandwidth", bandwidth}}},
          {"notes", r.notes}};
}

Result<RunReport> RunReportFromJson(const json& j, const std::string& source) {
  RunReport r;
  if (!j.is_object()) return ParseError(source + ": not a JSON object");
  for (const char* key : {"title", "settings", "dist", "cent", "links", "link_average", "series"})
    if (!j.contains(key)) return ParseError(source + ": missing \"" + key + "\"");
  if (j["title"].is_string()) r.title = j["title"].get<std::string>();
  if (!j["settings"].is_object()) return ParseError(source + ": \"settings\" is not an object");
  for (const auto& [k, v] : j["settings"].items())
    r.settings[k] = v.is_string() ? v.get<std::string>() : v.dump();
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "mission_end_s", source, &r.mission_end_s));
  CHORUS_RETURN_IF_ERROR(ReadNum(j, "stopped_at_s", source, &r.stopped_at_s));
  if (j.contains("stop_reason") && j["stop_reason"].is_string())
    r.stop_reason = j["stop_reason"].get<std::string>();
  CHORUS_RETURN_IF_ERROR(SystemFromJson(j["dist"], source + ": dist", &r.dist));
  CHORUS_RETURN_IF_ERROR(SystemFromJson(j["cent"], source + ": cent", &r.cent));
  if (!j["links"].is_array()) return ParseError(source + ": \"links\" is not an array");
  for (size_t k = 0; k < j["links"].size(); ++k) {
    LinkRow l;
    CHORUS_RETURN_IF_ERROR(LinkFromJson(j["links"][k], source + ": links[" + std::to_string(k) + "]", &l));
    r.links.push_back(l);
  }
  CHORUS_RETURN_IF_ERROR(LinkFromJson(j["link_average"], source + ": link_average", &r.link_average));
  const json& s = j["series"];
  if (!s.is_object()) return ParseError(source + ": \"series\" is not an object");
  for (const char* key : {"dist_ate", "cent_ate", "loops_t_s", "bandwidth"})
    if (!s.contains(key)) return ParseError(source + ": series has no \"" + key + "\"");
  CHORUS_RETURN_IF_ERROR(AteSeriesFromJson(s["dist_ate"], source + ": series.dist_ate", &r.dist_ate));
  CHORUS_RETURN_IF_ERROR(AteSeriesFromJson(s["cent_ate"], source + ": series.cent_ate", &r.cent_ate));
  if (!s["loops_t_s"].is_array()) return ParseError(source + ": series.loops_t_s is not an array");
  for (const json& t : s["loops_t_s"]) {
    if (!t.is_number()) return ParseError(source + ": series.loops_t_s holds a non-number");
    r.loops_t_s.push_back(t.get<double>());
  }
  if (!s["bandwidth"].is_array()) return ParseError(source + ": series.bandwidth is not an array");
  for (const json& b : s["bandwidth"]) {
    LinkSeries ls;
    const std::string where = source + ": series.bandwidth";
    uint32_t from = 0, to = 0;
    if (!b.is_object()) return ParseError(where + ": an entry is not an object");
    CHORUS_RETURN_IF_ERROR(ReadCount(b, "from", where, &from));
    CHORUS_RETURN_IF_ERROR(ReadCount(b, "to", where, &to));
    ls.from = RobotId(from);
    ls.to = RobotId(to);
    if (!b.contains("t_s") || !b.contains("bytes_per_s") || !b["t_s"].is_array() ||
        !b["bytes_per_s"].is_array() || b["t_s"].size() != b["bytes_per_s"].size())
      return ParseError(where + ": t_s and bytes_per_s must be arrays of one length");
    for (size_t k = 0; k < b["t_s"].size(); ++k) {
      if (!b["t_s"][k].is_number() || !b["bytes_per_s"][k].is_number())
        return ParseError(where + ": a non-number");
      ls.t_s.push_back(b["t_s"][k].get<double>());
      ls.bytes_per_s.push_back(b["bytes_per_s"][k].get<double>());
    }
    r.bandwidth.push_back(std::move(ls));
  }
  if (j.contains("notes") && j["notes"].is_array())
    for (const json& n : j["notes"])
      if (n.is_string()) r.notes.push_back(n.get<std::string>());
  return r;
}

std::string FormatTableIMarkdown(const std::vector<const SystemRow*>& rows) {
  std::ostringstream os;
  os << "| system | # matches | # loops | % inliers | # poses | # iters max | # iters median | "
        "opt time max (s) | opt time avg (s) | ATE (m) | robots in global frame | backlog at end |\n"
     << "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
  for (const SystemRow* r : rows) {
    const bool dist = r->system == "dist";
    const std::string name = dist                          ? "Dist"
                             : r->source == "base_station" ? "Cent (base station)"
                             : r->source == "union_graph"  ? "Cent (union graph)"
                                                           : "Cent";
    // The base station's iterations are LM iterations per solve (its label says so).
    const bool iters = dist || r->source == "base_station";
    os << "| " << name << " | " << r->bow_matches << " | " << r->loops << " | "
       << Cell(100.0 * r->inlier_fraction, 1) << " | " << r->poses << " | "
       << (iters ? std::to_string(r->optimization.iterations_max) : "-") << " | "
       << (iters ? FormatFixed(r->optimization.iterations_median, 1) : "-") << " | "
       << FormatFixed(r->optimization.time_max_s, 3) << " | "
       << FormatFixed(r->optimization.time_avg_s, 3) << " | " << Cell(r->ate_m, 3) << " | "
       << r->robots_in_global_frame << "/" << r->robots << " | " << r->backlog_at_end << " |\n";
  }
  return os.str();
}

std::string FormatTableIIMarkdown(const std::vector<LinkRow>& links, const LinkRow& average) {
  std::ostringstream os;
  os << "| link | delay max (s) | delay avg (s) | bandwidth max (MB/s) | bandwidth avg (MB/s) | "
        "% drop | delay from |\n"
     << "| --- | ---: | ---: | ---: | ---: | ---: | --- |\n";
  auto row = [&](const std::string& name, const LinkRow& l) {
    os << "| " << name << " | " << Cell(l.delay_max_s, 3) << " | " << Cell(l.delay_avg_s, 4)
       << " | " << Cell(l.bandwidth_max_bytes_per_s * 1e-6, 4) << " | "
       << Cell(l.bandwidth_avg_bytes_per_s * 1e-6, 4) << " | " << Cell(l.packet_drop_pct, 2)
       << " | " << (l.delay_source.empty() ? "-" : l.delay_source) << " |\n";
  };
  for (const LinkRow& l : links)
    row(std::to_string(l.from.value()) + " -> " + std::to_string(l.to.value()), l);
  row("**average over links**", average);
  return os.str();
}

namespace {

std::string SettingsLine(const RunReport& r) {
  std::string s;
  for (const auto& [k, v] : r.settings) s += (s.empty() ? "" : ", ") + k + " " + v;
  return s;
}

}  // namespace

std::string RunReportMarkdown(const RunReport& r, const std::vector<std::string>& plots) {
  std::ostringstream os;
  os << "# Chorus run: " << r.title << "\n\n"
     << "Settings: " << SettingsLine(r) << ".\n\n"
     << "Mission end (every robot finished its path): " << FormatFixed(r.mission_end_s, 1)
     << " s; run stopped at " << FormatFixed(r.stopped_at_s, 1) << " s mission time ("
     << r.stop_reason << ").\n\n"
     << "## Table I: front-end and back-end\n\n"
     << FormatTableIMarkdown({&r.dist, &r.cent}) << "\n"
     << "- Dist: " << r.dist.label << "\n- Cent: " << r.cent.label << "\n\n"
     << "## Table II: communication (per directed link)\n\n"
     << FormatTableIIMarkdown(r.links, r.link_average) << "\n";
  if (!plots.empty()) {
    os << "## Plots\n\n";
    for (const std::string& p : plots) os << "![" << p << "](" << p << ")\n\n";
  }
  if (!r.notes.empty()) {
    os << "## Notes\n\n";
    for (const std::string& n : r.notes) os << "- " << n << "\n";
  }
  return os.str();
}

namespace {

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

// A Markdown table (as FormatTable*Markdown writes it) as an HTML table.
std::string MarkdownTableToHtml(const std::string& md) {
  std::istringstream in(md);
  std::string line, out = "<table>\n";
  int n = 0;
  while (std::getline(in, line)) {
    if (line.size() < 2 || line[0] != '|') continue;
    ++n;
    if (n == 2) continue;  // the alignment row
    const char* tag = n == 1 ? "th" : "td";
    out += "<tr>";
    size_t start = 1;
    while (start < line.size()) {
      const size_t bar = line.find('|', start);
      if (bar == std::string::npos) break;
      std::string cell = line.substr(start, bar - start);
      const size_t a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
      cell = a == std::string::npos ? "" : cell.substr(a, b - a + 1);
      if (cell.size() > 4 && cell.rfind("**", 0) == 0) cell = cell.substr(2, cell.size() - 4);
      out += std::string("<") + tag + ">" + Escape(cell) + "</" + tag + ">";
      start = bar + 1;
    }
    out += "</tr>\n";
  }
  return out + "</table>\n";
}

}  // namespace

std::string RunReportHtml(const RunReport& r, const std::vector<std::string>& plots) {
  std::ostringstream os;
  os << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Chorus run: "
     << Escape(r.title) << "</title>\n<style>body{font-family:sans-serif;max-width:1200px;"
     << "margin:auto}table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;"
     << "text-align:right}img{max-width:100%}</style></head><body>\n"
     << "<h1>Chorus run: " << Escape(r.title) << "</h1>\n<p>Settings: " << Escape(SettingsLine(r))
     << ".</p>\n<p>Mission end: " << FormatFixed(r.mission_end_s, 1) << " s; stopped at "
     << FormatFixed(r.stopped_at_s, 1) << " s (" << Escape(r.stop_reason) << ").</p>\n"
     << "<h2>Table I: front-end and back-end</h2>\n"
     << MarkdownTableToHtml(FormatTableIMarkdown({&r.dist, &r.cent})) << "<ul><li>Dist: "
     << Escape(r.dist.label) << "</li><li>Cent: " << Escape(r.cent.label) << "</li></ul>\n"
     << "<h2>Table II: communication (per directed link)</h2>\n"
     << MarkdownTableToHtml(FormatTableIIMarkdown(r.links, r.link_average));
  if (!plots.empty()) {
    os << "<h2>Plots</h2>\n";
    for (const std::string& p : plots)
      os << "<p><img src=\"" << Escape(p) << "\" alt=\"" << Escape(p) << "\"></p>\n";
  }
  if (!r.notes.empty()) {
    os << "<h2>Notes</h2>\n<ul>\n";
    for (const std::string& n : r.notes) os << "<li>" << Escape(n) << "</li>\n";
    os << "</ul>\n";
  }
  os << "</body></html>\n";
  return os.str();
}

std::string FormatSweepMarkdown(const SweepTable& t, int decimals) {
  std::ostringstream os;
  os << "| group |";
  for (const std::string& m : t.metrics) os << " " << m << " |";
  os << " runs |\n| --- |";
  for (size_t k = 0; k < t.metrics.size(); ++k) os << " ---: |";
  os << " ---: |\n";
  for (size_t g = 0; g < t.groups.size(); ++g) {
    os << "| " << t.groups[g] << " |";
    size_t runs = 0;
    for (const MeanStd& c : t.cells[g]) {
      runs = std::max(runs, c.n);
      if (c.n == 0)
        os << " n/a |";
      else
        os << " " << FormatFixed(c.mean, decimals) << " +- " << FormatFixed(c.std_dev, decimals)
           << " |";
    }
    os << " " << runs << " |\n";
  }
  return os.str();
}

json ToJson(const SweepTable& t) {
  json groups = json::array();
  for (size_t g = 0; g < t.groups.size(); ++g) {
    json cells = json::object();
    for (size_t m = 0; m < t.metrics.size(); ++m) {
      const MeanStd& c = t.cells[g][m];
      cells[t.metrics[m]] = {{"n", c.n}, {"mean", Num(c.mean)}, {"std", Num(c.std_dev)}};
    }
    groups.push_back({{"group", t.groups[g]}, {"metrics", cells}});
  }
  return {{"metrics", t.metrics}, {"groups", groups}};
}

}  // namespace chorus::eval
