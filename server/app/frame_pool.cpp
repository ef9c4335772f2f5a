#include "frame_pool.h"

#include <sys/resource.h>
#include <unistd.h>

namespace semmap::server {

FramePool::FramePool(int threads, int nice) {
  for (int i = 0; i < threads; ++i) {
    workers_.emplace_back([this, nice] {
      if (nice != 0) ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice);
      run();
    });
  }
}

FramePool::~FramePool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void FramePool::post(std::function<void()> on_start, std::function<void()> job) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back({std::move(on_start), std::move(job)});
  }
  cv_.notify_one();
}

void FramePool::run() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) return;
      jobs_.front().first();
      job = std::move(jobs_.front().second);
      jobs_.pop_front();
    }
    job();
  }
}

}  // namespace semmap::server
