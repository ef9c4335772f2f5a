#pragma once
// Result<T>: a value or an Error with a code and a message; recoverable failures in semmap
// come back this way, never as exceptions or aborts.

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace semmap {

/// What went wrong, coarse enough that one place can map it to an HTTP status.
enum class ErrorCode {
  kInvalidArgument,  ///< malformed or inconsistent input (HTTP 400)
  kNotFound,         ///< a named thing does not exist (HTTP 404)
  kOutOfRange,       ///< a value outside its allowed range (HTTP 400/413)
  kIo,               ///< a file or stream could not be read or written (HTTP 500)
  kUnsupported,      ///< a valid request the library cannot serve (HTTP 501/415)
  kInternal,         ///< a bug or an unexpected dependency failure (HTTP 500)
  kConflict,         ///< the request contradicts the current state, e.g. a taken name (409)
  kTooLarge,         ///< a body, image or list beyond a configured limit (HTTP 413)
  kUnavailable,      ///< overloaded or stopping; the same request may succeed later (HTTP 503)
  kUnprocessable,    ///< well-formed input the request cannot be answered from (HTTP 422)
};

/// Stable lower-case name of an error code, e.g. "invalid_argument".
const char* errorCodeName(ErrorCode code);

/// An error: its code and a message written for the user who sent the input.
struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

/// Either a T or an error (an Error unless E says otherwise: the client's errors also carry the
/// HTTP status).
template <typename T, typename E = Error>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(E error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const E& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, E> v_;
};

/// Success or an error, for operations without a value.
template <typename E>
class [[nodiscard]] BasicStatus {
 public:
  BasicStatus() = default;
  BasicStatus(E error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return !error_.has_value(); }
  explicit operator bool() const { return ok(); }
  const E& error() const { return *error_; }

 private:
  std::optional<E> error_;
};
using Status = BasicStatus<Error>;

/// Shorthand for building an Error.
inline Error makeError(ErrorCode code, std::string message) {
  return Error{code, std::move(message)};
}

}  // namespace semmap
