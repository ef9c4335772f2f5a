#pragma once
// A replica's forwarding of a request to the replica that serves its session (README, "Running
// a fleet"): the same method, target, headers and body, the answer passed back as it came. An
// event stream is passed on as it arrives.

#include <functional>
#include <memory>
#include <string>

#include "request.h"

namespace semmap::server {

/// The header a forwarded request carries: the id of the replica that sent it on. A request
/// that has it is never sent on again.
inline constexpr const char* kForwardedBy = "X-Semmap-Forwarded-By";

/// What forwarding needs of the replica that does it.
struct Forwarding {
  std::string replica_id;
  std::shared_ptr<StreamBudget> budget;  ///< forwarded event streams count against it
  std::function<bool()> stopping;        ///< true once the server stops: streams end
};

/// Sends `req` to the replica at `url` and answers with its answer; 503 with Retry-After when
/// that replica cannot be reached.
void forward(const httplib::Request& req, httplib::Response& res, const std::string& url,
             const Forwarding& how);

/// The body of GET `path` at the replica `url` as a forwarded request, or an error.
Result<std::string> forwardedGet(const std::string& url, const std::string& path,
                                 const httplib::Request& req, const std::string& replica_id);

}  // namespace semmap::server
