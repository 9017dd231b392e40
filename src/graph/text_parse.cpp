#include "text_parse.h"

#include <charconv>
#include <cmath>

namespace chorus::text {

std::vector<std::string_view> Split(std::string_view line, std::string_view separators,
                                    bool skip_empty) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (start <= line.size()) {
    size_t end = line.find_first_of(separators, start);
    if (end == std::string_view::npos) end = line.size();
    std::string_view field = line.substr(start, end - start);
    if (!skip_empty || !field.empty()) out.push_back(field);
    start = end + 1;
  }
  return out;
}

std::string_view Trim(std::string_view s) {
  const char* ws = " \t\r\n";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  const size_t e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

std::string Quote(std::string_view f) {
  static const char* kHex = "0123456789abcdef";
  std::string s = "'";
  for (unsigned char c : f.substr(0, 40)) {
    if (c >= 0x20 && c < 0x7f) {
      s += static_cast<char>(c);
    } else {
      s += "\\x";
      s += kHex[c >> 4];
      s += kHex[c & 15];
    }
  }
  s += '\'';
  if (f.size() > 40) s += "...";
  return s;
}

Status ParseDouble(std::string_view field, const Location& where, const char* name, double* out) {
  field = Trim(field);
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), *out);
  if (ec != std::errc() || ptr != field.data() + field.size() || field.empty())
    return where.Error(std::string("field ") + name + ": expected a number, got " + Quote(field));
  if (!std::isfinite(*out))
    return where.Error(std::string("field ") + name + " is not finite (" + Quote(field) + ")");
  return Status::Ok();
}

Status ParseUint64(std::string_view field, const Location& where, const char* name, uint64_t* out) {
  field = Trim(field);
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), *out);
  if (ec != std::errc() || ptr != field.data() + field.size() || field.empty())
    return where.Error(std::string("field ") + name + ": expected a non-negative integer, got " +
                       Quote(field));
  return Status::Ok();
}

Status ParseInt64(std::string_view field, const Location& where, const char* name, int64_t* out) {
  field = Trim(field);
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), *out);
  if (ec != std::errc() || ptr != field.data() + field.size() || field.empty())
    return where.Error(std::string("field ") + name + ": expected an integer, got " + Quote(field));
  return Status::Ok();
}

Status ParseBoundedId(std::string_view field, const Location& where, const char* name, uint64_t max,
                      uint64_t* out) {
  CHORUS_RETURN_IF_ERROR(ParseUint64(field, where, name, out));
  if (*out > max)
    return where.Error(std::string("field ") + name + " = " + std::to_string(*out) +
                       " is larger than the largest accepted id " + std::to_string(max));
  return Status::Ok();
}

Status ParseDoubles(const std::vector<std::string_view>& fields, size_t begin, size_t n,
                    const Location& where, const char* name, double* out) {
  if (fields.size() < begin + n)
    return where.Error("expected " + std::to_string(begin + n) + " fields, got " +
                       std::to_string(fields.size()) + " (truncated line?)");
  for (size_t i = 0; i < n; ++i) {
    const std::string label = std::string(name) + "[" + std::to_string(i) + "]";
    CHORUS_RETURN_IF_ERROR(ParseDouble(fields[begin + i], where, label.c_str(), &out[i]));
  }
  return Status::Ok();
}

}  // namespace chorus::text
