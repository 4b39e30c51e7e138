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
void UseHugePagesForLargeAllocations(char** argv) {
  const char* off = std::getenv("HAIRLAB_NO_HUGEPAGES");
  if (off != nullptr && *off != '\0' && std::strcmp(off, "0") != 0) return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  const std::string current = tunables != nullptr ? tunables : "";
  if (current.find("glibc.malloc.hugetlb") != std::string::npos) return;  // set: by us or the user
  const std::string value = current.empty() ? "glibc.malloc.hugetlb=1"
                                            : current + ":glibc.malloc.hugetlb=1";
  if (::setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  ::execv("/proc/self/exe", argv);  // returns only on failure: run as we are
}

}  // namespace

int main(int argc, char** argv) {
  UseHugePagesForLargeAllocations(argv);
  return hairlab::RunCommandLine(argc, argv);
}
