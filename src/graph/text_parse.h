#pragma once
// Private helpers for line-oriented text formats (g2o, TORO, CSV, TUM): splitting a line into
// fields and parsing numbers with errors that name the file, line and field.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "chorus/common/status.h"

namespace chorus::text {

// Splits on any of `separators`, dropping empty fields when `skip_empty`.
std::vector<std::string_view> Split(std::string_view line, std::string_view separators,
                                    bool skip_empty = true);
std::string_view Trim(std::string_view s);

// A field for an error message: quoted, at most 40 bytes, bytes outside printable ASCII as \xNN
// (so binary garbage cannot garble a terminal or a log).
std::string Quote(std::string_view field);

// Where a line came from, for error messages: "file.g2o:12".
struct Location {
  const std::string* source;
  size_t line;
  std::string ToString() const { return *source + ":" + std::to_string(line); }
  Status Error(const std::string& what) const { return ParseError(ToString() + ": " + what); }
};

// Parses a finite double (NaN and infinity are rejected) / an unsigned or signed integer.
Status ParseDouble(std::string_view field, const Location& where, const char* name, double* out);
Status ParseUint64(std::string_view field, const Location& where, const char* name, uint64_t* out);
Status ParseInt64(std::string_view field, const Location& where, const char* name, int64_t* out);
// An id that must not exceed `max` (absurd ids are errors, not huge allocations or wrapped keys).
Status ParseBoundedId(std::string_view field, const Location& where, const char* name, uint64_t max,
                      uint64_t* out);

// Parses fields[begin, begin+n) as doubles into out[0..n).
Status ParseDoubles(const std::vector<std::string_view>& fields, size_t begin, size_t n,
                    const Location& where, const char* name, double* out);

}  // namespace chorus::text
