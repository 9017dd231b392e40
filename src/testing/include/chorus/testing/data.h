#pragma once
// Test helpers: locating ../shared/data (tests skip with a message when it is absent) and
// temporary directories.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace chorus::testing {

// The shared data folder: $CHORUS_DATA_DIR if set, else the path configured at build time.
std::filesystem::path DataDir();

// DataDir()/relative.
std::filesystem::path DataPath(const std::string& relative);

// A fresh empty directory under the system temp dir, unique per call.
std::filesystem::path MakeTempDir(const std::string& prefix);

// Directory holding the built `chorus` binary.
std::filesystem::path BinDir();

}  // namespace chorus::testing

// Skip the current test (with a message) when a shared data file is missing.
#define CHORUS_REQUIRE_DATA(relative)                                                     \
  do {                                                                                    \
    if (!std::filesystem::exists(::chorus::testing::DataPath(relative)))                  \
      GTEST_SKIP() << "shared data not found: " << ::chorus::testing::DataPath(relative) \
                   << " (set CHORUS_DATA_DIR)";                                           \
  } while (0)
