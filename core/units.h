// Length units on the command line and in files: "m", "cm" or "mm". Inside
// the code everything is SI (metres); strand files carry no units, so the
// caller says what a file's unit is.
#pragma once

#include <string_view>

namespace hairlab {

// Metres per unit: "m" -> 1, "cm" -> 0.01, "mm" -> 0.001. `what` names the
// option in the error ("--units must be m, cm or mm, got 'in'").
double MetresPerUnit(std::string_view unit, std::string_view what = "unit");

}  // namespace hairlab
