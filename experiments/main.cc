// hairlab: one executable, subcommands registered by experiments/cmd_*.cc.
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "experiments/command.h"

namespace {

// The images, clouds and strand arrays hairlab allocates are tens of MB
// each, and on a machine whose transparent huge pages are "madvise" every
// 4 KB page of them costs a page fault: about a tenth of a reconstruction's
// CPU time. glibc backs its large allocations with huge pages when its
// tunable glibc.malloc.hugetlb is 1, and reads its tunables only at start,
// so the process re-executes itself once with it added (the outputs do not
// change; HAIRLAB_NO_HUGEPAGES=1 keeps the system's setting).
//
// The same start sets two more of glibc's tunables, unless the user set
// them: blocks up to 32 MB come from the heap instead of their own mapping
// (glibc's default maps anything above 128 KB-32 MB afresh, and the kernel
// clears every page of each new mapping), and the heap is not trimmed back,
// so the per-image and per-stage buffers reuse pages already faulted in.
// Measured on the default scene (tune): evaluate at 100k strands 3.3 -> 1.6
// CPU s of system time at the same peak memory (2.17 GB), a sweep point's
// `reconstruct --metrics-only` 3.1 -> 3.0 CPU s.
void UseHugePagesForLargeAllocations(char** argv) {
  const char* off = std::getenv("HAIRLAB_NO_HUGEPAGES");
  if (off != nullptr && *off != '\0' && std::strcmp(off, "0") != 0) return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  std::string value = tunables != nullptr ? tunables : "";
  if (value.find("glibc.malloc.hugetlb") != std::string::npos) return;  // set: by us or the user
  auto add = [&value](const char* name, const char* setting) {
    if (value.find(name) != std::string::npos) return;  // the user's own setting wins
    value += value.empty() ? "" : ":";
    value += std::string(name) + "=" + setting;
  };
  add("glibc.malloc.hugetlb", "1");
  add("glibc.malloc.mmap_threshold", "33554432");
  add("glibc.malloc.trim_threshold", "4294967296");
  if (::setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  ::execv("/proc/self/exe", argv);  // returns only on failure: run as we are
}

}  // namespace

int main(int argc, char** argv) {
  UseHugePagesForLargeAllocations(argv);
  return hairlab::RunCommandLine(argc, argv);
}
