#include "tests/testing.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace fs = std::filesystem;

namespace hairlab::testing {

fs::path SourceDir() { return fs::path(HAIRLAB_SOURCE_DIR); }

fs::path SharedDataDir() {
  if (const char* env = std::getenv("HAIRLAB_DATA"); env != nullptr && *env != '\0') {
    return fs::is_directory(env) ? fs::path(env) : fs::path();
  }
  const fs::path dir = SourceDir().parent_path() / "shared" / "data";
  std::error_code ec;
  return fs::is_directory(dir, ec) ? fs::weakly_canonical(dir) : fs::path();
}

ScratchDir::ScratchDir() {
  static std::atomic<int> counter{0};
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info != nullptr ? std::string(info->test_suite_name()) + "." + info->name()
                                     : std::string("scratch");
  for (char& c : name)
    if (c == '/') c = '_';
  path_ = fs::temp_directory_path() /
          ("hairlab-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" + name);
  fs::remove_all(path_);
  fs::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  if (std::getenv("HAIRLAB_KEEP_SCRATCH") == nullptr) fs::remove_all(path_, ec);
}

fs::path HairlabBinary() {
  if (const char* env = std::getenv("HAIRLAB_BIN"); env != nullptr && *env != '\0') return env;
  return fs::current_path() / "hairlab";
}

int RunHairlab(const std::string& args, std::string* output) {
  return RunProgram(HairlabBinary(), args, output);
}

int RunProgram(const std::filesystem::path& program, const std::string& args,
               std::string* output) {
  const std::string command = program.string() + " " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buffer;
  std::string text;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) text.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  if (output != nullptr) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace hairlab::testing
