#include "core/error.h"

// Error is header-only; this file keeps the one-library-per-folder source list
// uniform and gives the vtable a home.
namespace hairlab {}  // namespace hairlab
