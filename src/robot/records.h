#pragma once
// Payload encoding of the store's records (private to the store).

#include "bytes.h"
#include "chorus/robot/store.h"

namespace chorus::robot {

void EncodeMeasurement(const Measurement& m, ByteWriter* w);
bool DecodeMeasurement(ByteReader* r, Measurement* m);

std::vector<uint8_t> EncodeRecord(const KeyframeRecord& rec);
std::vector<uint8_t> EncodeRecord(const OdometryRecord& rec);
std::vector<uint8_t> EncodeRecord(const LoopClosureRecord& rec);
std::vector<uint8_t> EncodeAck(uint64_t id);
std::vector<uint8_t> EncodeRecord(const CheckpointRecord& rec);
std::vector<uint8_t> EncodeRecord(const PeerDataRecord& rec);

// Each fills `why` and returns false on malformed contents.
bool DecodeRecord(const uint8_t* p, size_t n, KeyframeRecord* rec, std::string* why);
bool DecodeRecord(const uint8_t* p, size_t n, OdometryRecord* rec, std::string* why);
bool DecodeRecord(const uint8_t* p, size_t n, LoopClosureRecord* rec, std::string* why);
bool DecodeAck(const uint8_t* p, size_t n, uint64_t* id, std::string* why);
bool DecodeRecord(const uint8_t* p, size_t n, CheckpointRecord* rec, std::string* why);
bool DecodeRecord(const uint8_t* p, size_t n, PeerDataRecord* rec, std::string* why);

}  // namespace chorus::robot
