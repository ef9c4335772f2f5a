// Routes of the service itself: the index page, health, metrics, the class and method lists,
// and the stateless segmentation with its built-in demo frames.

#include "app/segment.h"
#include "app/service.h"
#include "request.h"
#include "semmap/core/class_registry.h"
#include "semmap/segmentation/segmenter.h"

namespace semmap::server {

namespace {

constexpr const char* kIndex = R"(<!doctype html>
<html><head><meta charset="utf-8"><title>semmap</title></head>
<body><h1>semmap</h1>
<p>Semantic 3D mapping service. The API is under <code>/v1</code>; its contract is
<code>proto/openapi.yaml</code>. A few places to start:</p>
<ul>
<li><a href="/v1/sessions"><code>GET /v1/sessions</code></a>: the sessions and their counters</li>
<li><a href="/v1/classes"><code>GET /v1/classes</code></a>: class names and default colours</li>
<li><a href="/metrics"><code>GET /metrics</code></a>: Prometheus metrics</li>
<li><a href="/v1/demo/frames/0/segmentation"><code>GET /v1/demo/frames/{0..23}/segmentation</code></a>:
the built-in synthetic scene, segmented</li>
</ul>
<p>The web viewer is not served: this server has no built viewer (build the target
<code>semmap_web</code>, which needs node and npm, or give <code>--web-root</code>).</p>
</body></html>
)";

}  // namespace

std::vector<Route> serviceRoutes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back({"GET", "/",
               [](const Req&, Res& res, const Params&) { res.set_content(kIndex, "text/html"); }});
  // 200 while the store answers and the server is not stopping; 503 (with Retry-After) saying
  // why otherwise, so that a balancer sends requests elsewhere meanwhile.
  r.push_back({"GET", "/healthz", [svc](const Req&, Res& res, const Params&) {
                 const Status store = svc->storeHealth();
                 nlohmann::json body = {{"status", store.ok() ? "ok" : "unavailable"},
                                        {"store", store.ok() ? "ok" : "unreachable"}};
                 if (!store.ok()) {
                   body["error"] = store.error().message;
                   res.status = 503;
                   res.set_header("Retry-After", "1");
                 } else if (svc->stopping()) {
                   // A stopping server takes no new work: the balancer's check sees it first.
                   body["status"] = "stopping";
                   res.status = 503;
                   res.set_header("Retry-After", "1");
                 }
                 res.set_content(proto::dumpSafe(body), "application/json");
               }});
  r.push_back({"GET", "/metrics", [svc](const Req&, Res& res, const Params&) {
                 res.set_content(svc->renderMetrics(), "text/plain; version=0.0.4");
               }});
  r.push_back({"GET", "/v1/classes", [](const Req&, Res& res, const Params&) {
                 proto::ClassList list;
                 for (const auto& [name, colour] : ClassRegistry{}.entries()) {
                   list.classes.push_back({name, toHexColour(colour)});
                 }
                 send(res, Result<proto::ClassList>(list));
               }});
  r.push_back({"GET", "/v1/methods", [](const Req&, Res& res, const Params&) {
                 proto::MethodList list;
                 for (const char* n : kSegmenterNames) list.methods.push_back(n);
                 send(res, Result<proto::MethodList>(list));
               }});
  r.push_back({"POST", "/v1/segment", [svc](const Req& req, Res& res, const Params&) {
                 if (Status st = needMultipart(req, "POST /v1/segment takes multipart/form-data");
                     !st.ok()) {
                   return sendError(res, st.error());
                 }
                 SegmentRequest s;
                 s.colour = req.has_file("color") ? field(req, "color") : field(req, "colour");
                 s.depth = field(req, "depth");
                 s.mask = field(req, "mask");
                 s.instances = field(req, "instances");
                 s.rle_instances = field(req, "rle_instances");
                 s.intrinsics = field(req, "intrinsics");
                 s.options = field(req, "options");
                 send(res, segment(s, svc->limits()));
               }});
  r.push_back({"GET", "/v1/demo/frames/{frame}/segmentation",
               [](const Req& req, Res& res, const Params& p) {
                 auto index = parseCount(p.at("frame"), "frame");
                 if (!index.ok()) return sendError(res, index.error());
                 const std::string method =
                     req.has_param("method") ? req.get_param_value("method") : "expansion";
                 send(res, demoSegmentation(static_cast<int>(*index), method));
               }});
  return r;
}

}  // namespace semmap::server
