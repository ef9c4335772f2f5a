#pragma once
// The error body of every 4xx and 5xx answer: {"error": {"code": ..., "message": ...}}, and
// for a phrase, what was wrong with it ({"error": {..., "phrase": {...}}}).

#include <optional>
#include <string>

#include "semmap/proto/json.h"
#include "semmap/proto/language.h"

namespace semmap::proto {

struct ErrorBody {
  std::string code;  ///< errorCodeName() of the server's ErrorCode, e.g. "not_found"
  std::string message;
  std::optional<PhraseProblem> phrase;  ///< errors of GET .../query and goal?q=
};

json toJson(const ErrorBody& e);
/// Fails when the body is not of this shape.
Status fromJson(const json& j, ErrorBody& out);
/// The body of an Error.
ErrorBody errorBody(const Error& e);

}  // namespace semmap::proto
