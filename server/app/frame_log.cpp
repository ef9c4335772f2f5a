// The frame log's reads: the frames, one frame with its meta and result, and the trajectory.

#include <algorithm>

#include <nlohmann/json.hpp>

#include "service.h"

namespace semmap::server {

Result<proto::FrameLog> Service::frames(const std::string& id, std::uint32_t after,
                                        std::uint32_t limit) const {
  if (auto s = find(id); !s.ok()) return s.error();
  auto log = store_->frames(id, after, std::min<std::uint32_t>(limit, 1000));
  if (!log.ok()) return log.error();
  proto::FrameLog out;
  for (const FrameLogRow& e : *log) {
    out.frames.push_back({e.sequence, e.stamp_s, e.received_s, e.T_map_base, e.has_raw});
  }
  return out;
}

Result<proto::FrameRecord> Service::frame(const std::string& id, std::uint32_t sequence) const {
  if (auto s = find(id); !s.ok()) return s.error();
  auto log = store_->frames(id, sequence - 1, 1);
  if (!log.ok()) return log.error();
  if (sequence == 0 || log->empty() || log->front().sequence != sequence) {
    return makeError(ErrorCode::kNotFound,
                     "session " + id + " has no frame " + std::to_string(sequence));
  }
  const FrameLogRow& e = log->front();
  proto::FrameRecord out;
  static_cast<proto::FrameLogEntry&>(out) = {e.sequence, e.stamp_s, e.received_s, e.T_map_base,
                                             e.has_raw};
  out.meta = nlohmann::json::parse(e.meta, nullptr, false);
  out.result = nlohmann::json::parse(e.result, nullptr, false);
  return out;
}

Result<proto::Trajectory> Service::trajectory(const std::string& id) const {
  if (auto s = find(id); !s.ok()) return s.error();
  auto poses = store_->trajectory(id);
  if (!poses.ok()) return poses.error();
  proto::Trajectory out;
  for (const PoseRow& p : *poses) out.poses.push_back({p.sequence, p.stamp_s, p.T_map_base});
  return out;
}

}  // namespace semmap::server
