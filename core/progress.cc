#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace hairlab {
namespace {
std::atomic<bool> g_enabled{true};
}  // namespace

void SetProgressEnabled(bool enabled) { g_enabled = enabled; }

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_),
      enabled_(g_enabled && isatty(STDERR_FILENO) != 0) {}

Progress::~Progress() { Finish(); }

void Progress::Add(int64_t n) {
  const int64_t done = done_.fetch_add(n) + n;
  (void)done;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  last_draw_ = now;
  Draw(false);
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) Draw(true);
}

void Progress::Draw(bool final_line) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int64_t done = done_.load();
  const double fraction = total_ > 0 ? std::min(1.0, static_cast<double>(done) / total_) : 0.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  const double left = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
  std::fprintf(stderr, "\r%s [%s] %3.0f%%  %.1fs elapsed, %.1fs left   %s", label_.c_str(), bar,
               100.0 * fraction, elapsed, final_line ? 0.0 : left, final_line ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace hairlab
