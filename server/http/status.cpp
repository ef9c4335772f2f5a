#include "status.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "semmap/proto/error.h"

#include <httplib.h>

namespace semmap::server {

int httpStatus(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kOutOfRange:
      return 400;
    case ErrorCode::kUnauthorized:
      return 401;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kConflict:
      return 409;
    case ErrorCode::kTooLarge:
      return 413;
    case ErrorCode::kUnprocessable:
      return 422;
    case ErrorCode::kUnsupported:
      return 415;
    case ErrorCode::kUnavailable:
      return 503;
    case ErrorCode::kIo:
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}

void sendError(httplib::Response& res, const Error& error,
               const std::optional<proto::PhraseProblem>& phrase) {
  res.status = httpStatus(error.code);
  proto::ErrorBody body = proto::errorBody(error);
  body.phrase = phrase;
  res.set_content(proto::dumpSafe(proto::toJson(body)), "application/json");
  if (res.status == 503) res.set_header("Retry-After", "1");
}

}  // namespace semmap::server
