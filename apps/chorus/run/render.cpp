// RenderReport (evaluate.h): plots through scripts/plot_run.py, then report.md / report.html.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "run/evaluate.h"
#include "run/process.h"

#ifndef CHORUS_PLOT_SCRIPT
#define CHORUS_PLOT_SCRIPT ""
#endif

namespace chorus::app {
namespace {
namespace fs = std::filesystem;
}  // namespace

Status RenderReport(const std::string& dir, const std::string& plot_script) {
  const std::string summary_path = (fs::path(dir) / "summary.json").string();
  std::ifstream in(summary_path);
  if (!in) return NotFound("cannot open " + summary_path);
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return ParseError(summary_path + ": not JSON");
  auto report = eval::RunReportFromJson(j, summary_path);
  if (!report.ok()) return report.status();

  std::string script = plot_script;
  if (script.empty() && std::getenv("CHORUS_PLOT_SCRIPT")) script = std::getenv("CHORUS_PLOT_SCRIPT");
  if (script.empty()) script = CHORUS_PLOT_SCRIPT;
  const fs::path plots = fs::path(dir) / "plots";
  std::error_code ec;
  fs::remove_all(plots, ec);
  fs::create_directories(plots, ec);
  const std::string log = (fs::path(dir) / "plot.txt").string();
  std::string plot_note;
  if (script.empty() || !fs::exists(script)) {
    plot_note = "no plots: the plot script " + (script.empty() ? std::string("(unset)") : script) +
                " was not found (set CHORUS_PLOT_SCRIPT)";
  } else if (!fs::exists("/usr/bin/python3")) {
    plot_note = "no plots: /usr/bin/python3 is missing (apt-get install python3-matplotlib)";
  } else {
    const Status st = RunToEnd({"/usr/bin/python3", script, dir}, log);
    if (!st.ok()) {
      std::ifstream l(log);
      std::string last, line;
      while (std::getline(l, line))
        if (!line.empty()) last = line;
      plot_note = "no plots: " + script + " failed (" + last + "; see plot.txt)";
    }
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(plots, ec))
    if (e.path().extension() == ".png") files.push_back("plots/" + e.path().filename().string());
  std::sort(files.begin(), files.end());
  if (!plot_note.empty()) report->notes.push_back(plot_note);
  for (const auto& [name, text] :
       {std::pair{"report.md", eval::RunReportMarkdown(*report, files)},
        std::pair{"report.html", eval::RunReportHtml(*report, files)}}) {
    const std::string p = (fs::path(dir) / name).string();
    std::ofstream out(p);
    out << text;
    if (!out) return IoError("cannot write " + p);
  }
  return Status::Ok();
}

}  // namespace chorus::app
