#include "core/units.h"

#include "core/error.h"

namespace hairlab {

double MetresPerUnit(std::string_view unit, std::string_view what) {
  if (unit == "m") return 1.0;
  if (unit == "cm") return 0.01;
  if (unit == "mm") return 0.001;
  Fail(what, " must be m, cm or mm, got '", unit, "'");
}

}  // namespace hairlab
