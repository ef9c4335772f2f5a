#include "event_log.h"

namespace semmap::server {

void EventLog::publish(const std::string& type, const nlohmann::json& data) {
  {
    std::lock_guard lock(mutex_);
    events_.push_back({next_id_++, type, data.dump()});
    if (events_.size() > kKept) events_.pop_front();
  }
  cv_.notify_all();
}

std::vector<EventLog::Event> EventLog::waitAfter(std::uint64_t after,
                                                 std::chrono::milliseconds timeout) {
  const nlohmann::json resync = {{"reason", "events were missed; fetch the session's state again"}};
  std::unique_lock lock(mutex_);
  if (after > next_id_ - 1) {
    // Newer than any id of this process (a clock set back across a restart).
    return {{next_id_ - 1, "resync", resync.dump()}};
  }
  cv_.wait_for(lock, timeout, [&] { return closed_ || next_id_ - 1 > after; });
  std::vector<Event> out;
  // Older than what is kept, which includes every id of an earlier run of the server: ids start
  // from the clock, so they grow across restarts.
  const std::uint64_t oldest = events_.empty() ? next_id_ : events_.front().id;
  if (after + 1 < oldest) out.push_back({oldest - 1, "resync", resync.dump()});
  for (const Event& e : events_) {
    if (e.id > after) out.push_back(e);
  }
  return out;
}

std::uint64_t EventLog::startId() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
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
