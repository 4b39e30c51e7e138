// What every libFuzzer harness in tests/fuzz/ shares: the readers take paths,
// so an input is written to a file of a chosen name (the extension picks the
// format) in a folder private to the fuzzing process, in memory when /dev/shm
// exists.
//
// The contract a harness checks: a reader either returns or throws
// hairlab::Error (a message naming the file). Any other exception escapes the
// harness and libFuzzer reports it as a crash, as it does every sanitizer
// report (out-of-bounds access, overflow, leak) and every input that takes
// longer than -timeout or more memory than -rss_limit_mb.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace hairlab::fuzz {

// Writes `data` to <private folder>/<name> and returns that path.
std::filesystem::path WriteInput(const uint8_t* data, size_t size, const std::string& name);

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

#ifdef HAIRLAB_FUZZ_EXTENSION
// A harness built once per format (tests/fuzz/CMakeLists.txt passes the
// extension): the input as "input<extension>", which picks the reader.
inline std::filesystem::path WriteInputWithExtension(const uint8_t* data, size_t size) {
  return WriteInput(data, size, std::string("input") + HAIRLAB_FUZZ_EXTENSION);
}
#endif

}  // namespace hairlab::fuzz
