#include "comms/capture.h"

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

namespace chorus::app::comms_bench {

bool LoopbackCapture::Start(const std::set<uint16_t>& ports, std::string* why) {
  ports_ = ports;
  fd_ = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_IP));
  if (fd_ < 0) {
    *why = std::string("AF_PACKET socket: ") + std::strerror(errno);
    return false;
  }
  sockaddr_ll sll{};
  sll.sll_family = AF_PACKET;
  sll.sll_protocol = htons(ETH_P_IP);
  sll.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
  if (sll.sll_ifindex == 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof(sll)) != 0) {
    *why = std::string("bind to lo: ") + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  int size = 32 << 20;
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof(size));
  thread_ = std::thread([this] { Run(); });
  return true;
}

void LoopbackCapture::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::map<uint16_t, LoopbackCapture::Count> LoopbackCapture::counts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counts_;
}

void LoopbackCapture::Run() {
  std::vector<uint8_t> buf(70000);
  while (!stop_) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    sockaddr_ll from{};
    socklen_t len = sizeof(from);
    const ssize_t n = ::recvfrom(fd_, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n <= 0) continue;
    // Bound to ETH_P_IP (not ETH_P_ALL), the socket sees each loopback datagram once, on its
    // way in (PACKET_HOST); outgoing copies only go to ETH_P_ALL taps.
    if (from.sll_pkttype != PACKET_HOST) continue;
    const size_t eth = 14;
    if (static_cast<size_t>(n) < eth + 20 + 8) continue;
    const uint8_t* ip = buf.data() + eth;
    if ((ip[0] >> 4) != 4 || ip[9] != 17) continue;  // IPv4 UDP
    const size_t ihl = (ip[0] & 15) * 4u;
    if (static_cast<size_t>(n) < eth + ihl + 8) continue;
    const uint8_t* udp = ip + ihl;
    const uint16_t sport = static_cast<uint16_t>((udp[0] << 8) | udp[1]);
    const uint16_t ulen = static_cast<uint16_t>((udp[4] << 8) | udp[5]);
    if (!ports_.count(sport) || ulen < 8) continue;
    std::lock_guard<std::mutex> lock(mu_);
    Count& c = counts_[sport];
    c.bytes += ulen - 8u;
    ++c.datagrams;
  }
}

}  // namespace chorus::app::comms_bench
