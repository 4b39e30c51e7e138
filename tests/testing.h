// Test utilities: where the external data is, scratch folders, and the
// hairlab executable for end-to-end tests.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab::testing {

// ../shared/data beside the checkout (or $HAIRLAB_DATA); empty when absent.
std::filesystem::path SharedDataDir();

// Skips the current test with a message when ../shared/data is absent.
#define HAIRLAB_REQUIRE_SHARED_DATA()                                                 \
  do {                                                                                \
    if (::hairlab::testing::SharedDataDir().empty())                                  \
      GTEST_SKIP() << "../shared/data is absent (set HAIRLAB_DATA to point at it)";   \
  } while (0)

// The message of the hairlab::Error that fn() throws; empty when it throws none.
template <class Fn>
std::string ErrorOf(Fn&& fn) {
  try {
    fn();
  } catch (const ::hairlab::Error& e) {
    return e.what();
  }
  return "";
}

// Expects `stmt` to throw a hairlab::Error whose message contains `needle`
// (errors must name the file or option, so tests check the words, not just the throw).
#define EXPECT_ERROR_HAS(stmt, needle)                                                      \
  do {                                                                                      \
    const std::string message_ = ::hairlab::testing::ErrorOf([&] { stmt; });                \
    EXPECT_NE(message_.find(needle), std::string::npos)                                     \
        << "expected an error containing '" << (needle) << "', got '" << message_ << "'";   \
  } while (0)

// The project's source folder (for scenes/ and other bundled files).
std::filesystem::path SourceDir();

// A fresh folder under the system temp dir, removed when the object dies.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Path of the built `hairlab` executable ($HAIRLAB_BIN, set by CTest).
std::filesystem::path HairlabBinary();
// Runs `hairlab <args>` capturing stdout+stderr into *output; returns the exit code.
int RunHairlab(const std::string& args, std::string* output);
// The same for another built executable (`program` is its path).
int RunProgram(const std::filesystem::path& program, const std::string& args,
               std::string* output);

}  // namespace hairlab::testing
