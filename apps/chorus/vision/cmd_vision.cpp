// `chorus vision pr|verify`: place-recognition precision/recall and two-frame verification.
#include "command.h"
#include "vision_common.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  sub.require_subcommand(1);
  CLI::App* pr = sub.add_subcommand(
      "pr",
      "Precision/recall of place recognition on an image sequence with a ground-truth matrix");
  CLI::App* verify = sub.add_subcommand(
      "verify", "Relative pose between two stereo or RGB-D frames (geometric verification)");
  auto run_pr = vision_cmd::SetupPr(*pr);
  auto run_verify = vision_cmd::SetupVerify(*verify);
  return [pr, run_pr, run_verify]() -> int { return pr->parsed() ? run_pr() : run_verify(); };
}

CHORUS_REGISTER_COMMAND(kVision, "vision", "Place recognition and geometric verification tools",
                        Setup);

}  // namespace
}  // namespace chorus::app
