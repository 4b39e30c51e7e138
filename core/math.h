// Small numeric helpers used across the modules: medians and the
// degree/radian conversion (options and reports are in degrees, the code
// works in radians).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace hairlab {

inline constexpr double kPi = M_PI;

// Degrees to radians and back, in double. The expression order (x * pi / 180)
// is fixed so that every caller rounds alike.
constexpr double Radians(double degrees) { return degrees * M_PI / 180.0; }
constexpr double Degrees(double radians) { return radians * 180.0 / M_PI; }

// The median (the mean of the two middle values when the count is even);
// NaN when `values` is empty.
template <class T>
double Median(std::vector<T> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + mid));
  return m;
}

// The upper median: the element at index size/2 in sorted order (no
// averaging, so it is always one of the values). `values` must not be empty.
template <class T>
T MedianHigh(std::vector<T> values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  return values[mid];
}

}  // namespace hairlab
