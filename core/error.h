// Errors. Bad input and bad options throw hairlab::Error with a message that
// names the file or option and what was expected; the command layer prints it
// on one line and exits non-zero, and a sweep records it as a failed point and
// goes on (COLMAP's lesson: a check that aborts kills the caller's whole run).
// Internal invariants may still assert.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace hairlab {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Concatenates anything streamable: StrCat("expected ", n, " points").
template <class... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

template <class... Args>
[[noreturn]] void Fail(const Args&... args) {
  throw Error(StrCat(args...));
}

}  // namespace hairlab

// HAIRLAB_CHECK(n > 0, file, ": expected a positive count, got ", n);
#define HAIRLAB_CHECK(cond, ...)                   \
  do {                                             \
    if (!(cond)) ::hairlab::Fail(__VA_ARGS__);     \
  } while (0)
