// The route of a session's server-sent events.

#include "app/event_log.h"
#include "app/service.h"
#include "request.h"

namespace semmap::server {

std::vector<Route> eventRoutes(Service* svc, std::shared_ptr<StreamBudget> budget) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back(
      {"GET", "/v1/sessions/{id}/events", [svc, budget](const Req& req, Res& res, const Params& p) {
         auto log = svc->events(p.at("id"));
         if (!log) {
           return sendError(
               res, makeError(ErrorCode::kNotFound, "no session with id \"" + p.at("id") + "\""));
         }
         // Each open stream holds a thread of its own: beyond the budget, a 503 at once
         // instead of a thread taken from the requests.
         if (budget->open.fetch_add(1) >= budget->max) {
           --budget->open;
           return sendError(res, makeError(ErrorCode::kUnavailable,
                                           "the server has " + std::to_string(budget->max) +
                                               " event streams open, its limit; retry "
                                               "later"));
         }
         // Counted while the stream is open: frames build their larger events only then.
         struct Listener {
           Listener(std::shared_ptr<EventLog> l, std::shared_ptr<StreamBudget> b)
               : log(std::move(l)), budget(std::move(b)) {
             ++log->listeners;
           }
           ~Listener() {
             --log->listeners;
             --budget->open;
           }
           Listener(const Listener&) = delete;
           Listener& operator=(const Listener&) = delete;
           std::shared_ptr<EventLog> log;
           std::shared_ptr<StreamBudget> budget;
         };
         // Listening before the last id is read: no frame falls between the two.
         auto listener = std::make_shared<Listener>(log, budget);
         std::uint64_t after = log->lastId();
         const std::string last = req.get_header_value("Last-Event-ID");
         if (!last.empty() && last.size() < 19 &&
             last.find_first_not_of("0123456789") == std::string::npos) {
           after = std::stoull(last);
         }
         res.set_header("Cache-Control", "no-cache");
         res.set_chunked_content_provider(
             "text/event-stream",
             [listener, after, first = true](std::size_t, httplib::DataSink& sink) mutable {
               EventLog& events = *listener->log;
               if (first) {
                 first = false;
                 const std::string hello = ": connected\nretry: 1000\n\n";
                 return sink.write(hello.data(), hello.size());
               }
               const auto batch = events.waitAfter(after, std::chrono::seconds(10));
               if (batch.empty()) {
                 if (events.closed()) {
                   sink.done();
                   return true;
                 }
                 static const std::string ping = ": ping\n\n";
                 return sink.is_writable() && sink.write(ping.data(), ping.size());
               }
               std::string text;
               for (const auto& e : batch) {
                 text += "id: " + std::to_string(e.id) + "\nevent: " + e.type +
                         "\ndata: " + e.data + "\n\n";
                 after = e.id;  // in order; a resync resets it
               }
               return sink.write(text.data(), text.size());
             });
       }});
  return r;
}

}  // namespace semmap::server
