#include "core/parallel.h"

#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include "core/error.h"

namespace hairlab {
namespace {
std::mutex g_mutex;
std::unique_ptr<tbb::global_control> g_control;
int g_threads = 0;
}  // namespace

void SetThreadCount(int threads) {
  HAIRLAB_CHECK(threads >= 0 && threads <= 1024, "--threads must be in [0, 1024], got ", threads);
  std::lock_guard<std::mutex> lock(g_mutex);
  g_control.reset();
  g_threads = threads;
  if (threads > 0) {
    g_control = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  }
}

int ThreadCount() {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_threads > 0) return g_threads;
  return static_cast<int>(tbb::global_control::active_value(
      tbb::global_control::max_allowed_parallelism));
}

void ParallelForRange(int64_t begin, int64_t end, int64_t grain,
                      const std::function<void(int64_t, int64_t)>& fn) {
  if (end <= begin) return;
  if (grain < 1) grain = 1;
  if (end - begin <= grain) {
    fn(begin, end);
    return;
  }
  tbb::parallel_for(tbb::blocked_range<int64_t>(begin, end, static_cast<size_t>(grain)),
                    [&](const tbb::blocked_range<int64_t>& r) { fn(r.begin(), r.end()); });
}

void ParallelTasks(const std::vector<std::function<void()>>& tasks) {
  std::vector<std::exception_ptr> errors(tasks.size());
  ParallelFor(0, static_cast<int64_t>(tasks.size()), [&](int64_t i) {
    try {
      tasks[i]();
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

struct BackgroundTasks::Impl {
  tbb::task_group group;
  std::mutex mutex;
  std::deque<std::exception_ptr> errors;  // one per task, in start order
};

BackgroundTasks::BackgroundTasks() : impl_(std::make_unique<Impl>()) {}

BackgroundTasks::~BackgroundTasks() {
  try {
    impl_->group.wait();
  } catch (...) {
  }
}

void BackgroundTasks::Run(std::function<void()> task) {
  std::exception_ptr* slot;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    slot = &impl_->errors.emplace_back();  // deque: earlier slots stay put
  }
  impl_->group.run([task = std::move(task), slot, impl = impl_.get()] {
    try {
      task();
    } catch (...) {
      std::lock_guard<std::mutex> lock(impl->mutex);
      *slot = std::current_exception();
    }
  });
}

void BackgroundTasks::Wait() {
  impl_->group.wait();
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (auto& e : impl_->errors)
    if (e) {
      const std::exception_ptr first = e;
      impl_->errors.clear();
      std::rethrow_exception(first);
    }
  impl_->errors.clear();
}

}  // namespace hairlab
