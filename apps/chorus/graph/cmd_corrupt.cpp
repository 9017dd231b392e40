// `chorus corrupt GRAPH -o OUT`: injects outlier loop closures (random, local or group, after
// Suenderhauf's Vertigo study) and lists them in a JSON file for scoring.
#include <iostream>

#include "chorus/graph/io.h"
#include "chorus/graph/outliers.h"
#include "command.h"
#include "graph_cli.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string graph, output, json, mode = "random", out_format = "auto";
    OutlierOptions options;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("GRAPH", a->graph, "input pose graph (any format `chorus info` reads)")
      ->required();
  sub.add_option("-o,--output", a->output,
                 "corrupted graph (.g2o, .graph/.toro, .csv, or a directory with --out-format)")
      ->required();
  sub.add_option("--out-format", a->out_format,
                 "auto | g2o | toro | kimera-csv | kimera-csv-dir | g2o-dir")
      ->capture_default_str();
  sub.add_option("--mode", a->mode, "random | local | group")->capture_default_str();
  sub.add_option("--fraction", a->options.fraction,
                 "fraction of the output graph's loop closures that are outliers, in [0, 1)")
      ->capture_default_str();
  sub.add_option("--count", a->options.count,
                 "add exactly this many outliers instead (-1: use --fraction)")
      ->capture_default_str();
  sub.add_option("--group-size", a->options.group_size, "group mode: outliers per group")
      ->capture_default_str();
  sub.add_option("--local-radius", a->options.local_radius,
                 "local mode: largest pose-index offset of the second pose (>= 2)")
      ->capture_default_str();
  sub.add_flag("--inter-robot-only", a->options.inter_robot_only,
               "only between different robots (the fraction then counts inter-robot loops)");
  sub.add_option("--seed", a->options.seed, "random seed")->capture_default_str();
  sub.add_option("--json", a->json, "write the summary and the outlier edges as JSON");
  return [a]() -> int {
    if (!FromString(a->mode, &a->options.mode))
      return Fail("corrupt", "unknown --mode '" + a->mode + "' (random, local, group)");
    GraphFormat out_format;
    if (!FromString(a->out_format, &out_format))
      return Fail("corrupt", "unknown --out-format '" + a->out_format + "'");
    std::string why;
    if (!a->options.IsValid(&why)) return Fail("corrupt", why);
    auto graph = ReadPoseGraph(a->graph);
    if (!graph.ok()) return Fail("corrupt", graph.status().ToString());
    auto injection = InjectOutliers(&graph.value(), a->options);
    if (!injection.ok()) return Fail("corrupt", injection.status().ToString());
    if (Status st = WritePoseGraph(*graph, a->output, out_format); !st.ok())
      return Fail("corrupt", st.ToString());

    const size_t k = injection->outlier_indices.size();
    std::cout << a->graph << " -> " << a->output << ": added " << k << " "
              << ToString(a->options.mode) << " outliers (" << injection->loop_closures_before
              << " -> " << injection->loop_closures_after << " loop closures"
              << (a->options.inter_robot_only ? ", inter-robot" : "") << ", "
              << (injection->loop_closures_after
                      ? 100.0 * static_cast<double>(k) /
                            static_cast<double>(injection->loop_closures_after)
                      : 0.0)
              << "% outliers)" << std::endl;
    if (a->json.empty()) return 0;
    // g2o keys of the endpoints as the output file spells them (Symbol keys for multi-robot).
    const auto robots = graph->Robots();
    const bool symbol = graph->key_format == KeyFormat::kSymbol ||
                        !(robots.empty() || (robots.size() == 1 && robots[0] == RobotId(0)));
    auto key = [&](const GlobalPoseId& id) {
      return symbol && id.robot.value() < NumSymbolRobots() ? ToSymbolKey(id) : id.pose.value();
    };
    nlohmann::json outliers = nlohmann::json::array();
    for (size_t idx : injection->outlier_indices) {
      const Measurement& m = graph->measurements[idx];
      outliers.push_back({{"index", idx},
                          {"from", IdJson(m.from)},
                          {"to", IdJson(m.to)},
                          {"from_key", key(m.from)},
                          {"to_key", key(m.to)}});
    }
    nlohmann::json j = {{"input", a->graph},
                        {"output", a->output},
                        {"mode", ToString(a->options.mode)},
                        {"fraction", a->options.fraction},
                        {"count", a->options.count},
                        {"group_size", a->options.group_size},
                        {"local_radius", a->options.local_radius},
                        {"inter_robot_only", a->options.inter_robot_only},
                        {"seed", a->options.seed},
                        {"num_outliers", k},
                        {"loop_closures_before", injection->loop_closures_before},
                        {"loop_closures_after", injection->loop_closures_after},
                        {"key_format", symbol ? "symbol" : "plain"},
                        {"graph", GraphSummaryJson(*graph)},
                        {"outliers", outliers}};
    if (std::string err = WriteJsonFile(j, a->json); !err.empty()) return Fail("corrupt", err);
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kCorrupt, "corrupt",
                        "Inject outlier loop closures (random, local, group) into a pose graph",
                        Setup);

}  // namespace
}  // namespace chorus::app
