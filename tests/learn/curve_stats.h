// Summaries of a training curve (one value per epoch or iteration) for the learn tests' progress checks.
#pragma once

#include <vector>

namespace gradnav::learn::test {

// The mean of curve[lo, hi), lo < hi.
inline double mean_over(const std::vector<double>& curve, int lo, int hi) {
  double s = 0;
  for (int i = lo; i < hi; ++i) s += curve[i];
  return s / (hi - lo);
}

}  // namespace gradnav::learn::test
