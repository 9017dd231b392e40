// `chorus info GRAPH`: reads a pose graph in any supported format and prints what it holds.
#include <iomanip>
#include <iostream>

#include "chorus/common/timer.h"
#include "chorus/graph/io.h"
#include "command.h"
#include "graph_cli.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string graph, format = "auto", json;
  };
  auto args = std::make_shared<Args>();
  sub.add_option("GRAPH", args->graph,
                 "pose graph: g2o, TORO (.graph/.toro), Kimera CSV file or robot<K>/ directory, "
                 "per-robot g2o directory, Vertigo ground-truth directory")
      ->required();
  sub.add_option("--format", args->format,
                 "auto | g2o | toro | kimera-csv | kimera-csv-dir | g2o-dir | vertigo-gt")
      ->capture_default_str();
  sub.add_option("--json", args->json, "write the summary as JSON");
  return [args]() -> int {
    GraphFormat format;
    if (!FromString(args->format, &format))
      return Fail("info", "unknown --format '" + args->format + "'");
    if (format == GraphFormat::kAuto) {
      auto detected = DetectGraphFormat(args->graph);
      if (!detected.ok()) return Fail("info", detected.status().ToString());
      format = *detected;
    }
    const Timer timer;
    auto graph = ReadPoseGraph(args->graph, format);
    if (!graph.ok()) return Fail("info", graph.status().ToString());
    const double read_s = timer.ElapsedSeconds();
    if (Status st = graph->Validate(); !st.ok()) return Fail("info", st.ToString());

    nlohmann::json j = GraphSummaryJson(*graph);
    j["input"] = args->graph;
    j["format"] = ToString(format);
    j["read_time_s"] = read_s;
    std::cout << args->graph << " (" << ToString(format) << "): " << Describe(*graph)
              << (graph->planar ? ", 2D" : ", 3D") << '\n';
    const auto row = [](const std::string& name, const nlohmann::json& v) {
      std::cout << "  " << std::left << std::setw(30) << name << v.dump() << '\n';
    };
    for (const char* key : {"num_poses", "num_measurements", "num_odometry", "num_loop_closures",
                            "num_intra_robot_loop_closures", "num_inter_robot", "num_known_inliers",
                            "num_fixed", "num_robots", "key_format"})
      row(key, j[key]);
    if (graph->Robots().size() > 1)
      for (const auto& r : j["robots"])
        row("robot " + r["robot"].dump() + " poses", r["num_poses"]);
    row("read_time_s", j["read_time_s"]);
    std::cout.flush();
    if (!args->json.empty())
      if (std::string err = WriteJsonFile(j, args->json); !err.empty()) return Fail("info", err);
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kInfo, "info", "Describe a pose graph (any supported format)", Setup);

}  // namespace
}  // namespace chorus::app
