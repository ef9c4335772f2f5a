// Routes of goals in words: the session's named regions and the phrases asked of its map.

#include "app/service.h"
#include "request.h"
#include "semmap/proto/language.h"

namespace semmap::server {

std::vector<Route> regionRoutes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back(
      {"PUT", "/v1/sessions/{id}/regions", [svc](const Req& req, Res& res, const Params& p) {
         auto body = bodyAs<proto::RegionList>(req);
         if (!body.ok()) return sendError(res, body.error());
         send(res, svc->putRegions(p.at("id"), *body));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/regions", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->regions(p.at("id")));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/query", [svc](const Req& req, Res& res, const Params& p) {
                 auto from = optionalPoint(req, "from");
                 if (!from.ok()) return sendError(res, from.error());
                 send(res, svc->query(p.at("id"), param(req, "q"), *from));
               }});
  return r;
}

}  // namespace semmap::server
