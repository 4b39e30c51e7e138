#include "core/fs.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "core/error.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {
std::atomic<uint64_t> g_counter{0};
}  // namespace

std::string ReadFileBytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) Fail(path.string(), ": no such file");
  if (fs::is_directory(path, ec)) Fail(path.string(), ": is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path.string(), ": cannot open for reading: ", std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) Fail(path.string(), ": cannot determine the file size");
  std::string bytes(static_cast<size_t>(size), '\0');
  in.seekg(0);
  if (size > 0 && !in.read(bytes.data(), size)) Fail(path.string(), ": read failed");
  return bytes;
}

fs::path TempSibling(const fs::path& path) {
  fs::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(g_counter++);
  return tmp;
}

void RemoveQuietly(const fs::path& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
}

void RenameOrFail(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) {
    RemoveQuietly(from);
    Fail(to.string(), ": cannot move the finished file into place: ", ec.message());
  }
}

void AtomicWriteFile(const fs::path& path, std::string_view bytes) {
  WriteAtomically(path, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) Fail(path.string(), ": cannot open for writing: ", std::strerror(errno));
    const size_t written = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
    const bool ok = written == bytes.size() && std::fflush(f) == 0;
    std::fclose(f);
    if (!ok) Fail(path.string(), ": write failed (disk full?)");
  });
}

StagingDir::StagingDir(fs::path target) : target_(std::move(target)) {
  if (target_.filename().empty()) target_ = target_.parent_path();  // "out/" -> "out"
  staging_ = TempSibling(target_);
  std::error_code ec;
  fs::create_directories(staging_, ec);
  if (ec) Fail(target_.string(), ": cannot create the output folder: ", ec.message());
}

StagingDir::~StagingDir() {
  if (!committed_) RemoveQuietly(staging_);
}

void StagingDir::Commit() {
  HAIRLAB_CHECK(!committed_, target_.string(), ": committed twice");
  std::error_code ec;
  if (fs::exists(target_, ec)) {
    // Move the old folder aside first so the target is never half old, half new.
    const fs::path old = TempSibling(target_);
    fs::rename(target_, old, ec);
    if (ec) Fail(target_.string(), ": cannot replace the existing folder: ", ec.message());
    RenameOrFail(staging_, target_);
    RemoveQuietly(old);
  } else {
    RenameOrFail(staging_, target_);
  }
  committed_ = true;
}

}  // namespace hairlab
