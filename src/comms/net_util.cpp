#include "chorus/comms/net_util.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace chorus::comms {

Result<std::vector<uint16_t>> PickFreeUdpPorts(int n, const std::string& address) {
  std::vector<int> fds;
  std::vector<uint16_t> ports;
  Status error = Status::Ok();
  for (int i = 0; i < n && error.ok(); ++i) {
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) {
      error = IoError("socket() failed");
      break;
    }
    fds.push_back(fd);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = 0;
    if (::inet_pton(AF_INET, address.c_str(), &a.sin_addr) != 1) {
      error = InvalidArgument("not an IPv4 address: " + address);
      break;
    }
    socklen_t len = sizeof(a);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
      error = IoError("cannot bind a UDP port on " + address);
      break;
    }
    ports.push_back(ntohs(a.sin_port));
  }
  for (int fd : fds) ::close(fd);
  if (!error.ok()) return error;
  return ports;
}

}  // namespace chorus::comms
