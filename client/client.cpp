#include "semmap/client/client.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

// Eigen (through client.h) first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks
// Eigen's headers.
#include <httplib.h>

#include "semmap/proto/error.h"

namespace semmap::client {

namespace {

using Clock = std::chrono::steady_clock;

std::string percentEncode(const std::string& s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (const unsigned char c : s) {
    if (std::isalnum(c) != 0 || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

/// "?a=1&b=2" from the pairs whose value is not empty.
std::string query(const std::vector<std::pair<std::string, std::string>>& params) {
  std::string q;
  for (const auto& [k, v] : params) {
    if (v.empty()) continue;
    q += q.empty() ? '?' : '&';
    q += k + "=" + percentEncode(v);
  }
  return q;
}

std::string sessionPath(const std::string& id, const std::string& rest = "") {
  return "/v1/sessions/" + percentEncode(id) + rest;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

ApiError malformed(const std::string& what, const std::string& detail) {
  return ApiError{200, "bad_answer", "unexpected answer to " + what + ": " + detail, false,
                  std::nullopt};
}

/// What an answer that is not 2xx says: the server's {"error": {code, message}} when it sent one.
ApiError answerError(const httplib::Response& r) {
  ApiError e;
  e.status = r.status;
  proto::ErrorBody body;
  if (proto::fromJson(json::parse(r.body, nullptr, false), body).ok()) {
    e.code = body.code;
    e.message = body.message;
    e.phrase = body.phrase;
  }
  if (e.code.empty()) e.code = "http_error";
  if (e.message.empty()) {
    e.message =
        "HTTP " + std::to_string(r.status) + (r.body.empty() ? "" : ": " + r.body.substr(0, 200));
  }
  return e;
}

/// The wire form T of an answer, or why it is not one.
template <typename T>
Reply<T> as(Reply<json> r, const std::string& what) {
  if (!r.ok()) return r.error();
  T out;
  if (Status st = proto::fromJson(*r, out); !st.ok()) return malformed(what, st.error().message);
  return out;
}

}  // namespace

// The connection. One kept alive longer than the server keeps idle connections (5 s) is
// dropped before the next request rather than risk a request the server closes under it, whose
// answer would be lost.
struct Client::Impl {
  static constexpr std::chrono::seconds kMaxIdle{4};

  Impl(std::vector<std::string> urls, const Options& options)
      : urls_(std::move(urls)), options_(options) {}

  httplib::Client& connection() {
    const auto now = Clock::now();
    if (!http_ || now - last_use_ > kMaxIdle) open();
    last_use_ = now;
    return *http_;
  }
  /// After a call: the idle time counts from its end.
  void used() { last_use_ = Clock::now(); }
  const std::string& url() const { return urls_[current_]; }
  /// After a connection the server refused: the next server of the list, for the next call.
  /// False when there is only one, or every one was tried since the last answer.
  bool failOver() {
    if (urls_.size() < 2 || ++failed_ >= urls_.size()) return false;
    current_ = (current_ + 1) % urls_.size();
    http_.reset();
    return true;
  }
  /// After an answer, and at each new call: the servers may all be tried again.
  void answered() { failed_ = 0; }

 private:
  void open() {
    http_ = std::make_unique<httplib::Client>(url());
    auto seconds = [](double s, auto set) {
      const auto whole = static_cast<time_t>(s);
      set(whole, static_cast<time_t>((s - static_cast<double>(whole)) * 1e6));
    };
    httplib::Client& h = *http_;
    seconds(options_.connect_timeout_s,
            [&](time_t s, time_t us) { h.set_connection_timeout(s, us); });
    seconds(options_.timeout_s, [&](time_t s, time_t us) { h.set_read_timeout(s, us); });
    seconds(options_.timeout_s, [&](time_t s, time_t us) { h.set_write_timeout(s, us); });
    h.set_tcp_nodelay(true);
    h.set_keep_alive(true);
    if (!options_.token.empty()) h.set_bearer_token_auth(options_.token.c_str());
  }

  std::vector<std::string> urls_;
  std::size_t current_ = 0;
  std::size_t failed_ = 0;  // servers refused in a row
  Options options_;
  std::unique_ptr<httplib::Client> http_;
  Clock::time_point last_use_{};
};

namespace {

// "host:port" or "http://host[:port]" as "http://host[:port]".
Result<std::string> serverUrl(std::string url) {
  const std::string given = url;
  while (!url.empty() && url.back() == '/') url.pop_back();
  if (url.rfind("http://", 0) != 0) {
    if (url.find("://") != std::string::npos) {
      return makeError(ErrorCode::kInvalidArgument,
                       "server \"" + given + "\": only http:// URLs are supported");
    }
    url = "http://" + url;
  }
  const std::string host_port = url.substr(7);
  if (host_port.empty() || host_port.find('/') != std::string::npos) {
    return makeError(ErrorCode::kInvalidArgument,
                     "server \"" + given + "\" is not http://host[:port]");
  }
  if (const auto colon = host_port.rfind(':'); colon != std::string::npos) {
    const std::string port = host_port.substr(colon + 1);
    if (port.empty() || port.size() > 5 ||
        !std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
        std::stoi(port) > 65535) {
      return makeError(ErrorCode::kInvalidArgument, "server \"" + given + "\" has no valid port");
    }
  }
  return url;
}

}  // namespace

Result<Client> Client::connect(const Options& options) {
  std::vector<std::string> urls;
  for (std::size_t from = 0; from <= options.server.size();) {
    const std::size_t comma = std::min(options.server.find(',', from), options.server.size());
    auto url = serverUrl(options.server.substr(from, comma - from));
    if (!url.ok()) return url.error();
    urls.push_back(std::move(*url));
    from = comma + 1;
  }
  if (options.max_attempts < 1 || !(options.timeout_s > 0) || !(options.connect_timeout_s > 0)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "client options: attempts must be >= 1 and timeouts > 0");
  }
  if (!(options.timeout_s < 1e6) || !(options.connect_timeout_s < 1e6)) {
    return makeError(ErrorCode::kInvalidArgument, "client options: timeouts beyond 10^6 s");
  }
  auto impl = std::make_unique<Impl>(std::move(urls), options);
  return Client(options, std::move(impl));
}

Client::Client(Options options, std::unique_ptr<Impl> impl)
    : options_(std::move(options)), impl_(std::move(impl)) {}
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;
Client::~Client() = default;

namespace {

enum class Retry { kIdempotent, kUnsentOnly };

/// Sends a request, retrying as the header describes. The answer is returned only when 2xx.
Reply<httplib::Response> send(Client::Impl& impl, const Options& o, Retry retry,
                              const std::function<httplib::Result(httplib::Client&)>& call) {
  double backoff = o.backoff_initial_s;
  impl.answered();  // every server may be tried again by a new call
  for (int attempt = 1;; ++attempt) {
    httplib::Result r = call(impl.connection());
    impl.used();
    double wait = backoff;
    ApiError error;
    bool retriable = false;
    if (!r) {
      const httplib::Error e = r.error();
      error =
          ApiError{0, "unreachable", "cannot reach " + impl.url() + ": " + httplib::to_string(e),
                   true, std::nullopt};
      // A POST whose answer was lost may have been taken; one that could not be sent whole
      // (no connection, or a write that failed, e.g. on a kept-alive connection the server had
      // closed) cannot have been, and is repeated.
      const bool unsent = e == httplib::Error::Connection ||
                          e == httplib::Error::ConnectionTimeout || e == httplib::Error::Write;
      retriable = retry == Retry::kIdempotent || unsent;
      // A server that refused the connection: the next one of the list is tried at once.
      if (e == httplib::Error::Connection && attempt < o.max_attempts && impl.failOver()) {
        continue;
      }
    } else if (r->status >= 200 && r->status < 300) {
      impl.answered();
      return std::move(*r);
    } else {
      impl.answered();
      error = answerError(*r);
      retriable = r->status == 503;
      if (retriable && r->has_header("Retry-After")) {
        const double after = std::atof(r->get_header_value("Retry-After").c_str());
        if (after > 0) wait = std::min(after, o.backoff_max_s);
      }
    }
    if (!retriable || attempt >= o.max_attempts) return error;
    std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    backoff = std::min(backoff * 2.0, o.backoff_max_s);
  }
}

httplib::MultipartFormDataItems frameItems(const FrameParts& p) {
  httplib::MultipartFormDataItems items = {{"meta", p.meta, "", "application/json"}};
  if (!p.colour.empty()) items.push_back({"color", p.colour, "color", ""});
  if (!p.depth.empty()) items.push_back({"depth", p.depth, "depth", ""});
  if (!p.cloud.empty()) items.push_back({"cloud", p.cloud, "cloud.pcd", ""});
  if (!p.masks.empty()) items.push_back({"masks", p.masks, "masks.png", "image/png"});
  return items;
}

}  // namespace

// The calls. Each sends one request and parses its answer; `get` and friends share the retry.
namespace {

struct Calls {
  Client::Impl& impl;
  const Options& o;

  Reply<httplib::Response> get(const std::string& path) {
    return send(impl, o, Retry::kIdempotent, [&](httplib::Client& c) { return c.Get(path); });
  }
  Reply<json> getJson(const std::string& path) { return toJson(get(path), "GET " + path); }
  Reply<json> putJson(const std::string& path, const json& body) {
    const std::string text = body.dump(-1, ' ', false, json::error_handler_t::replace);
    return toJson(send(impl, o, Retry::kIdempotent,
                       [&](httplib::Client& c) { return c.Put(path, text, "application/json"); }),
                  "PUT " + path);
  }
  Reply<json> postJson(const std::string& path, const json& body) {
    const std::string text = body.dump(-1, ' ', false, json::error_handler_t::replace);
    return toJson(send(impl, o, Retry::kUnsentOnly,
                       [&](httplib::Client& c) { return c.Post(path, text, "application/json"); }),
                  "POST " + path);
  }
  static Reply<json> toJson(Reply<httplib::Response> r, const std::string& what) {
    if (!r.ok()) return r.error();
    json j = json::parse(r->body, nullptr, false);
    if (j.is_discarded()) return malformed(what, "not JSON");
    return j;
  }
};

}  // namespace

Done Client::health() {
  Calls calls{*impl_, options_};
  auto r = calls.getJson("/healthz");
  if (!r.ok()) return r.error();
  return {};
}

Reply<std::string> Client::metrics() {
  Calls calls{*impl_, options_};
  auto r = calls.get("/metrics");
  if (!r.ok()) return r.error();
  return r->body;
}

Reply<std::vector<ClassInfo>> Client::classes() {
  Calls calls{*impl_, options_};
  auto list = as<proto::ClassList>(calls.getJson("/v1/classes"), "the class list");
  if (!list.ok()) return list.error();
  return std::move(list->classes);
}

Reply<std::vector<std::string>> Client::methods() {
  Calls calls{*impl_, options_};
  auto list = as<proto::MethodList>(calls.getJson("/v1/methods"), "the method list");
  if (!list.ok()) return list.error();
  return std::move(list->methods);
}

Reply<SessionDetails> Client::createSession(const proto::SessionSpec& spec) {
  Calls calls{*impl_, options_};
  return as<SessionDetails>(calls.postJson("/v1/sessions", proto::toJson(spec)),
                            "a session's details");
}

Reply<std::vector<SessionSummary>> Client::listSessions() {
  Calls calls{*impl_, options_};
  auto list = as<proto::SessionList>(calls.getJson("/v1/sessions"), "the session list");
  if (!list.ok()) return list.error();
  return std::move(list->sessions);
}

Reply<SessionDetails> Client::session(const std::string& id) {
  Calls calls{*impl_, options_};
  return as<SessionDetails>(calls.getJson(sessionPath(id)), "a session's details");
}

Done Client::deleteSession(const std::string& id) {
  const std::string path = sessionPath(id);
  auto r = send(*impl_, options_, Retry::kIdempotent,
                [&](httplib::Client& c) { return c.Delete(path); });
  if (!r.ok()) return r.error();
  return {};
}

Reply<SessionDetails> Client::replaySession(const std::string& id, const proto::SessionSpec& spec) {
  Calls calls{*impl_, options_};
  return as<SessionDetails>(calls.postJson(sessionPath(id, "/replay"), proto::toJson(spec)),
                            "a session's details");
}

Done Client::putTransforms(const std::string& id, const std::vector<FrameEdge>& edges) {
  Calls calls{*impl_, options_};
  auto r = calls.putJson(sessionPath(id, "/transforms"), proto::toJson(proto::Transforms{edges}));
  if (!r.ok()) return r.error();
  return {};
}

Reply<std::vector<FrameEdge>> Client::transforms(const std::string& id) {
  Calls calls{*impl_, options_};
  auto t = as<proto::Transforms>(calls.getJson(sessionPath(id, "/transforms")), "the transforms");
  if (!t.ok()) return t.error();
  return std::move(t->transforms);
}

Reply<GridInfo> Client::putGrid(const std::string& id, const std::string& yaml,
                                const std::string& image) {
  const std::string path = sessionPath(id, "/grid");
  const httplib::MultipartFormDataItems items = {{"yaml", yaml, "grid.yaml", "application/yaml"},
                                                 {"image", image, "grid", ""}};
  auto r = Calls::toJson(send(*impl_, options_, Retry::kIdempotent,
                              [&](httplib::Client& c) { return c.Put(path, {}, items); }),
                         "PUT " + path);
  return as<GridInfo>(std::move(r), "the grid");
}

Reply<std::string> Client::gridYaml(const std::string& id) {
  Calls calls{*impl_, options_};
  auto r = calls.get(sessionPath(id, "/grid?part=yaml"));
  if (!r.ok()) return r.error();
  return r->body;
}

Reply<std::string> Client::gridImage(const std::string& id) {
  Calls calls{*impl_, options_};
  auto r = calls.get(sessionPath(id, "/grid?part=image"));
  if (!r.ok()) return r.error();
  return r->body;
}

Reply<FrameAck> Client::postFrame(const std::string& id, const FrameParts& parts) {
  const std::string path = sessionPath(id, "/frames");
  const auto items = frameItems(parts);
  auto r = Calls::toJson(send(*impl_, options_, Retry::kUnsentOnly,
                              [&](httplib::Client& c) { return c.Post(path, {}, items); }),
                         "POST " + path);
  return as<FrameAck>(std::move(r), "a posted frame");
}

Reply<proto::Localization> Client::localize(const std::string& id, const FrameParts& parts,
                                            const std::optional<proto::LocalizePrior>& prior) {
  const std::string path = sessionPath(id, "/localize");
  auto items = frameItems(parts);
  if (prior)
    items.push_back({"prior", proto::toJson(*prior).dump(), "prior.json", "application/json"});
  // Changes nothing, but costs the server a segmentation and ICP: retried only when it was
  // refused (503) or never sent, not after a lost answer.
  auto r = Calls::toJson(send(*impl_, options_, Retry::kUnsentOnly,
                              [&](httplib::Client& c) { return c.Post(path, {}, items); }),
                         "POST " + path);
  return as<proto::Localization>(std::move(r), "a localization");
}

Reply<std::vector<FrameLogEntry>> Client::frames(const std::string& id, std::uint32_t after,
                                                 std::uint32_t limit) {
  Calls calls{*impl_, options_};
  auto log = as<proto::FrameLog>(
      calls.getJson(sessionPath(id, "/frames") +
                    query({{"after", std::to_string(after)}, {"limit", std::to_string(limit)}})),
      "the frame log");
  if (!log.ok()) return log.error();
  return std::move(log->frames);
}

Reply<FrameRecord> Client::frame(const std::string& id, std::uint32_t sequence) {
  Calls calls{*impl_, options_};
  return as<FrameRecord>(calls.getJson(sessionPath(id, "/frames/" + std::to_string(sequence))),
                         "a frame record");
}

Reply<std::vector<TrajectoryPose>> Client::trajectory(const std::string& id) {
  Calls calls{*impl_, options_};
  auto t = as<proto::Trajectory>(calls.getJson(sessionPath(id, "/trajectory")), "the trajectory");
  if (!t.ok()) return t.error();
  return std::move(t->poses);
}

Reply<std::string> Client::exportMap(const std::string& id, const MapQuery& q) {
  Calls calls{*impl_, options_};
  auto r =
      calls.get(sessionPath(id, "/map") +
                query({{"format", q.format},
                       {"after", q.after},
                       {"limit", q.limit ? std::to_string(*q.limit) : ""},
                       {"class", q.class_name},
                       {"box", q.box ? boxParam(*q.box) : ""},
                       {"min_probability", q.min_probability ? number(*q.min_probability) : ""}}));
  if (!r.ok()) return r.error();
  return std::move(r->body);
}

Reply<ImportAnswer> Client::importMap(const std::string& id, const std::string& bytes,
                                      const std::string& default_class) {
  const std::string path = sessionPath(id, "/map") + query({{"default_class", default_class}});
  auto r = Calls::toJson(
      send(*impl_, options_, Retry::kIdempotent,
           [&](httplib::Client& c) { return c.Put(path, bytes, "application/octet-stream"); }),
      "PUT " + path);
  return as<ImportAnswer>(std::move(r), "an import");
}

Reply<ObjectList> Client::objects(const std::string& id, const ObjectQuery& q) {
  Calls calls{*impl_, options_};
  return as<ObjectList>(
      calls.getJson(sessionPath(id, "/objects") +
                    query({{"class", q.class_name},
                           {"box", q.box ? boxParam(*q.box) : ""},
                           {"min_confidence", q.min_confidence ? number(*q.min_confidence) : ""}})),
      "the object list");
}

Reply<Object> Client::object(const std::string& id, std::uint32_t object_id) {
  Calls calls{*impl_, options_};
  return as<Object>(calls.getJson(sessionPath(id, "/objects/" + std::to_string(object_id))),
                    "an object");
}

Reply<Nearest> Client::nearest(const std::string& id, const std::string& class_name,
                               const std::optional<Eigen::Vector3f>& from,
                               std::optional<double> min_confidence) {
  Calls calls{*impl_, options_};
  auto r =
      calls.getJson(sessionPath(id, "/nearest") +
                    query({{"class", class_name},
                           {"from", from ? pointParam(*from) : ""},
                           {"min_confidence", min_confidence ? number(*min_confidence) : ""}}));
  return as<Nearest>(std::move(r), "a nearest query");
}

Reply<Goal> Client::goal(const std::string& id, const GoalQuery& q) {
  Calls calls{*impl_, options_};
  auto r = calls.getJson(sessionPath(id, "/goal") +
                         query({{"class", q.class_name},
                                {"object", q.object ? std::to_string(*q.object) : ""},
                                {"from", q.from ? pointParam(*q.from) : ""}}));
  return as<Goal>(std::move(r), "a goal query");
}

Reply<std::vector<Region>> Client::putRegions(const std::string& id,
                                              const std::vector<Region>& regions) {
  Calls calls{*impl_, options_};
  auto l = as<proto::RegionList>(
      calls.putJson(sessionPath(id, "/regions"), proto::toJson(proto::RegionList{regions})),
      "the regions");
  if (!l.ok()) return l.error();
  return std::move(l->regions);
}

Reply<std::vector<Region>> Client::regions(const std::string& id) {
  Calls calls{*impl_, options_};
  auto l = as<proto::RegionList>(calls.getJson(sessionPath(id, "/regions")), "the regions");
  if (!l.ok()) return l.error();
  return std::move(l->regions);
}

Reply<PhraseAnswer> Client::ask(const std::string& id, const std::string& phrase,
                                const std::optional<Eigen::Vector3f>& from) {
  Calls calls{*impl_, options_};
  auto r = calls.getJson(sessionPath(id, "/query") +
                         query({{"q", phrase}, {"from", from ? pointParam(*from) : ""}}));
  return as<PhraseAnswer>(std::move(r), "a phrase's answer");
}

Reply<PhraseGoal> Client::goal(const std::string& id, const std::string& phrase,
                               const std::optional<Eigen::Vector3f>& from) {
  Calls calls{*impl_, options_};
  auto r = calls.getJson(sessionPath(id, "/goal") +
                         query({{"q", phrase}, {"from", from ? pointParam(*from) : ""}}));
  return as<PhraseGoal>(std::move(r), "a phrase's goal");
}

Reply<PointAnswer> Client::at(const std::string& id, const Eigen::Vector3f& point) {
  Calls calls{*impl_, options_};
  auto r = calls.getJson(sessionPath(id, "/at") + query({{"point", pointParam(point)}}));
  return as<PointAnswer>(std::move(r), "a point query");
}

Done Client::events(const std::string& id, const std::function<bool(const Event&)>& on_event,
                    const std::string& last_event_id) {
  httplib::Headers headers;
  if (!last_event_id.empty()) headers.emplace("Last-Event-ID", last_event_id);
  std::string buffer;
  Event event;
  std::string data;
  bool stopped = false;
  int status = 0;
  std::string error_body;
  auto r = impl_->connection().Get(
      sessionPath(id, "/events"), headers,
      [&](const httplib::Response& response) {
        status = response.status;
        return true;
      },
      [&](const char* bytes, std::size_t n) {
        if (status != 200) {
          error_body.append(bytes, n);
          return true;
        }
        buffer.append(bytes, n);
        // Events are blocks of "field: value" lines ended by an empty line.
        for (std::size_t eol; (eol = buffer.find('\n')) != std::string::npos;) {
          std::string line = buffer.substr(0, eol);
          buffer.erase(0, eol + 1);
          if (!line.empty() && line.back() == '\r') line.pop_back();
          if (line.empty()) {
            if (!event.type.empty() || !data.empty()) {
              event.data = json::parse(data, nullptr, false);
              if (!on_event(event)) {
                stopped = true;
                return false;
              }
            }
            event = Event{};
            data.clear();
            continue;
          }
          if (line[0] == ':') continue;  // a comment (keep-alive)
          const auto colon = line.find(':');
          const std::string field = line.substr(0, colon);
          std::string value = colon == std::string::npos ? "" : line.substr(colon + 1);
          if (!value.empty() && value[0] == ' ') value.erase(0, 1);
          if (field == "id") event.id = value;
          if (field == "event") event.type = value;
          if (field == "data") data += (data.empty() ? "" : "\n") + value;
        }
        return true;
      });
  if (stopped) return {};
  if (status != 0 && status != 200) {
    httplib::Response response;
    response.status = status;
    response.body = error_body;
    return answerError(response);
  }
  if (!r && r.error() != httplib::Error::Canceled) {
    return ApiError{0, "unreachable",
                    "event stream from " + options_.server + ": " + httplib::to_string(r.error()),
                    true, std::nullopt};
  }
  return {};
}

Reply<proto::Segmentation> Client::segment(const SegmentRequest& request) {
  httplib::MultipartFormDataItems items = {
      {"depth", request.depth, "depth", ""},
      {"intrinsics", proto::toJson(request.intrinsics).dump(), "", "application/json"},
      {"options", request.options.dump(), "", "application/json"}};
  if (!request.colour.empty()) items.push_back({"colour", request.colour, "colour", ""});
  if (!request.mask.empty() || request.instances.empty()) {
    items.push_back({"mask", request.mask, "mask.png", "image/png"});
    items.push_back({"instances", request.instances.dump(), "", "application/json"});
  } else {
    items.push_back({"rle_instances", request.instances.dump(), "", "application/json"});
  }
  // Stateless: repeating it changes nothing.
  return as<proto::Segmentation>(
      Calls::toJson(send(*impl_, options_, Retry::kIdempotent,
                         [&](httplib::Client& c) { return c.Post("/v1/segment", {}, items); }),
                    "POST /v1/segment"),
      "a segmentation");
}

Reply<proto::Segmentation> Client::demoSegmentation(int frame, const std::string& method) {
  Calls calls{*impl_, options_};
  return as<proto::Segmentation>(calls.getJson("/v1/demo/frames/" + std::to_string(frame) +
                                               "/segmentation" + query({{"method", method}})),
                                 "a segmentation");
}

}  // namespace semmap::client
