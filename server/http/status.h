#pragma once
// The one place where an error becomes an HTTP status and an error body.

#include <optional>

#include "semmap/core/result.h"
#include "semmap/proto/language.h"

namespace httplib {
struct Response;
}  // namespace httplib

namespace semmap::server {

/// The HTTP status of an error code.
int httpStatus(ErrorCode code);

/// Answers `error` with its status and {"error": {"code", "message"}} (and "phrase", what the
/// error says about a phrase's words, when given); a 503 says when to try again (Retry-After).
void sendError(httplib::Response& res, const Error& error,
               const std::optional<proto::PhraseProblem>& phrase = std::nullopt);

}  // namespace semmap::server
