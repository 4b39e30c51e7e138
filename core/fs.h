// File-system helpers that keep outputs whole: everything hairlab writes goes
// to a temporary name beside the target and is renamed when complete, so a
// crash or SIGKILL never leaves a half-written file under the real name.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace hairlab {

// Reads a whole file; throws Error naming the path when missing or unreadable.
std::string ReadFileBytes(const std::filesystem::path& path);

// Writes `bytes` to `path.tmp-<pid>-<n>` and renames it onto `path`.
void AtomicWriteFile(const std::filesystem::path& path, std::string_view bytes);

// A unique temporary sibling name for `path` (same folder, so rename is atomic).
std::filesystem::path TempSibling(const std::filesystem::path& path);

// Calls write(tmp) with a temporary sibling path, then renames tmp onto path.
// Removes tmp if write throws. Parent folders are created.
template <class WriteFn>
void WriteAtomically(const std::filesystem::path& path, WriteFn&& write);

// A folder built under a temporary name and moved into place by Commit():
// a capture or reconstruction is either complete under its name or absent.
// If the target exists, Commit() replaces it. Without Commit() the staging
// folder is removed.
class StagingDir {
 public:
  explicit StagingDir(std::filesystem::path target);
  ~StagingDir();
  StagingDir(const StagingDir&) = delete;
  StagingDir& operator=(const StagingDir&) = delete;

  const std::filesystem::path& path() const { return staging_; }
  const std::filesystem::path& target() const { return target_; }
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path staging_;
  bool committed_ = false;
};

// ---- implementation ----

void RemoveQuietly(const std::filesystem::path& path);
void RenameOrFail(const std::filesystem::path& from, const std::filesystem::path& to);

template <class WriteFn>
void WriteAtomically(const std::filesystem::path& path, WriteFn&& write) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path tmp = TempSibling(path);
  try {
    write(tmp);
  } catch (...) {
    RemoveQuietly(tmp);
    throw;
  }
  RenameOrFail(tmp, path);
}

}  // namespace hairlab
