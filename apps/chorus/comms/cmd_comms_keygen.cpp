// `chorus comms-keygen -o team.key`: writes a fresh random team key (64 hex characters, 0600).
#include <iostream>

#include "chorus/comms/auth.h"
#include "command.h"

namespace chorus::app {
namespace {

std::function<int()> Setup(CLI::App& sub) {
  auto path = std::make_shared<std::string>();
  sub.add_option("-o,--output", *path, "key file to write")->required();
  return [path]() -> int {
    if (Status st = comms::WriteNewTeamKey(*path); !st.ok()) return Fail("comms-keygen", st.ToString());
    std::cout << "wrote team key " << *path << std::endl;
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kCommsKeygen, "comms-keygen", "Write a random team key for comms authentication", Setup);

}  // namespace
}  // namespace chorus::app
