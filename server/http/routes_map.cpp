// Routes of the map: export (ot, bt, ply, json, and the viewer's binary voxel pages) and import.

#include "app/service.h"
#include "request.h"

namespace semmap::server {

namespace {

// The viewer's voxel pages: at most this many cells each unless `limit` says fewer.
constexpr std::uint32_t kDefaultPageCells = 1u << 18;
constexpr std::uint32_t kMaxPageCells = 1u << 20;

// `after` (a page's "next" cursor, a packed cell key) and `limit` of format=voxels.
Result<std::pair<std::optional<std::uint64_t>, std::size_t>> pageParameters(
    const httplib::Request& req) {
  std::optional<std::uint64_t> after;
  if (req.has_param("after")) {
    const std::string text = param(req, "after");
    // Packed keys use 63 bits: 19 digits at most, below 2^63.
    if (text.empty() || text.size() > 19 ||
        text.find_first_not_of("0123456789") != std::string::npos ||
        std::stoull(text) >= (std::uint64_t{1} << 63)) {
      return makeError(ErrorCode::kInvalidArgument,
                       "after must be the \"next\" cursor of an earlier page");
    }
    after = std::stoull(text);
  }
  std::uint32_t limit = kDefaultPageCells;
  if (req.has_param("limit")) {
    auto l = parseCount(param(req, "limit"), "limit");
    if (!l.ok()) return l.error();
    if (*l < 1 || *l > kMaxPageCells) {
      return makeError(ErrorCode::kInvalidArgument,
                       "limit must be in [1, " + std::to_string(kMaxPageCells) + "]");
    }
    limit = *l;
  }
  return std::pair{after, static_cast<std::size_t>(limit)};
}

}  // namespace

std::vector<Route> mapRoutes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back({"GET", "/v1/sessions/{id}/map", [svc](const Req& req, Res& res, const Params& p) {
                 ExportFilter filter;
                 if (req.has_param("class")) filter.class_name = param(req, "class");
                 auto box = optionalBox(req);
                 if (!box.ok()) return sendError(res, box.error());
                 filter.region = *box;
                 if (req.has_param("min_probability")) {
                   auto m = parseFraction(param(req, "min_probability"), "min_probability");
                   if (!m.ok()) return sendError(res, m.error());
                   filter.min_probability = *m;
                 }
                 const std::string format = req.has_param("format") ? param(req, "format") : "json";
                 auto out = [&]() -> Result<MapExport> {
                   if (format != "voxels") return svc->exportMap(p.at("id"), format, filter);
                   auto page = pageParameters(req);
                   if (!page.ok()) return page.error();
                   return svc->exportVoxels(p.at("id"), filter, page->first, page->second);
                 }();
                 if (!out.ok()) return sendError(res, out.error());
                 res.set_header("X-Semmap-Cells", std::to_string(out->cells));
                 res.set_content(std::move(out->bytes), out->content_type);
               }});
  r.push_back({"PUT", "/v1/sessions/{id}/map", [svc](const Req& req, Res& res, const Params& p) {
                 if (req.get_header_value("Content-Type").rfind("application/octet-stream", 0) !=
                     0) {
                   return sendError(res, makeError(ErrorCode::kUnsupported,
                                                   "the map is the bytes of a .ot or .bt file, "
                                                   "sent as application/octet-stream"));
                 }
                 auto cls = proto::checkClassName(
                     req.has_param("default_class") ? param(req, "default_class") : "unknown",
                     "default_class");
                 if (!cls.ok()) return sendError(res, cls.error());
                 send(res, svc->importMap(p.at("id"), req.body, *cls));
               }});
  return r;
}

}  // namespace semmap::server
