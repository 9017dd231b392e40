#pragma once
// Helpers shared by the vision subcommands (vocab, vision pr, vision verify).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chorus/common/status.h"
#include "chorus/vision/keyframe_builder.h"

namespace chorus::app::vision_cmd {

inline bool IsImageFile(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" ||
         ext == ".bmp" || ext == ".tif" || ext == ".tiff";
}

// Image files of a folder (not recursive), minus `exclude`; sorted numerically when every stem
// is an integer (1.jpg, 2.jpg, ..., 10.jpg), lexicographically otherwise.
inline Result<std::vector<std::string>> ListImages(const std::string& dir,
                                                   const std::string& exclude = "") {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return NotFound(dir + ": not a directory");
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (!e.is_regular_file() || !IsImageFile(e.path())) continue;
    if (!exclude.empty() && std::filesystem::equivalent(e.path(), exclude, ec)) continue;
    files.push_back(e.path());
  }
  if (ec) return IoError(dir + ": " + ec.message());
  if (files.empty()) return NotFound(dir + ": no images");
  const bool numeric = std::all_of(files.begin(), files.end(), [](const auto& p) {
    const std::string s = p.stem().string();
    return !s.empty() && s.size() < 19 && std::all_of(s.begin(), s.end(), ::isdigit);
  });
  std::sort(files.begin(), files.end(), [numeric](const auto& a, const auto& b) {
    if (numeric) return std::stoll(a.stem().string()) < std::stoll(b.stem().string());
    return a.filename().string() < b.filename().string();
  });
  std::vector<std::string> out;
  for (const auto& f : files) out.push_back(f.string());
  return out;
}

// ORB options shared by the commands' flags.
inline void AddOrbFlags(CLI::App& sub, vision::OrbOptions* orb, bool* no_bucketing) {
  sub.add_option("--features", orb->num_features, "ORB features per image")->capture_default_str();
  sub.add_flag("--no-bucketing", *no_bucketing,
               "plain OpenCV ORB (no grid bucketing, OpenCV's FAST threshold 20)");
}

inline Status WriteJson(const nlohmann::json& j, const std::string& path) {
  if (path.empty()) return Status::Ok();
  std::ofstream out(path);
  if (!out) return IoError(path + ": cannot open for writing");
  out << j.dump(2) << "\n";
  if (!out) return IoError(path + ": write failed");
  return Status::Ok();
}

inline nlohmann::json PoseJson(const Pose3& T) {
  return {T.t.x(), T.t.y(), T.t.z(), T.q.x(), T.q.y(), T.q.z(), T.q.w()};
}

// Subcommands of `chorus vision` (cmd_vision_pr.cpp, cmd_vision_verify.cpp): each adds its
// options to `sub` and returns the function that runs it.
std::function<int()> SetupPr(CLI::App& sub);
std::function<int()> SetupVerify(CLI::App& sub);

}  // namespace chorus::app::vision_cmd
