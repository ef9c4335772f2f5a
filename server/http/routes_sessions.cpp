// Routes of sessions: create, replay, list, get, delete, static transforms and the grid.

#include "app/service.h"
#include "request.h"
#include "semmap/proto/session.h"

namespace semmap::server {

namespace {

// 201 with the new session's address.
void sendCreated(httplib::Response& res, const Result<proto::SessionDetails>& r) {
  if (r.ok()) res.set_header("Location", "/v1/sessions/" + r->id);
  send(res, r, 201);
}

}  // namespace

std::vector<Route> sessionRoutes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back({"POST", "/v1/sessions", [svc](const Req& req, Res& res, const Params&) {
                 auto spec = bodyAs<proto::SessionSpec>(req);
                 if (!spec.ok()) return sendError(res, spec.error());
                 sendCreated(res, svc->createSession(*spec));
               }});
  r.push_back(
      {"POST", "/v1/sessions/{id}/replay", [svc](const Req& req, Res& res, const Params& p) {
         auto spec = bodyAs<proto::SessionSpec>(req);
         if (!spec.ok()) return sendError(res, spec.error());
         sendCreated(res, svc->replaySession(p.at("id"), *spec));
       }});
  r.push_back({"GET", "/v1/sessions", [svc](const Req&, Res& res, const Params&) {
                 send(res, Result<proto::SessionList>(svc->listSessions()));
               }});
  r.push_back({"GET", "/v1/sessions/{id}", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->session(p.at("id")));
               }});
  r.push_back({"DELETE", "/v1/sessions/{id}", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->deleteSession(p.at("id")));
               }});
  r.push_back(
      {"PUT", "/v1/sessions/{id}/transforms", [svc](const Req& req, Res& res, const Params& p) {
         auto j = jsonBody(req);
         if (!j.ok()) return sendError(res, j.error());
         // An unknown session is named before a malformed body.
         if (auto s = svc->session(p.at("id")); !s.ok()) return sendError(res, s.error());
         proto::Transforms edges;
         if (Status st = proto::fromJson(*j, edges); !st.ok()) return sendError(res, st.error());
         send(res, svc->putStatics(p.at("id"), edges));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/transforms", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->statics(p.at("id")));
               }});
  r.push_back({"PUT", "/v1/sessions/{id}/grid", [svc](const Req& req, Res& res, const Params& p) {
                 if (Status st = needMultipart(
                         req, "the grid is multipart/form-data with parts yaml and image");
                     !st.ok()) {
                   return sendError(res, st.error());
                 }
                 const std::string yaml = field(req, "yaml");
                 const std::string image = field(req, "image");
                 if (yaml.empty() || image.empty()) {
                   return sendError(res, makeError(ErrorCode::kInvalidArgument,
                                                   "the grid needs the parts \"yaml\" (map_server "
                                                   "YAML) and \"image\" (PGM or PNG)"));
                 }
                 send(res, svc->putGrid(p.at("id"), yaml, image));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/grid", [svc](const Req& req, Res& res, const Params& p) {
                 auto g = svc->grid(p.at("id"));
                 if (!g.ok()) return sendError(res, g.error());
                 const std::string part = param(req, "part");
                 if (part.empty() || part == "yaml") {
                   res.set_content(g->yaml, "application/yaml");
                 } else if (part == "image") {
                   res.set_content(g->image, "image/x-portable-graymap");
                 } else {
                   sendError(res,
                             makeError(ErrorCode::kInvalidArgument, "part must be yaml or image"));
                 }
               }});
  return r;
}

}  // namespace semmap::server
