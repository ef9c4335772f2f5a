#include "event_log.h"

#include <algorithm>

namespace semmap::server {

EventLog::EventLog(std::uint32_t frames)
    : known_from_(static_cast<std::uint64_t>(frames) << kFrameShift),
      start_(known_from_ + (std::uint64_t{1} << (kFrameShift - 1))),
      next_id_(start_ + 1) {}

void EventLog::beginFrame(std::uint32_t sequence) {
  std::lock_guard lock(mutex_);
  next_id_ = std::max(next_id_, static_cast<std::uint64_t>(sequence) << kFrameShift);
}

void EventLog::publish(const std::string& type, const nlohmann::json& data) {
  {
    std::lock_guard lock(mutex_);
    events_.push_back({next_id_++, type, data.dump()});
    if (events_.size() > kKept) {
      events_.pop_front();
      dropped_ = true;
    }
  }
  cv_.notify_all();
}

std::vector<EventLog::Event> EventLog::waitAfter(std::uint64_t after,
                                                 std::chrono::milliseconds timeout) {
  const nlohmann::json resync = {{"reason", "events were missed; fetch the session's state again"}};
  std::unique_lock lock(mutex_);
  if (after > next_id_ - 1) {
    // Newer than any id this session has had (a store restored from an older backup).
    return {{next_id_ - 1, "resync", resync.dump()}};
  }
  // Ids between the frame the log starts at and its start were never this log's: one there has
  // seen all this log could have sent, and waits for its next event.
  if (after >= known_from_ && after < start_) after = start_;
  cv_.wait_for(lock, timeout, [&] { return closed_ || next_id_ - 1 > after; });
  std::vector<Event> out;
  // From before the frame the log starts at, or older than the events kept: missed.
  const std::uint64_t floor = dropped_ ? events_.front().id - 1 : start_;
  if (after < known_from_ || (dropped_ && after < floor)) {
    out.push_back({floor, "resync", resync.dump()});
  }
  for (const Event& e : events_) {
    if (e.id > after) out.push_back(e);
  }
  return out;
}

std::uint64_t EventLog::lastId() const {
  std::lock_guard lock(mutex_);
  return next_id_ - 1;
}

void EventLog::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool EventLog::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

}  // namespace semmap::server
