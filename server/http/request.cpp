#include "request.h"

namespace semmap::server {

std::string field(const httplib::Request& req, const char* name) {
  return req.has_file(name) ? req.get_file_value(name).content : std::string();
}

std::string param(const httplib::Request& req, const char* name) {
  return req.has_param(name) ? req.get_param_value(name) : std::string();
}

Status needMultipart(const httplib::Request& req, const std::string& what) {
  if (!req.is_multipart_form_data()) return makeError(ErrorCode::kUnsupported, what);
  return uniqueParts(req);
}

Status uniqueParts(const httplib::Request& req) {
  for (auto it = req.files.begin(); it != req.files.end(); it = req.files.upper_bound(it->first)) {
    if (req.files.count(it->first) > 1) {
      return makeError(ErrorCode::kInvalidArgument, "the part \"" + it->first + "\" is given " +
                                                        std::to_string(req.files.count(it->first)) +
                                                        " times");
    }
  }
  if (req.files.count("color") > 0 && req.files.count("colour") > 0) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the parts \"color\" and \"colour\" are one part: give one of them");
  }
  return {};
}

Result<proto::json> jsonBody(const httplib::Request& req) {
  if (req.get_header_value("Content-Type").rfind("application/json", 0) != 0) {
    return makeError(ErrorCode::kUnsupported, "the body must be application/json");
  }
  proto::json j = proto::parseRequestJson(req.body);
  if (j.is_discarded()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the body is not valid JSON (or nested deeper than 64 levels)");
  }
  return j;
}

Result<std::uint32_t> parseCount(const std::string& text, const std::string& name) {
  if (text.empty() || text.size() > 10 ||
      text.find_first_not_of("0123456789") != std::string::npos ||
      std::stoull(text) > 0xFFFFFFFFull) {
    return makeError(ErrorCode::kInvalidArgument, name + " must be a non-negative integer");
  }
  return static_cast<std::uint32_t>(std::stoull(text));
}

Result<float> parseFraction(const std::string& text, const std::string& name) {
  if (text.empty()) return 0.0f;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !(v >= 0.0 && v <= 1.0)) {
    return makeError(ErrorCode::kInvalidArgument, name + " must be a number in [0, 1]");
  }
  return static_cast<float>(v);
}

Result<std::optional<Eigen::Vector3f>> optionalPoint(const httplib::Request& req,
                                                     const char* name) {
  if (!req.has_param(name)) return std::optional<Eigen::Vector3f>();
  auto p = proto::parsePoint(req.get_param_value(name), name);
  if (!p.ok()) return p.error();
  return std::optional<Eigen::Vector3f>(*p);
}

Result<std::optional<Aabb>> optionalBox(const httplib::Request& req) {
  if (!req.has_param("box")) return std::optional<Aabb>();
  auto b = proto::parseBox(req.get_param_value("box"), "box");
  if (!b.ok()) return b.error();
  return std::optional<Aabb>(*b);
}

void send(httplib::Response& res, const Status& s) {
  if (!s.ok()) return sendError(res, s.error());
  res.status = 204;
}

}  // namespace semmap::server
