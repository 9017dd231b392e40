// `chorus split GRAPH --robots N -o OUT`: splits a single-robot graph into N robots' contiguous
// segments (as in the distributed PGO literature) and writes the multi-robot graph.
#include <iostream>

#include "chorus/graph/io.h"
#include "chorus/graph/split.h"
#include "command.h"
#include "graph_cli.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string graph, output, out_format = "g2o-dir", json;
    int robots = 2;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("GRAPH", a->graph, "single-robot pose graph (any format `chorus info` reads)")
      ->required();
  sub.add_option("--robots", a->robots, "number of robots")->capture_default_str();
  sub.add_option("-o,--output", a->output, "output graph (directory for the *-dir formats)")
      ->required();
  sub.add_option("--out-format", a->out_format,
                 "g2o-dir | kimera-csv-dir | g2o | kimera-csv | auto")
      ->capture_default_str();
  sub.add_option("--json", a->json,
                 "write the summary and the id mapping (split id -> input id) as JSON");
  return [a]() -> int {
    GraphFormat out_format;
    if (!FromString(a->out_format, &out_format))
      return Fail("split", "unknown --out-format '" + a->out_format + "'");
    auto graph = ReadPoseGraph(a->graph);
    if (!graph.ok()) return Fail("split", graph.status().ToString());
    auto split = SplitIntoRobots(*graph, a->robots);
    if (!split.ok()) return Fail("split", split.status().ToString());
    if (Status st = WritePoseGraph(split->graph, a->output, out_format); !st.ok())
      return Fail("split", st.ToString());
    std::cout << a->graph << " -> " << a->output << ": " << Describe(split->graph) << std::endl;
    if (!a->json.empty()) {
      nlohmann::json mapping = nlohmann::json::array();
      for (const auto& [new_id, original] : split->new_to_original)
        mapping.push_back({{"split", IdJson(new_id)}, {"original", IdJson(original)}});
      nlohmann::json j = {{"input", a->graph},
                          {"output", a->output},
                          {"num_robots", a->robots},
                          {"graph", GraphSummaryJson(split->graph)},
                          {"mapping", mapping}};
      if (std::string err = WriteJsonFile(j, a->json); !err.empty()) return Fail("split", err);
    }
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kSplit, "split", "Split a single-robot graph among N robots", Setup);

}  // namespace
}  // namespace chorus::app
