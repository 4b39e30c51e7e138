// Threading. All parallel work goes through ParallelFor (TBB underneath), and
// the thread count is set once per process with SetThreadCount (`--threads`).
// Work items must not share random generators (see rng.h), so results do not
// depend on the thread count.
#pragma once

#include <cstdint>
#include <functional>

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

}  // namespace hairlab
