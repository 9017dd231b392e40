#include "chorus/vision/euroc.h"

#include <charconv>
#include <filesystem>
#include <fstream>
#include <map>

namespace chorus::vision {

namespace {

Result<std::map<int64_t, std::string>> ReadCameraCsv(const std::filesystem::path& cam_dir) {
  const std::filesystem::path csv = cam_dir / "data.csv";
  std::ifstream in(csv);
  if (!in) return NotFound(csv.string() + ": cannot open");
  std::map<int64_t, std::string> frames;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const size_t comma = line.find(',');
    if (comma == std::string::npos) {
      return ParseError(csv.string() + ":" + std::to_string(line_no) +
                        ": expected 'timestamp,file'");
    }
    int64_t t = 0;
    const auto res = std::from_chars(line.data(), line.data() + comma, t);
    if (res.ec != std::errc() || res.ptr != line.data() + comma || t < 0) {
      return ParseError(csv.string() + ":" + std::to_string(line_no) + ": bad timestamp");
    }
    std::string file = line.substr(comma + 1);
    while (!file.empty() && file.front() == ' ') file.erase(file.begin());
    if (file.empty() || file.find("..") != std::string::npos || file.front() == '/') {
      return ParseError(csv.string() + ":" + std::to_string(line_no) + ": bad file name");
    }
    if (!frames.emplace(t, (cam_dir / "data" / file).string()).second) {
      return ParseError(csv.string() + ":" + std::to_string(line_no) + ": repeated timestamp");
    }
  }
  return frames;
}

}  // namespace

Result<EurocStereo> ReadEurocStereo(const std::string& root) {
  std::filesystem::path mav0 = root;
  if (std::filesystem::exists(mav0 / "mav0")) mav0 /= "mav0";
  if (!std::filesystem::exists(mav0 / "cam0") || !std::filesystem::exists(mav0 / "cam1")) {
    return NotFound(root + ": no mav0/cam0 and mav0/cam1 (not an EuRoC folder)");
  }
  EurocStereo seq;
  CHORUS_ASSIGN_OR_RETURN(seq.left, ReadEurocCameraYaml((mav0 / "cam0" / "sensor.yaml").string()));
  CHORUS_ASSIGN_OR_RETURN(seq.right, ReadEurocCameraYaml((mav0 / "cam1" / "sensor.yaml").string()));
  CHORUS_ASSIGN_OR_RETURN(auto left, ReadCameraCsv(mav0 / "cam0"));
  CHORUS_ASSIGN_OR_RETURN(auto right, ReadCameraCsv(mav0 / "cam1"));
  for (const auto& [t, path] : left) {
    auto it = right.find(t);
    if (it != right.end()) seq.frames.push_back({t, path, it->second});
  }
  if (seq.frames.empty()) return NotFound(root + ": no stereo frames in cam0/cam1 data.csv");
  return seq;
}

}  // namespace chorus::vision
