// Private to the perception library: not installed.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace enclose::perception {

/// The upper median of a non-empty list (the middle element of an odd count, the upper of
/// the two middle ones of an even count), found in linear time.
template <typename T>
T upper_median(std::vector<T> values) {
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace enclose::perception
