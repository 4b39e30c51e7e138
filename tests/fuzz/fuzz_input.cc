#include "tests/fuzz/fuzz_input.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <system_error>

namespace hairlab::fuzz {
namespace {

namespace fs = std::filesystem;

// Removed at exit; a crash leaves it behind (a few bytes in /dev/shm or /tmp).
struct PrivateDir {
  fs::path path;
  PrivateDir() {
    const fs::path root = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    path = root / ("hairlab_fuzz_" + std::to_string(getpid()));
    fs::create_directories(path);
  }
  ~PrivateDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

fs::path WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  static PrivateDir dir;
  const fs::path p = dir.path / name;
  // Unlink first: rewriting a file that holds data in place costs a flush on
  // some file systems (ext4's auto_da_alloc) at every execution.
  std::error_code ec;
  fs::remove(p, ec);
  FILE* f = std::fopen(p.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return p;
}

}  // namespace hairlab::fuzz
