#pragma once
// Child processes of `chorus run` / `chorus sweep`: fork/exec of this same binary with its
// output in a log file, signals, reaping, and free loopback UDP ports.

#include <sys/types.h>

#include <string>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::app {

// This binary (/proc/self/exe).
Result<std::string> SelfExecutable();
// Starts `argv` (argv[0] = the executable path) with stdout and stderr appended to `log_path`.
Result<pid_t> Spawn(const std::vector<std::string>& argv, const std::string& log_path);
// Runs `argv` to the end; an error names the command, its exit status and the log file.
Status RunToEnd(const std::vector<std::string>& argv, const std::string& log_path);

struct ExitInfo {
  bool exited = false;   // the process is gone
  int exit_code = -1;    // when it exited normally
  int signal = 0;        // when a signal ended it
  std::string ToString() const;  // "exit 0", "signal 9"
};
// Non-blocking: whether `pid` ended (then it is reaped).
ExitInfo PollChild(pid_t pid);
// Sends SIGTERM, waits up to grace_s, then SIGKILL; returns how it ended.
ExitInfo StopChild(pid_t pid, double grace_s);

// `count` distinct UDP ports on 127.0.0.1 that were free a moment ago.
Result<std::vector<int>> FreeUdpPorts(int count);

// Wall-clock time (CLOCK_REALTIME) in seconds.
double UnixNowS();
void SleepS(double s);

}  // namespace chorus::app
