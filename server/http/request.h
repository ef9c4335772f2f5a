#pragma once
// What the route files share: the route type, reading a request's parts and parameters, and
// sending an answer. Include after Eigen-using headers: httplib.h pulls in <resolv.h>, whose
// `_res` macro breaks Eigen's headers.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "app/phrase_failure.h"
#include "semmap/mapping/map_io.h"
#include "semmap/mapping/objects.h"
#include "semmap/proto/json.h"
#include "semmap/proto/segment.h"
#include "status.h"

#include <httplib.h>

namespace semmap::server {

class Service;

using Params = std::map<std::string, std::string>;
using Handler = std::function<void(const httplib::Request&, httplib::Response&, const Params&)>;

struct Route {
  const char* method;
  const char* path;  ///< OpenAPI template: {name} is one path segment
  Handler handler;
};

/// The event streams open at once, and how many may be.
struct StreamBudget {
  std::atomic<int> open{0};
  int max = 0;
};

/// The routes of each resource (routes_*.cpp); `svc` is null when only the table is wanted.
std::vector<Route> serviceRoutes(Service* svc);
std::vector<Route> sessionRoutes(Service* svc);
std::vector<Route> frameRoutes(Service* svc);
std::vector<Route> mapRoutes(Service* svc);
std::vector<Route> queryRoutes(Service* svc);
std::vector<Route> regionRoutes(Service* svc);
std::vector<Route> eventRoutes(Service* svc, std::shared_ptr<StreamBudget> budget);

/// A multipart part's bytes, or empty.
std::string field(const httplib::Request& req, const char* name);
/// A query parameter, or empty.
std::string param(const httplib::Request& req, const char* name);
/// Fails with kUnsupported when the request is not multipart/form-data (`what` says what is),
/// and as uniqueParts() does.
Status needMultipart(const httplib::Request& req, const std::string& what);
/// Fails when a multipart part is given twice, or under both of its names (color and colour):
/// which one counts would be a guess.
Status uniqueParts(const httplib::Request& req);
/// The JSON body of a request: kUnsupported unless application/json, kInvalidArgument unless it
/// parses (64 levels at most).
Result<proto::json> jsonBody(const httplib::Request& req);
/// The JSON body of a request as wire form T, or the error.
template <typename T>
Result<T> bodyAs(const httplib::Request& req) {
  auto j = jsonBody(req);
  if (!j.ok()) return j.error();
  T out;
  if (Status st = proto::fromJson(*j, out); !st.ok()) return st.error();
  return out;
}
/// A non-negative 32-bit integer.
Result<std::uint32_t> parseCount(const std::string& text, const std::string& name);
/// A number in [0, 1]; empty is 0.
Result<float> parseFraction(const std::string& text, const std::string& name);
Result<std::optional<Eigen::Vector3f>> optionalPoint(const httplib::Request& req, const char* name);
Result<std::optional<Aabb>> optionalBox(const httplib::Request& req);

/// 200 (or `status`) with the JSON of a wire form, or the error.
template <typename T>
void send(httplib::Response& res, const Result<T>& r, int status = 200) {
  if (!r.ok()) return sendError(res, r.error());
  res.status = status;
  res.set_content(proto::dumpSafe(proto::toJson(*r)), "application/json");
}
/// 200 with the JSON of a wire form, or the error with what it says about the phrase.
template <typename T>
void send(httplib::Response& res, const Result<T, PhraseFailure>& r) {
  if (!r.ok()) return sendError(res, r.error().error, r.error().problem);
  res.status = 200;
  res.set_content(proto::dumpSafe(proto::toJson(*r)), "application/json");
}
/// 204, or the error.
void send(httplib::Response& res, const Status& s);

}  // namespace semmap::server
