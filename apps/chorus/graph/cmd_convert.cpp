// `chorus convert IN -o OUT`: reads a pose graph in one format and writes it in another.
#include <iostream>

#include "chorus/graph/io.h"
#include "command.h"
#include "graph_cli.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  struct Args {
    std::string input, output, in_format = "auto", out_format = "auto", json;
  };
  auto a = std::make_shared<Args>();
  sub.add_option("IN", a->input, "input pose graph (any format `chorus info` reads)")->required();
  sub.add_option("-o,--output", a->output,
                 "output: .g2o, .graph/.toro, .csv, or a directory with --out-format")
      ->required();
  sub.add_option("--in-format", a->in_format,
                 "auto | g2o | toro | kimera-csv | kimera-csv-dir | g2o-dir | vertigo-gt")
      ->capture_default_str();
  sub.add_option("--out-format", a->out_format,
                 "auto | g2o | toro | kimera-csv | kimera-csv-dir | g2o-dir")
      ->capture_default_str();
  sub.add_option("--json", a->json, "write a summary of the graph as JSON");
  return [a]() -> int {
    GraphFormat in_format, out_format;
    if (!FromString(a->in_format, &in_format))
      return Fail("convert", "unknown --in-format '" + a->in_format + "'");
    if (!FromString(a->out_format, &out_format))
      return Fail("convert", "unknown --out-format '" + a->out_format + "'");
    auto graph = ReadPoseGraph(a->input, in_format);
    if (!graph.ok()) return Fail("convert", graph.status().ToString());
    if (Status st = WritePoseGraph(*graph, a->output, out_format); !st.ok())
      return Fail("convert", st.ToString());
    std::cout << a->input << " -> " << a->output << ": " << Describe(*graph) << std::endl;
    if (!a->json.empty()) {
      nlohmann::json j = GraphSummaryJson(*graph);
      j["input"] = a->input;
      j["output"] = a->output;
      if (std::string err = WriteJsonFile(j, a->json); !err.empty()) return Fail("convert", err);
    }
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kConvert, "convert", "Convert a pose graph between formats", Setup);

}  // namespace
}  // namespace chorus::app
