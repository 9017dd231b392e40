#pragma once
// The one logger of the libraries. Libraries never print to stdout; they log here (stderr by
// default) at a level the application chooses.

#include <spdlog/spdlog.h>

namespace chorus {

// The shared "chorus" logger (created on first use, writes to stderr).
spdlog::logger& Log();

// "trace", "debug", "info", "warn", "error", "off". Returns false for an unknown name.
bool SetLogLevel(const std::string& level);

}  // namespace chorus
