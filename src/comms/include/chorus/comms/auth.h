#pragma once
// Team key and authenticated frames. Every frame between two robots carries an HMAC-SHA-512-256
// (libsodium crypto_auth) under the team key over its header and body, and a per-link counter
// checked against a sliding replay window; frames from older process incarnations of the sender,
// or addressed to another robot or to an older incarnation of the receiver, are rejected.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::comms {

constexpr size_t kTeamKeyBytes = 32;

struct TeamKey {
  std::array<uint8_t, kTeamKeyBytes> bytes{};
};

// Reads a key file: 64 hexadecimal characters (surrounding whitespace allowed). Errors name
// the file and what is wrong.
Result<TeamKey> LoadTeamKey(const std::string& path);
// Writes a fresh random key (libsodium randombytes) as hex, mode 0600.
Status WriteNewTeamKey(const std::string& path);
// A key derived from a passphrase (BLAKE2b), for tests and demos only.
TeamKey TeamKeyFromPassphrase(const std::string& passphrase);
std::string ToHex(std::span<const uint8_t> bytes);

// Initializes libsodium once (thread-safe); false if it cannot start.
bool InitSodium();

}  // namespace chorus::comms
