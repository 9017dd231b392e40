#include "chorus/eval/decisions.h"

#include <fstream>
#include <nlohmann/json.hpp>

namespace chorus::eval {

Result<std::set<size_t>> ParseRejectedEdges(std::istream& in, const std::string& source,
                                            const PoseGraph& graph) {
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return ParseError(source + ": not valid JSON");
  if (!j.is_object() || !j.contains("outlier_edges") || !j["outlier_edges"].is_array())
    return ParseError(source + ": no \"outlier_edges\" array");
  std::set<size_t> rejected;
  const nlohmann::json& edges = j["outlier_edges"];
  for (size_t k = 0; k < edges.size(); ++k) {
    const nlohmann::json& e = edges[k];
    const std::string where = source + ": outlier_edges[" + std::to_string(k) + "]";
    auto id = [&](const char* key, GlobalPoseId* out) {
      if (!e.contains(key)) return false;
      const nlohmann::json& v = e[key];
      if (!v.is_array() || v.size() != 2 || !v[0].is_number_unsigned() ||
          !v[1].is_number_unsigned() || v[0].get<uint64_t>() > UINT32_MAX)
        return false;
      *out = GlobalPoseId(v[0].get<uint32_t>(), v[1].get<uint64_t>());
      return true;
    };
    GlobalPoseId from, to;
    if (!e.is_object() || !e.contains("index") || !e["index"].is_number_unsigned() ||
        !id("from", &from) || !id("to", &to))
      return ParseError(where + ": expected {\"index\": n, \"from\": [r, p], \"to\": [r, p]}");
    const uint64_t index = e["index"].get<uint64_t>();
    if (index >= graph.measurements.size())
      return InvalidArgument(where + ": index " + std::to_string(index) + " but the graph has " +
                             std::to_string(graph.measurements.size()) + " edges");
    const Measurement& m = graph.measurements[index];
    if (m.from != from || m.to != to)
      return InvalidArgument(where + ": edge " + std::to_string(index) + " is " +
                             m.from.ToString() + " -> " + m.to.ToString() + " in the graph, not " +
                             from.ToString() + " -> " + to.ToString());
    if (!rejected.insert(size_t(index)).second)
      return InvalidArgument(where + ": edge " + std::to_string(index) + " is listed twice");
  }
  return rejected;
}

Result<std::set<size_t>> ReadRejectedEdges(const std::string& path, const PoseGraph& graph) {
  std::ifstream in(path);
  if (!in) return IoError("cannot open " + path);
  return ParseRejectedEdges(in, path, graph);
}

std::vector<bool> AcceptedUnlessRejected(const LoopClosureClassification& truth,
                                         const std::set<size_t>& rejected) {
  std::vector<bool> accepted;
  accepted.reserve(truth.verdicts.size());
  for (const LoopClosureVerdict& v : truth.verdicts)
    accepted.push_back(!rejected.count(v.measurement_index));
  return accepted;
}

}  // namespace chorus::eval
