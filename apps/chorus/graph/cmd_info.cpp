// `chorus info GRAPH`: reads a pose graph and prints what it holds.
#include <iostream>

#include <nlohmann/json.hpp>

#include "chorus/graph/g2o.h"
#include "command.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string graph, json;
  };
  auto args = std::make_shared<Args>();
  sub.add_option("GRAPH", args->graph, "pose graph (g2o)")->required();
  sub.add_option("--json", args->json, "write the summary as JSON");
  return [args]() -> int {
    auto graph = ReadG2o(args->graph);
    if (!graph.ok()) return Fail("info", graph.status().ToString());
    if (Status st = graph->Validate(); !st.ok()) return Fail("info", st.ToString());
    std::cout << args->graph << ": " << Describe(*graph) << (graph->planar ? ", 2D" : ", 3D")
              << std::endl;
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kInfo, "info", "Describe a pose graph", Setup);

}  // namespace
}  // namespace chorus::app
