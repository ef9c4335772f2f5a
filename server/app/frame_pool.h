#pragma once
// The threads frames are processed on, at a lower CPU priority than the request threads, so that
// queries are answered at once even when frames keep every core busy.

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace semmap::server {

class FramePool {
 public:
  /// `nice`: the workers' nice value (Linux, per thread); a failure leaves the default.
  FramePool(int threads, int nice);
  /// Finishes the jobs already queued.
  ~FramePool();
  FramePool(const FramePool&) = delete;
  FramePool& operator=(const FramePool&) = delete;

  /// Queues `job`; `on_start` runs under the queue's lock just before the job, in queue order.
  void post(std::function<void()> on_start, std::function<void()> job);

 private:
  void run();

  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::pair<std::function<void()>, std::function<void()>>> jobs_;
  std::vector<std::thread> workers_;
  bool stopping_ = false;
};

}  // namespace semmap::server
