#pragma once
// A session's server-sent events: the last ones kept, each with an increasing id.
//
// An id says which frame of the session an event follows: (sequence << 20) + n. The ids are
// therefore the same wherever the session is served: a log made for a session loaded with N
// frames (after a restart, or at the replica that took it over) starts above every id a server
// could have given since frame N's events, (N << 20) + 2^19, and a client that resumes with an
// id of frame N or later has missed nothing but the events of other changes (transforms,
// regions, grid) made after frame N by the server before. One that resumes from before frame N
// gets a resync.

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
  /// The log of a session that has `frames` frames.
  explicit EventLog(std::uint32_t frames = 0);
  /// Before the events of frame `sequence`: their ids follow it.
  void beginFrame(std::uint32_t sequence);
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
  static constexpr int kFrameShift = 20;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Event> events_;
  std::uint64_t known_from_;  // the first id of the frame the session was loaded at
  std::uint64_t start_;       // ids up to here were never this log's
  std::uint64_t next_id_;
  bool dropped_ = false;  // events_ lost its oldest ones
  bool closed_ = false;
};

}  // namespace semmap::server
