#include "forward.h"

#include <cctype>
#include <memory>
#include <string>

namespace semmap::server {

namespace {

bool sameName(const std::string& a, const char* b) {
  const std::size_t n = std::char_traits<char>::length(b);
  if (a.size() != n) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i]))) {
      return false;
    }
  }
  return true;
}

// Hop-by-hop headers, and those the client library sets from the body it sends.
bool passedOn(const std::string& name) {
  static const char* const kDropped[] = {
      "Host",         "Content-Length",  "Connection", "Keep-Alive",  "Transfer-Encoding",
      "Content-Type", "Accept-Encoding", kForwardedBy, "REMOTE_ADDR", "REMOTE_PORT",
      "LOCAL_ADDR",   "LOCAL_PORT"};
  for (const char* d : kDropped) {
    if (sameName(name, d)) return false;
  }
  return true;
}

httplib::Headers headersOf(const httplib::Request& req, const std::string& replica_id) {
  httplib::Headers out;
  for (const auto& [name, value] : req.headers) {
    if (passedOn(name)) out.emplace(name, value);
  }
  out.emplace(kForwardedBy, replica_id);
  return out;
}

std::unique_ptr<httplib::Client> clientOf(const std::string& url, int read_timeout_s) {
  auto c = std::make_unique<httplib::Client>(url);
  c->set_connection_timeout(2, 0);
  c->set_read_timeout(read_timeout_s, 0);
  c->set_write_timeout(30, 0);
  c->set_tcp_nodelay(true);
  return c;
}

Error unreachable(const std::string& url, httplib::Error e) {
  return makeError(ErrorCode::kUnavailable, "the replica serving this session (" + url +
                                                ") did not answer: " + httplib::to_string(e) +
                                                "; retry");
}

bool isEventStream(const httplib::Request& req) {
  const std::string suffix = "/events";
  return req.method == "GET" && req.path.size() > suffix.size() &&
         req.path.compare(req.path.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// An event stream, passed on as its bytes arrive, until either side closes or this server
// stops. It holds a thread of its own here too, so it counts against the stream budget.
void forwardStream(const httplib::Request& req, httplib::Response& res, const std::string& url,
                   const Forwarding& how) {
  if (how.budget->open.fetch_add(1) >= how.budget->max) {
    --how.budget->open;
    return sendError(res, makeError(ErrorCode::kUnavailable,
                                    "the server has " + std::to_string(how.budget->max) +
                                        " event streams open, its limit; retry later"));
  }
  struct Held {
    explicit Held(std::shared_ptr<StreamBudget> b) : budget(std::move(b)) {}
    ~Held() { --budget->open; }
    Held(const Held&) = delete;
    Held& operator=(const Held&) = delete;
    std::shared_ptr<StreamBudget> budget;
  };
  auto held = std::make_shared<Held>(how.budget);
  const httplib::Headers headers = headersOf(req, how.replica_id);
  // The owner's refusal of the session (gone, moving) is passed on as it was: asked first, since
  // a stream's status is sent before its first byte.
  const std::string session = req.path.substr(0, req.path.size() - std::string("/events").size());
  {
    auto c = clientOf(url, 10);
    auto r = c->Get(session.c_str(), headers);
    if (!r) return sendError(res, unreachable(url, r.error()));
    if (r->status != 200) {
      res.status = r->status;
      if (r->has_header("Retry-After"))
        res.set_header("Retry-After", r->get_header_value("Retry-After"));
      return res.set_content(r->body, "application/json");
    }
  }
  res.set_header("Cache-Control", "no-cache");
  const std::string target = req.target.empty() ? req.path : req.target;
  res.set_chunked_content_provider(
      "text/event-stream",
      [url, target, headers, held, stopping = how.stopping](std::size_t, httplib::DataSink& sink) {
        // Pings come every 10 s: a stream silent for 30 s is gone. A stopping server ends its
        // streams at the next bytes.
        auto c = clientOf(url, 30);
        c->Get(target, headers,
               [&](const char* data, std::size_t n) { return !stopping() && sink.write(data, n); });
        sink.done();
        return true;
      });
}

}  // namespace

void forward(const httplib::Request& req, httplib::Response& res, const std::string& url,
             const Forwarding& how) {
  if (isEventStream(req)) return forwardStream(req, res, url, how);
  const std::string& replica_id = how.replica_id;
  // A frame, an import or a localization may take a while; a query takes far less, and one to
  // an owner that accepts connections but does not answer (paused) fails within 30 s.
  auto c = clientOf(url, req.method == "POST" || req.method == "PUT" ? 300 : 30);
  const std::string target = req.target.empty() ? req.path : req.target;
  const httplib::Headers headers = headersOf(req, replica_id);
  const std::string type = req.get_header_value("Content-Type");
  // The HTTP layer parsed a multipart body into its parts; they go on as a multipart body of
  // the same parts.
  httplib::MultipartFormDataItems items;
  for (const auto& [name, part] : req.files) {
    items.push_back({part.name, part.content, part.filename, part.content_type});
  }
  const bool multipart = req.is_multipart_form_data();
  httplib::Result r = [&] {
    if (req.method == "GET") return c->Get(target, headers);
    if (req.method == "DELETE") return c->Delete(target, headers, req.body, type);
    if (req.method == "PUT") {
      return multipart ? c->Put(target, headers, items) : c->Put(target, headers, req.body, type);
    }
    return multipart ? c->Post(target, headers, items) : c->Post(target, headers, req.body, type);
  }();
  if (!r) return sendError(res, unreachable(url, r.error()));
  res.status = r->status;
  std::string answer_type = "application/json";
  for (const auto& [name, value] : r->headers) {
    if (sameName(name, "Content-Type")) {
      answer_type = value;
    } else if (passedOn(name)) {
      res.set_header(name.c_str(), value);
    }
  }
  res.set_content(r->body, answer_type.c_str());
}

Result<std::string> forwardedGet(const std::string& url, const std::string& path,
                                 const httplib::Request& req, const std::string& replica_id) {
  auto c = clientOf(url, 10);
  auto r = c->Get(path, headersOf(req, replica_id));
  if (!r) return unreachable(url, r.error());
  if (r->status != 200) {
    return makeError(ErrorCode::kUnavailable,
                     "replica " + url + " answered " + std::to_string(r->status) + " to " + path);
  }
  return r->body;
}

}  // namespace semmap::server
