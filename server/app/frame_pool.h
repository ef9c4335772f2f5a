#pragma once
// The threads frames are processed on, at a lower CPU priority than the request threads, so that
// queries are answered at once even when frames keep every core busy.

#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "semmap/core/result.h"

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

/// Runs `job` on a worker of `pool` and waits for its answer; `on_start` as for post(). An
/// exception the job throws is answered as kInternal.
template <typename T>
Result<T> runOnPool(FramePool& pool, std::function<void()> on_start,
                    std::function<Result<T>()> job) {
  // Shared with the job: the worker may still be inside set_value when the caller returns.
  auto done = std::make_shared<std::promise<Result<T>>>();
  pool.post(std::move(on_start), [job = std::move(job), done] {
    try {
      done->set_value(job());
    } catch (const std::exception& e) {
      done->set_value(makeError(ErrorCode::kInternal, e.what()));
    }
  });
  return done->get_future().get();
}

}  // namespace semmap::server
