#pragma once
// A session's server-sent events: the last ones kept, each with an increasing id.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace semmap::server {

class EventLog {
 public:
  struct Event {
    std::uint64_t id = 0;
    std::string type;
    std::string data;  ///< JSON
  };
  void publish(const std::string& type, const nlohmann::json& data);
  /// Waits up to `timeout` for events after `after`; returns them (empty on timeout). When
  /// `after` is older than the events kept, the first one returned has type "resync".
  std::vector<Event> waitAfter(std::uint64_t after, std::chrono::milliseconds timeout);
  std::uint64_t lastId() const;
  /// Wakes every waiter for good (the session was deleted or the server stops).
  void close();
  bool closed() const;
  /// Whether anyone listens: events with large payloads are built only then.
  std::atomic<int> listeners{0};

 private:
  static constexpr std::size_t kKept = 256;
  static std::uint64_t startId();

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Event> events_;
  // Ids start at the clock's microseconds when the log is made, so that ids of a later run of
  // the server are above every id of an earlier one (and stay below 2^53, exact in JavaScript).
  std::uint64_t next_id_ = startId();
  bool closed_ = false;
};

}  // namespace semmap::server
