// Routes of the queries: objects, one object, nearest, goal, what is at a point.

#include "app/service.h"
#include "request.h"

namespace semmap::server {

std::vector<Route> queryRoutes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back(
      {"GET", "/v1/sessions/{id}/objects", [svc](const Req& req, Res& res, const Params& p) {
         ObjectFilter filter;
         if (req.has_param("class")) filter.class_name = param(req, "class");
         auto box = optionalBox(req);
         if (!box.ok()) return sendError(res, box.error());
         filter.region = *box;
         auto m = parseFraction(param(req, "min_confidence"), "min_confidence");
         if (!m.ok()) return sendError(res, m.error());
         filter.min_confidence = *m;
         send(res, svc->objects(p.at("id"), filter));
       }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/objects/{object}", [svc](const Req&, Res& res, const Params& p) {
         auto id = parseCount(p.at("object"), "object");
         if (!id.ok()) return sendError(res, id.error());
         send(res, svc->object(p.at("id"), *id));
       }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/nearest", [svc](const Req& req, Res& res, const Params& p) {
         if (param(req, "class").empty()) {
           return sendError(
               res, makeError(ErrorCode::kInvalidArgument, "the class parameter is required"));
         }
         auto from = optionalPoint(req, "from");
         if (!from.ok()) return sendError(res, from.error());
         auto m = parseFraction(param(req, "min_confidence"), "min_confidence");
         if (!m.ok()) return sendError(res, m.error());
         send(res, svc->nearest(p.at("id"), param(req, "class"), *from, *m));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/goal", [svc](const Req& req, Res& res, const Params& p) {
                 if (req.has_param("q")) {
                   if (req.has_param("class") || req.has_param("object")) {
                     return sendError(res, makeError(ErrorCode::kInvalidArgument,
                                                     "give one of q, class and object"));
                   }
                   auto from = optionalPoint(req, "from");
                   if (!from.ok()) return sendError(res, from.error());
                   return send(res, svc->phraseGoal(p.at("id"), param(req, "q"), *from));
                 }
                 std::uint32_t object = 0;
                 if (req.has_param("object")) {
                   auto o = parseCount(param(req, "object"), "object");
                   if (!o.ok()) return sendError(res, o.error());
                   object = *o;
                 }
                 if (object == 0 && param(req, "class").empty()) {
                   return sendError(res, makeError(ErrorCode::kInvalidArgument,
                                                   "give a phrase (q), a class or an object id"));
                 }
                 auto from = optionalPoint(req, "from");
                 if (!from.ok()) return sendError(res, from.error());
                 send(res, svc->goal(p.at("id"), param(req, "class"), object, *from));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/at", [svc](const Req& req, Res& res, const Params& p) {
                 if (!req.has_param("point")) {
                   return sendError(res, makeError(ErrorCode::kInvalidArgument,
                                                   "the point parameter (x,y,z in the map "
                                                   "frame) is required"));
                 }
                 auto point = proto::parsePoint(param(req, "point"), "point");
                 if (!point.ok()) return sendError(res, point.error());
                 send(res, svc->at(p.at("id"), *point));
               }});
  return r;
}

}  // namespace semmap::server
