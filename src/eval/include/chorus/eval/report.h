#pragma once
// Evaluation results as JSON (nlohmann-json; units in key names: `rmse_m`, `max_deg`) and as
// readable fixed-width tables for the terminal.

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "chorus/eval/ate.h"
#include "chorus/eval/loop_closures.h"
#include "chorus/eval/rpe.h"

namespace chorus::eval {

// {"count", "rmse_<unit>", "mean_<unit>", "median_<unit>", "std_<unit>", "min_<unit>",
//  "max_<unit>"}.
nlohmann::json ToJson(const ErrorStats& stats, const std::string& unit);
nlohmann::json ToJson(const AteResult& ate);
nlohmann::json ToJson(const RpeResult& rpe);
// With `include_verdicts`, one entry per loop closure as well.
nlohmann::json ToJson(const LoopClosureClassification& loops, bool include_verdicts = false);
nlohmann::json ToJson(const InlierDecisionScore& score);
nlohmann::json ToJson(const std::vector<AteOverTimePoint>& series);

// One row per robot and a "team" row.
std::string FormatAteTable(const AteResult& ate);
std::string FormatRpeTable(const RpeResult& rpe);
std::string FormatLoopClosureTable(const LoopClosureClassification& loops);
std::string FormatInlierDecisionTable(const InlierDecisionScore& score);

// A fixed-width text table: header row, a rule, then rows (cells already formatted).
std::string FormatTable(const std::vector<std::string>& header,
                        const std::vector<std::vector<std::string>>& rows);
// "%.*f".
std::string FormatFixed(double value, int decimals);

}  // namespace chorus::eval
