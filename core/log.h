// Logging to stderr (and optionally a log file). Timings and diagnostics go
// here, never into a capture's data files, so captures compare byte for byte.
#pragma once

#include <filesystem>
#include <string>

#include "core/error.h"

namespace hairlab {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
// Also appends every message to `path` (empty path: stop).
void SetLogFile(const std::filesystem::path& path);
void LogMessage(LogLevel level, const std::string& message);

template <class... Args>
void LogInfo(const Args&... args) {
  if (GetLogLevel() <= LogLevel::kInfo) LogMessage(LogLevel::kInfo, StrCat(args...));
}
template <class... Args>
void LogWarning(const Args&... args) {
  if (GetLogLevel() <= LogLevel::kWarning) LogMessage(LogLevel::kWarning, StrCat(args...));
}
template <class... Args>
void LogDebug(const Args&... args) {
  if (GetLogLevel() <= LogLevel::kDebug) LogMessage(LogLevel::kDebug, StrCat(args...));
}

}  // namespace hairlab
