#pragma once
// Turn-taking within one session: every change takes a ticket when it arrives and applies when
// its turn comes, so that changes apply in arrival order while their decoding runs in parallel.

#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace semmap::server {

class Turnstile {
 public:
  std::uint64_t take() {
    std::lock_guard lock(mutex_);
    return next_++;
  }
  void wait(std::uint64_t ticket) {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return serving_ == ticket; });
  }
  void done() {
    {
      std::lock_guard lock(mutex_);
      ++serving_;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::uint64_t next_ = 0;
  std::uint64_t serving_ = 0;
};

/// One ticket: wait() for the turn; the destructor waits too if needed, then passes the turn on.
class Turn {
 public:
  explicit Turn(Turnstile& t) : t_(t), ticket_(t.take()) {}
  ~Turn() {
    wait();
    t_.done();
  }
  Turn(const Turn&) = delete;
  Turn& operator=(const Turn&) = delete;
  void wait() {
    if (!waited_) t_.wait(ticket_);
    waited_ = true;
  }

 private:
  Turnstile& t_;
  std::uint64_t ticket_;
  bool waited_ = false;
};

}  // namespace semmap::server
