#include "semmap/proto/error.h"

namespace semmap::proto {

json toJson(const ErrorBody& e) {
  json body = {{"code", e.code}, {"message", e.message}};
  if (e.phrase) body["phrase"] = toJson(*e.phrase);
  return {{"error", body}};
}

Status fromJson(const json& j, ErrorBody& out) {
  if (!j.is_object() || !j.contains("error") || !j["error"].is_object()) {
    return makeError(ErrorCode::kInvalidArgument, "not an error body");
  }
  const json& e = j["error"];
  out.code = e.contains("code") && e["code"].is_string() ? e["code"].get<std::string>() : "";
  out.message =
      e.contains("message") && e["message"].is_string() ? e["message"].get<std::string>() : "";
  out.phrase.reset();
  if (e.contains("phrase")) {
    PhraseProblem p;
    if (fromJson(e["phrase"], p).ok()) out.phrase = std::move(p);
  }
  return {};
}

ErrorBody errorBody(const Error& e) { return {errorCodeName(e.code), e.message, std::nullopt}; }

}  // namespace semmap::proto
