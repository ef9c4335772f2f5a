#pragma once
// The one place where an error becomes an HTTP status and an error body.

#include "semmap/core/result.h"

namespace httplib {
struct Response;
}  // namespace httplib

namespace semmap::server {

/// The HTTP status of an error code.
int httpStatus(ErrorCode code);

/// Answers `error` with its status and {"error": {"code", "message"}}; a 503 says when to try
/// again (Retry-After).
void sendError(httplib::Response& res, const Error& error);

}  // namespace semmap::server
