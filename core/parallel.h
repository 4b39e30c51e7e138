// Threading. All parallel work goes through ParallelFor (TBB underneath), and
// the thread count is set once per process with SetThreadCount (`--threads`).
// Work items must not share random generators (see rng.h), so results do not
// depend on the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace hairlab {

// 0 = all hardware threads.
void SetThreadCount(int threads);
int ThreadCount();

// Calls fn(begin, end) on disjoint subranges covering [begin, end).
void ParallelForRange(int64_t begin, int64_t end, int64_t grain,
                      const std::function<void(int64_t, int64_t)>& fn);

// Calls fn(i) for every i in [begin, end).
template <class Fn>
void ParallelFor(int64_t begin, int64_t end, Fn&& fn, int64_t grain = 1) {
  ParallelForRange(begin, end, grain, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) fn(i);
  });
}

// Runs independent tasks side by side; an exception (a full disk, a bad
// path) is carried out of the workers and the first in task order rethrown
// once every task has finished.
void ParallelTasks(const std::vector<std::function<void()>>& tasks);

// Tasks started now that run on the same threads beside the caller's own
// work (a pipeline writing one stage's files while it computes the next).
// Wait() returns when every task has run and rethrows the first failure in
// start order; the destructor waits too (dropping errors), so nothing a task
// refers to is destroyed under it: declare it after what its tasks use.
class BackgroundTasks {
 public:
  BackgroundTasks();
  ~BackgroundTasks();
  BackgroundTasks(const BackgroundTasks&) = delete;
  BackgroundTasks& operator=(const BackgroundTasks&) = delete;
  void Run(std::function<void()> task);
  void Wait();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hairlab
