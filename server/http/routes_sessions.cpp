// Routes of sessions: create, replay, list, get, delete, static transforms and the grid.

#include <map>
#include <set>

#include "app/service.h"
#include "forward.h"
#include "request.h"
#include "semmap/proto/session.h"

namespace semmap::server {

namespace {

// 201 with the new session's address.
void sendCreated(httplib::Response& res, const Result<proto::SessionDetails>& r) {
  if (r.ok()) res.set_header("Location", "/v1/sessions/" + r->id);
  send(res, r, 201);
}

// Every session of the store, each as its owner tells it. A session no replica holds is taken
// over (by this replica, or a less loaded one) as any request for it would.
Result<proto::SessionList> fleetSessions(Service& svc, const httplib::Request& req) {
  auto owners = svc.owners();
  if (!owners.ok()) return owners.error();
  std::map<std::string, proto::SessionSummary> told;
  bool placed = false;
  for (const auto& [id, lease] : *owners) {
    if (!lease.owner.empty()) continue;
    auto where = svc.place(id, false);
    if (!where.ok() && where.error().code == ErrorCode::kNotFound) continue;  // just deleted
    if (!where.ok()) return where.error();
    placed = true;
    if (where->local) continue;
    // Sent to a less loaded replica, which takes it over as it answers.
    auto body = forwardedGet(where->url, "/v1/sessions/" + id, req, svc.cluster().replica_id);
    if (!body.ok()) return body.error();
    proto::SessionDetails details;
    if (Status st = proto::fromJson(proto::json::parse(*body, nullptr, false), details); !st.ok()) {
      return makeError(ErrorCode::kUnavailable, "replica " + where->url + " described session " +
                                                    id + " unreadably: " + st.error().message);
    }
    told[id] = static_cast<proto::SessionSummary&>(details);
  }
  if (placed) owners = svc.owners();
  if (!owners.ok()) return owners.error();
  for (proto::SessionSummary& s : svc.listSessions().sessions) told[s.id] = std::move(s);
  std::set<std::string> asked;
  for (const auto& [id, lease] : *owners) {
    if (told.count(id) > 0 || lease.owner.empty() || !asked.insert(lease.url).second) continue;
    auto body = forwardedGet(lease.url, "/v1/sessions", req, svc.cluster().replica_id);
    if (!body.ok()) return body.error();
    proto::SessionList theirs;
    if (Status st = proto::fromJson(proto::json::parse(*body, nullptr, false), theirs); !st.ok()) {
      return makeError(
          ErrorCode::kUnavailable,
          "replica " + lease.owner + " listed its sessions unreadably: " + st.error().message);
    }
    for (proto::SessionSummary& s : theirs.sessions) {
      if (s.owner == lease.owner) told.try_emplace(s.id, std::move(s));
    }
  }
  proto::SessionList out;
  for (const auto& [id, lease] : *owners) {
    const auto it = told.find(id);
    if (it == told.end()) {
      return makeError(ErrorCode::kUnavailable,
                       "session " + id + " is moving between replicas; retry");
    }
    out.sessions.push_back(std::move(it->second));
  }
  return out;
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
  r.push_back({"GET", "/v1/sessions", [svc](const Req& req, Res& res, const Params&) {
                 if (!svc->clustered() || req.has_header(kForwardedBy)) {
                   return send(res, Result<proto::SessionList>(svc->listSessions()));
                 }
                 send(res, fleetSessions(*svc, req));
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
