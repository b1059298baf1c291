// Status and StatusOr<T>: errors as values, shared by every layer.
//
// The codes are abseil's canonical ones (a subset: the ones a3p has a use for). Choose the most
// specific: kInvalidArgument for a malformed input whatever the state of the system,
// kFailedPrecondition when the input is fine but the system is not in a state to take it,
// kNotFound / kAlreadyExists for ids, kUnavailable for a transient failure worth retrying,
// kDataLoss / kInternal for bugs and corruption. An OK status carries no message.
//
// Thread safety: values; safe to copy and read from several threads.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace a3p {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,
  kNotFound,
  kAlreadyExists,
  kFailedPrecondition,
  kOutOfRange,
  kResourceExhausted,
  kUnavailable,
  kDeadlineExceeded,
  kDataLoss,
  kInternal,
  kUnimplemented,
  kUnauthenticated,
  kPermissionDenied,
};

// The canonical lower-case name of a code ("invalid_argument"), as used on the wire.
constexpr std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  std::string ToString() const;

  friend bool operator==(const Status&, const Status&) = default;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status OkStatus() { return Status(); }
inline Status InvalidArgumentError(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status NotFoundError(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status AlreadyExistsError(std::string m) {
  return {StatusCode::kAlreadyExists, std::move(m)};
}
inline Status FailedPreconditionError(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status OutOfRangeError(std::string m) { return {StatusCode::kOutOfRange, std::move(m)}; }
inline Status ResourceExhaustedError(std::string m) {
  return {StatusCode::kResourceExhausted, std::move(m)};
}
inline Status UnavailableError(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status DeadlineExceededError(std::string m) {
  return {StatusCode::kDeadlineExceeded, std::move(m)};
}
inline Status DataLossError(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status InternalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }
inline Status UnimplementedError(std::string m) {
  return {StatusCode::kUnimplemented, std::move(m)};
}
inline Status UnauthenticatedError(std::string m) {
  return {StatusCode::kUnauthenticated, std::move(m)};
}
inline Status PermissionDeniedError(std::string m) {
  return {StatusCode::kPermissionDenied, std::move(m)};
}

// A value or the error that prevented it. REQUIRES for value(): ok().
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design, like absl::StatusOr
  StatusOr(Status status) : v_(std::move(status)) {}  // NOLINT; REQUIRES: !status.ok()

  bool ok() const { return std::holds_alternative<T>(v_); }
  Status status() const { return ok() ? Status() : std::get<Status>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T& value() & { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<T, Status> v_;
};

// The wire names of the codes, in one table (StatusCodeName and its inverse read it).
inline constexpr std::pair<StatusCode, std::string_view> kStatusCodeNames[] = {
    {StatusCode::kOk, "ok"},
    {StatusCode::kInvalidArgument, "invalid_argument"},
    {StatusCode::kNotFound, "not_found"},
    {StatusCode::kAlreadyExists, "already_exists"},
    {StatusCode::kFailedPrecondition, "failed_precondition"},
    {StatusCode::kOutOfRange, "out_of_range"},
    {StatusCode::kResourceExhausted, "resource_exhausted"},
    {StatusCode::kUnavailable, "unavailable"},
    {StatusCode::kDeadlineExceeded, "deadline_exceeded"},
    {StatusCode::kDataLoss, "data_loss"},
    {StatusCode::kInternal, "internal"},
    {StatusCode::kUnimplemented, "unimplemented"},
    {StatusCode::kUnauthenticated, "unauthenticated"},
    {StatusCode::kPermissionDenied, "permission_denied"},
};

constexpr std::string_view StatusCodeName(StatusCode code) {
  for (const auto& [c, name] : kStatusCodeNames) {
    if (c == code) return name;
  }
  return "unknown";
}

// The code of a wire name; nullopt for a name this build does not know.
constexpr std::optional<StatusCode> StatusCodeFromName(std::string_view name) {
  for (const auto& [c, n] : kStatusCodeNames) {
    if (n == name) return c;
  }
  return std::nullopt;
}

inline std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(StatusCodeName(code_)) + ": " + message_;
}

}  // namespace a3p

// RETURN_IF_ERROR(expr): returns the Status of `expr` (a Status or StatusOr) when it is not OK.
#define A3P_STATUS_CONCAT_INNER_(a, b) a##b
#define A3P_STATUS_CONCAT_(a, b) A3P_STATUS_CONCAT_INNER_(a, b)
#define RETURN_IF_ERROR(expr)                                                     \
  do {                                                                            \
    if (const ::a3p::Status a3p_status_ = ::a3p::internal_status::AsStatus(expr); \
        !a3p_status_.ok())                                                        \
      return a3p_status_;                                                         \
  } while (false)

// ASSIGN_OR_RETURN(lhs, expr): `lhs = value of expr` (a StatusOr), or returns its error.
// `lhs` may declare a variable: ASSIGN_OR_RETURN(auto rows, store.Tasks());
#define ASSIGN_OR_RETURN(lhs, expr) \
  A3P_ASSIGN_OR_RETURN_IMPL_(A3P_STATUS_CONCAT_(a3p_statusor_, __LINE__), lhs, expr)
#define A3P_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()

namespace a3p::internal_status {
inline const Status& AsStatus(const Status& s) { return s; }
template <typename T>
Status AsStatus(const StatusOr<T>& s) {
  return s.status();
}
}  // namespace a3p::internal_status
