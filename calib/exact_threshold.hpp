// A comparison of f(v) with a constant as a comparison of v itself, exact for every v (a
// square root per sample replaced by a comparison of the squared quantity):
//
//   f monotone: v1 <= v2 implies f(v1) <= f(v2) on [+0, +inf] (e.g. f(v) = 1000 * sqrt(v) in
//   double arithmetic: sqrt and the product by a positive constant are correctly rounded, and
//   rounding to nearest is monotone). Then for a constant m the sets {v : f(v) > m},
//   {v : f(v) >= m} and {v : !(f(v) < m)} are upper sets of [+0, +inf]: [t, +inf] with
//   t = least_true(predicate), found by bisection on the bit patterns (ordered as the values for
//   doubles >= +0). So for every v in [+0, +inf]:
//     f(v) > m   <=>  v >= least_true(f(v) > m)
//     f(v) >= m  <=>  v >= least_true(f(v) >= m)
//     f(v) < m   <=>  v <  least_true(!(f(v) < m))
//   and for v NaN (f(NaN) NaN) both sides are false. When no double satisfies the predicate,
//   least_true is NaN and "v >= NaN" is false, as f(v) > m was. -0 compares as +0 on both sides
//   when f(-0) = -0 (sqrt(-0) = -0). Negative v (f(v) NaN) are outside: callers show v >= 0.
#pragma once

#include <bit>
#include <cstdint>
#include <limits>

namespace inclino::calib {

// The least double t in [+0, +inf] with pred(t), for pred false below some t and true from t on;
// NaN when pred(+inf) is false. 64 calls of pred (configuration time, not per sample).
template <class Pred>
double least_true(Pred pred) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (!pred(kInf)) return std::numeric_limits<double>::quiet_NaN();
  std::uint64_t lo = 0, hi = std::bit_cast<std::uint64_t>(kInf);  // pred(hi), lo unknown
  if (pred(0.0)) return 0.0;
  // Invariant: !pred(lo), pred(hi).
  while (hi - lo > 1) {
    const std::uint64_t mid = lo + (hi - lo) / 2;
    if (pred(std::bit_cast<double>(mid)))
      hi = mid;
    else
      lo = mid;
  }
  return std::bit_cast<double>(hi);
}

}  // namespace inclino::calib
