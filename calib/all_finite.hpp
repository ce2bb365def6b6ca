// v.allFinite() for a 3-vector in fewer instructions (per sample): x - x is +0 for a
// finite x and NaN for an infinite or NaN one, so the sum (x - x) + (y - y) + (z - z), in any
// order, is +0 exactly when all three are finite and NaN otherwise (0 + NaN is NaN; no infinity
// can arise). One subtraction of the vector, one sum, one comparison instead of three of each.
#pragma once

#include <Eigen/Core>

namespace inclino::calib {

// True when every component of v is finite (Eigen's allFinite()).
inline bool all_finite(const Eigen::Vector3d& v) {
  return (v - v).sum() == 0.0;
}

}  // namespace inclino::calib
