#include "chorus/comms/auth.h"

#include <sodium.h>
#include <sys/stat.h>

#include <cctype>
#include <fstream>
#include <mutex>
#include <sstream>

namespace chorus::comms {

bool InitSodium() {
  static const bool ok = sodium_init() >= 0;
  return ok;
}

std::string ToHex(std::span<const uint8_t> bytes) {
  static const char* kDigits = "0123456789abcdef";
  std::string s;
  s.reserve(bytes.size() * 2);
  for (uint8_t b : bytes) {
    s.push_back(kDigits[b >> 4]);
    s.push_back(kDigits[b & 15]);
  }
  return s;
}

Result<TeamKey> LoadTeamKey(const std::string& path) {
  std::ifstream in(path);
  if (!in) return IoError("team key file " + path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  std::string hex;
  for (char c : text) {
    if (std::isspace(static_cast<unsigned char>(c))) continue;
    hex.push_back(c);
  }
  if (hex.size() != 2 * kTeamKeyBytes) {
    return ParseError("team key file " + path + ": expected " + std::to_string(2 * kTeamKeyBytes) +
                      " hex characters, found " + std::to_string(hex.size()) +
                      " non-space characters");
  }
  TeamKey key;
  for (size_t i = 0; i < kTeamKeyBytes; ++i) {
    auto nibble = [](char c) -> int {
      if (c >= '0' && c <= '9') return c - '0';
      if (c >= 'a' && c <= 'f') return c - 'a' + 10;
      if (c >= 'A' && c <= 'F') return c - 'A' + 10;
      return -1;
    };
    const int hi = nibble(hex[2 * i]), lo = nibble(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) {
      return ParseError("team key file " + path + ": character " + std::to_string(2 * i) +
                        " is not hexadecimal");
    }
    key.bytes[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  return key;
}

Status WriteNewTeamKey(const std::string& path) {
  if (!InitSodium()) return InternalError("libsodium failed to initialize");
  TeamKey key;
  randombytes_buf(key.bytes.data(), key.bytes.size());
  {
    std::ofstream out(path, std::ios::trunc);
    if (!out) return IoError("team key file " + path + ": cannot write");
    out << ToHex(key.bytes) << "\n";
    if (!out) return IoError("team key file " + path + ": write failed");
  }
  if (::chmod(path.c_str(), 0600) != 0) return IoError("team key file " + path + ": chmod failed");
  return Status::Ok();
}

TeamKey TeamKeyFromPassphrase(const std::string& passphrase) {
  InitSodium();
  TeamKey key;
  crypto_generichash(key.bytes.data(), key.bytes.size(),
                     reinterpret_cast<const unsigned char*>(passphrase.data()), passphrase.size(),
                     nullptr, 0);
  return key;
}

}  // namespace chorus::comms
