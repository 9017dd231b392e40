#pragma once
// Status and Result<T>: the error channel for bad data from files and the network.
// Broken internal invariants use CHORUS_CHECK instead (see check.h).

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace chorus {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // bad options or arguments
  kParseError,       // malformed file or message contents
  kNotFound,         // missing file, id or peer
  kIoError,          // the operating system refused (open, read, write)
  kFailedPrecondition,
  kOutOfRange,
  kUnavailable,  // a peer or resource is not reachable now
  kInternal,
};

const char* ToString(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "ParseError: file.g2o:12: expected 7 numbers"
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status ParseError(std::string m) { return {StatusCode::kParseError, std::move(m)}; }
inline Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status IoError(std::string m) { return {StatusCode::kIoError, std::move(m)}; }
inline Status FailedPrecondition(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status Unavailable(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status InternalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// A value or an error. Accessing value() of an error is an internal invariant violation.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {}  // NOLINT: implicit by design

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  T& value() & { return Checked(); }
  const T& value() const& { return const_cast<Result*>(this)->Checked(); }
  T&& value() && { return std::move(Checked()); }
  T* operator->() { return &Checked(); }
  const T* operator->() const { return &const_cast<Result*>(this)->Checked(); }
  T& operator*() & { return Checked(); }
  const T& operator*() const& { return const_cast<Result*>(this)->Checked(); }

 private:
  T& Checked();
  std::optional<T> value_;
  Status status_;
};

[[noreturn]] void FailCheck(const char* file, int line, const char* expr, const std::string& msg);

template <typename T>
T& Result<T>::Checked() {
  if (!value_) FailCheck(__FILE__, __LINE__, "Result::ok()", status_.ToString());
  return *value_;
}

}  // namespace chorus

// Propagate an error Status from an expression returning Status.
#define CHORUS_RETURN_IF_ERROR(expr)          \
  do {                                        \
    ::chorus::Status _chorus_st = (expr);     \
    if (!_chorus_st.ok()) return _chorus_st;  \
  } while (0)

#define CHORUS_CONCAT_INNER(a, b) a##b
#define CHORUS_CONCAT(a, b) CHORUS_CONCAT_INNER(a, b)
// Assign the value of a Result<T> expression to lhs, or return its error Status.
#define CHORUS_ASSIGN_OR_RETURN(lhs, expr)                         \
  auto CHORUS_CONCAT(_chorus_res_, __LINE__) = (expr);             \
  if (!CHORUS_CONCAT(_chorus_res_, __LINE__).ok())                 \
    return CHORUS_CONCAT(_chorus_res_, __LINE__).status();         \
  lhs = std::move(CHORUS_CONCAT(_chorus_res_, __LINE__)).value()
