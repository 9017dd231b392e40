#include "chorus/testing/data.h"

#include <atomic>
#include <cstdlib>
#include <unistd.h>

namespace chorus::testing {

std::filesystem::path DataDir() {
  if (const char* env = std::getenv("CHORUS_DATA_DIR"); env && *env) return env;
#ifdef CHORUS_DATA_DIR
  return CHORUS_DATA_DIR;
#else
  return "../shared/data";
#endif
}

std::filesystem::path DataPath(const std::string& relative) { return DataDir() / relative; }

std::filesystem::path MakeTempDir(const std::string& prefix) {
  static std::atomic<int> counter{0};
  auto dir = std::filesystem::temp_directory_path() /
             (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path BinDir() {
  if (const char* env = std::getenv("CHORUS_BIN_DIR"); env && *env) return env;
#ifdef CHORUS_BIN_DIR
  return CHORUS_BIN_DIR;
#else
  return "build/bin";
#endif
}

}  // namespace chorus::testing
