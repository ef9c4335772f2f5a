// Routes of frames: post one, localize one, the frame log, one frame's record, the trajectory.

#include "app/service.h"
#include "request.h"

namespace semmap::server {

namespace {

// The parts of a posted frame (the colour under either spelling: uniqueParts refused both).
proto::FrameParts frameParts(const httplib::Request& req) {
  proto::FrameParts parts;
  parts.meta = field(req, "meta");
  parts.colour = req.has_file("color") ? field(req, "color") : field(req, "colour");
  parts.depth = field(req, "depth");
  parts.cloud = field(req, "cloud");
  parts.masks = field(req, "masks");
  return parts;
}

}  // namespace

std::vector<Route> frameRoutes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back(
      {"POST", "/v1/sessions/{id}/frames", [svc](const Req& req, Res& res, const Params& p) {
         if (Status st = needMultipart(req,
                                       "a frame is multipart/form-data with the parts meta, "
                                       "color, depth (or cloud) and masks");
             !st.ok()) {
           return sendError(res, st.error());
         }
         send(res, svc->postFrame(p.at("id"), frameParts(req)), 201);
       }});
  r.push_back(
      {"POST", "/v1/sessions/{id}/localize", [svc](const Req& req, Res& res, const Params& p) {
         if (Status st = needMultipart(req,
                                       "a frame to localize is multipart/form-data with the parts "
                                       "meta, color, depth (or cloud), masks and prior");
             !st.ok()) {
           return sendError(res, st.error());
         }
         send(res, svc->localize(p.at("id"), frameParts(req), field(req, "prior")));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/frames", [svc](const Req& req, Res& res, const Params& p) {
                 auto after =
                     parseCount(req.has_param("after") ? param(req, "after") : "0", "after");
                 auto limit =
                     parseCount(req.has_param("limit") ? param(req, "limit") : "100", "limit");
                 if (!after.ok()) return sendError(res, after.error());
                 if (!limit.ok()) return sendError(res, limit.error());
                 send(res, svc->frames(p.at("id"), *after, *limit));
               }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/frames/{sequence}", [svc](const Req&, Res& res, const Params& p) {
         auto seq = parseCount(p.at("sequence"), "sequence");
         if (!seq.ok()) return sendError(res, seq.error());
         send(res, svc->frame(p.at("id"), *seq));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/trajectory", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->trajectory(p.at("id")));
               }});
  return r;
}

}  // namespace semmap::server
