#include "copy_store.h"

#include <cstring>
#include <set>

#include "pose_bytes.h"
#include "semmap/mapping/block_codec.h"

namespace semmap::server {

namespace {

using store::poseBytes;

bool samePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return poseBytes(a) == poseBytes(b);
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string rowDifference(const SessionRow& a, const SessionRow& b) {
  if (a.name != b.name) return "the name";
  if (!sameBits(a.created_s, b.created_s)) return "the creation time";
  if (a.spec != b.spec) return "the specification";
  if (a.frames != b.frames) return "the frame count";
  if (a.next_object_id != b.next_object_id) return "the next object id";
  if (a.T_map_base.has_value() != b.T_map_base.has_value() ||
      (a.T_map_base && !samePose(*a.T_map_base, *b.T_map_base))) {
    return "the robot's pose";
  }
  return "";
}

bool sameObject(const SemanticObject& a, const SemanticObject& b) {
  for (int i = 0; i < 3; ++i) {
    if (!sameBits(a.centroid[i], b.centroid[i]) || !sameBits(a.box.min[i], b.box.min[i]) ||
        !sameBits(a.box.max[i], b.box.max[i])) {
      return false;
    }
  }
  return a.id == b.id && a.class_name == b.class_name && sameBits(a.confidence, b.confidence) &&
         a.voxels == b.voxels && a.observations == b.observations &&
         sameBits(a.first_seen, b.first_seen) && sameBits(a.last_seen, b.last_seen);
}

// Every frame of the log, in order.
Result<std::vector<FrameLogRow>> wholeLog(SessionStore& s, const std::string& id) {
  std::vector<FrameLogRow> out;
  for (std::uint32_t after = 0;;) {
    auto page = s.frames(id, after, 500);
    if (!page.ok()) return page.error();
    if (page->empty()) return out;
    after = page->back().sequence;
    for (auto& f : *page) out.push_back(std::move(f));
  }
}

Result<std::optional<SessionRow>> findRow(SessionStore& s, const std::string& id) {
  auto rows = s.sessions();
  if (!rows.ok()) return rows.error();
  for (const SessionRow& r : *rows) {
    if (r.id == id) return std::optional<SessionRow>(r);
  }
  return std::optional<SessionRow>();
}

// Bit for bit: names, vertices and heights.
bool sameRegions(const std::vector<Region>& a, const std::vector<Region>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].polygon != b[i].polygon ||
        a[i].floor_z_m != b[i].floor_z_m || a[i].ceiling_z_m != b[i].ceiling_z_m) {
      return false;
    }
  }
  return true;
}

// Writes session `row` of `from` into `to`, which does not hold it: the row, its transforms and
// grid, each frame of the log (with its raw parts) in order, then the map and objects.
Status copySession(SessionStore& from, SessionStore& to, const SessionRow& row) {
  SessionRow fresh = row;
  fresh.frames = 0;
  if (Status s = to.createSession(fresh); !s.ok()) return s;
  auto statics = from.statics(row.id);
  if (!statics.ok()) return statics.error();
  if (!statics->empty()) {
    if (Status s = to.putStatics(row.id, *statics); !s.ok()) return s;
  }
  auto regions = from.regions(row.id);
  if (!regions.ok()) return regions.error();
  if (!regions->empty()) {
    if (Status s = to.putRegions(row.id, *regions); !s.ok()) return s;
  }
  auto grid = from.grid(row.id);
  if (!grid.ok()) return grid.error();
  if (*grid) {
    if (Status s = to.putGrid(row.id, **grid); !s.ok()) return s;
  }
  auto log = wholeLog(from, row.id);
  if (!log.ok()) return log.error();
  const SemanticMap none;
  for (const FrameLogRow& f : *log) {
    FrameRow frame;
    frame.sequence = f.sequence;
    frame.stamp_s = f.stamp_s;
    frame.received_s = f.received_s;
    frame.meta = f.meta;
    frame.result = f.result;
    frame.T_map_base = f.T_map_base;
    if (f.has_raw) {
      auto raw = from.rawParts(row.id, f.sequence);
      if (!raw.ok()) return raw.error();
      frame.raw_parts = std::move(*raw);
    }
    // The log alone: the map and objects follow whole, once.
    if (Status s = to.commitFrame(row.id, frame, none, SemanticMap::Touched{}, {}, 1); !s.ok()) {
      return s;
    }
  }
  SemanticMap map;
  if (Status s = from.loadMap(row.id, map); !s.ok()) return s;
  auto objects = from.objects(row.id);
  if (!objects.ok()) return objects.error();
  return to.replaceMap(row.id, map, *objects, row.next_object_id);
}

}  // namespace

Result<std::string> compareSession(SessionStore& a, SessionStore& b, const std::string& id) {
  auto ra = findRow(a, id);
  if (!ra.ok()) return ra.error();
  auto rb = findRow(b, id);
  if (!rb.ok()) return rb.error();
  if (!*ra || !*rb) return std::string("the session is missing");
  if (std::string d = rowDifference(**ra, **rb); !d.empty()) return d;

  auto sa = a.statics(id);
  if (!sa.ok()) return sa.error();
  auto sb = b.statics(id);
  if (!sb.ok()) return sb.error();
  if (sa->size() != sb->size()) return std::string("the static transforms");
  for (std::size_t i = 0; i < sa->size(); ++i) {
    const FrameEdge& x = (*sa)[i];
    const FrameEdge& y = (*sb)[i];
    if (x.parent != y.parent || x.child != y.child ||
        !samePose(x.T_parent_child, y.T_parent_child)) {
      return std::string("the static transforms");
    }
  }
  auto rga = a.regions(id);
  if (!rga.ok()) return rga.error();
  auto rgb = b.regions(id);
  if (!rgb.ok()) return rgb.error();
  if (!sameRegions(*rga, *rgb)) return std::string("the regions");
  auto ga = a.grid(id);
  if (!ga.ok()) return ga.error();
  auto gb = b.grid(id);
  if (!gb.ok()) return gb.error();
  if (ga->has_value() != gb->has_value() ||
      (*ga && ((*ga)->yaml != (*gb)->yaml || (*ga)->image != (*gb)->image))) {
    return std::string("the grid");
  }

  SemanticMap ma;
  if (Status s = a.loadMap(id, ma); !s.ok()) return s.error();
  SemanticMap mb;
  if (Status s = b.loadMap(id, mb); !s.ok()) return s.error();
  if (ma.classNames() != mb.classNames()) return std::string("the classes");
  if (ma.size() != mb.size()) return std::string("the cells");
  std::set<std::uint64_t> blocks;
  ma.forEach([&](const VoxelKey& k, const MapCell&) { blocks.insert(blockOf(k)); });
  for (std::uint64_t block : blocks) {
    if (encodeBlock(ma, block) != encodeBlock(mb, block)) return std::string("the cells");
  }

  auto oa = a.objects(id);
  if (!oa.ok()) return oa.error();
  auto ob = b.objects(id);
  if (!ob.ok()) return ob.error();
  if (oa->size() != ob->size()) return std::string("the objects");
  for (std::size_t i = 0; i < oa->size(); ++i) {
    if (!sameObject((*oa)[i], (*ob)[i])) return std::string("the objects");
  }

  auto la = wholeLog(a, id);
  if (!la.ok()) return la.error();
  auto lb = wholeLog(b, id);
  if (!lb.ok()) return lb.error();
  if (la->size() != lb->size()) return std::string("the frame log");
  for (std::size_t i = 0; i < la->size(); ++i) {
    const FrameLogRow& x = (*la)[i];
    const FrameLogRow& y = (*lb)[i];
    if (x.sequence != y.sequence || !sameBits(x.stamp_s, y.stamp_s) ||
        !sameBits(x.received_s, y.received_s) || x.meta != y.meta || x.result != y.result ||
        !samePose(x.T_map_base, y.T_map_base) || x.has_raw != y.has_raw) {
      return "the frame log at frame " + std::to_string(x.sequence);
    }
    if (x.has_raw) {
      auto pa = a.rawParts(id, x.sequence);
      if (!pa.ok()) return pa.error();
      auto pb = b.rawParts(id, x.sequence);
      if (!pb.ok()) return pb.error();
      if (*pa != *pb) return "the raw parts of frame " + std::to_string(x.sequence);
    }
  }
  return std::string();
}

Result<CopyReport> copyStore(
    SessionStore& from, SessionStore& to,
    const std::function<void(const std::string& what, const SessionRow& row)>& log) {
  auto sources = from.sessions();
  if (!sources.ok()) return sources.error();
  auto targets = to.sessions();
  if (!targets.ok()) return targets.error();
  CopyReport report;
  for (const SessionRow& row : *sources) {
    const SessionRow* held = nullptr;
    for (const SessionRow& t : *targets) {
      if (t.id == row.id) held = &t;
      if (t.id != row.id && t.name == row.name) {
        return makeError(ErrorCode::kConflict, "the target has another session named \"" +
                                                   row.name + "\" (" + t.id + "); nothing of " +
                                                   row.id + " was written");
      }
    }
    if (held == nullptr) {
      if (Status s = copySession(from, to, row); !s.ok()) {
        (void)to.deleteSession(row.id);
        return makeError(s.error().code, "copying session " + row.id + ": " + s.error().message);
      }
    }
    auto difference = compareSession(from, to, row.id);
    if (!difference.ok()) return difference.error();
    if (!difference->empty()) {
      if (held == nullptr) {
        (void)to.deleteSession(row.id);
        return makeError(ErrorCode::kIo, "the copy of session " + row.id + " differs in " +
                                             *difference + "; it was removed from the target");
      }
      return makeError(ErrorCode::kConflict, "the target holds session " + row.id +
                                                 " and it differs in " + *difference +
                                                 "; it was not overwritten");
    }
    if (held == nullptr) {
      ++report.copied;
      report.frames += row.frames;
    } else {
      ++report.same;
    }
    if (log) log(held == nullptr ? "copied" : "same", row);
  }
  return report;
}

}  // namespace semmap::server
