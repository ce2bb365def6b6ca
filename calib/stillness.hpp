// Stillness detector for calibration captures (in the spirit of PX4's detect_orientation):
// an exponential mean of the reading, the exponential RMS of the deviation from it, and
// hysteresis between a "quiet" and a "motion" threshold. Time is passed in with each sample.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "calib/all_finite.hpp"
#include "calib/always_inline.hpp"
#include "calib/exact_threshold.hpp"

namespace inclino::calib {

struct StillnessConfig {
  double time_constant_s = 0.25;  // of the exponential mean and dispersion
  double still_mg = 8.0;          // dispersion (and drift of the mean) below this is quiet
  double motion_mg = 16.0;        // dispersion above this is motion; in between keeps the state
  double min_still_s = 2.0;       // quiet this long before still() becomes true
  // A reading farther than this from the mean is a jump (a face change, a knock): the mean
  // restarts at the reading and the dispersion at motion_mg, so the memory of the old face is
  // gone at once instead of decaying for ~8 time constants. 0 disables (the original detector).
  double jump_mg = 0.0;
};

class StillnessDetector {
 public:
  explicit StillnessDetector(const StillnessConfig& config = {});

  // Feeds one reading in g (raw normalized with the nominal sensitivity is fine) taken dt_s
  // after the previous one. Non-finite readings and dt_s <= 0 count as motion.
  // Inline: the device's pipeline calls it per sample.
  void update(const Eigen::Vector3d& accel_g, double dt_s);
  // update() for a caller whose dt_s is always finite and > 0 (the device's pipeline): the same
  // state changes without the test of dt_s.
  void update_valid_dt(const Eigen::Vector3d& accel_g, double dt_s);
  // True once quiet for min_still_s, until the dispersion exceeds motion_mg.
  bool still() const { return still_; }
  // Exponential RMS deviation from the exponential mean, in mg.
  double dispersion_mg() const;
  // Time the signal has been continuously quiet, in s.
  double quiet_s() const { return quiet_s_; }
  Eigen::Vector3d mean_g() const { return mean_; }
  // Forgets everything (as after construction).
  void reset();

 private:
  void restart_quiet();

  StillnessConfig cfg_;
  bool primed_ = false;
  bool still_ = false;
  Eigen::Vector3d mean_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d anchor_ = Eigen::Vector3d::Zero();  // mean when the quiet period began
  double var_g2_ = 0.0;
  double quiet_s_ = 0.0;
  double alpha_dt_s_ = 0.0, alpha_ = 0.0;  // alpha for the last dt (the ODR's: exp once)
  // The thresholds on the squares (calib/exact_threshold.hpp), f(v) = 1000 sqrt(v) in mg:
  //   f(v) > motion_mg <=> v >= sq_above_motion_,  f(v) >= motion_mg <=> v >= sq_from_motion_,
  //   f(v) < still_mg <=> v < sq_from_still_.
  double sq_above_motion_ = 0.0, sq_from_motion_ = 0.0, sq_from_still_ = 0.0;
};

inline double StillnessDetector::dispersion_mg() const {
  return 1000.0 * std::sqrt(var_g2_);
}

inline void StillnessDetector::restart_quiet() {
  quiet_s_ = 0.0;
  anchor_ = mean_;
}

// The equations are at the top of calib/stillness.cpp.
INCLINO_ALWAYS_INLINE void StillnessDetector::update(const Eigen::Vector3d& a, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) [[unlikely]] {
    still_ = false;
    restart_quiet();
    return;
  }
  update_valid_dt(a, dt_s);
}

INCLINO_ALWAYS_INLINE void StillnessDetector::update_valid_dt(const Eigen::Vector3d& a,
                                                              double dt_s) {
  if (!all_finite(a)) [[unlikely]] {
    still_ = false;
    restart_quiet();
    return;
  }
  if (!primed_) [[unlikely]] {
    primed_ = true;
    mean_ = a;
    var_g2_ = 0.0;
    restart_quiet();
    return;
  }
  if (cfg_.jump_mg > 0.0 && 1000.0 * (a - mean_).norm() > cfg_.jump_mg) {
    mean_ = a;
    var_g2_ = 1e-6 * cfg_.motion_mg * cfg_.motion_mg;
    still_ = false;
    restart_quiet();
    return;
  }
  if (dt_s != alpha_dt_s_) [[unlikely]] {
    alpha_dt_s_ = dt_s;
    alpha_ = 1.0 - std::exp(-dt_s / cfg_.time_constant_s);
  }
  const double alpha = alpha_;
  var_g2_ += alpha * ((a - mean_).squaredNorm() - var_g2_);
  mean_ += alpha * (a - mean_);
  // dispersion_mg() = f(var_g2_) and the drift 1000 |mean - anchor| = f(drift_g2), f(v) =
  // 1000 sqrt(v), compared through the squares (the thresholds' comment): no square root.
  // drift_g2 is a sum of squares (>= +0 or NaN); var_g2_ is too with alpha in [0, 1], and a
  // negative one (f NaN: every comparison false) is kept out of the "below" test explicitly.
  const double drift_g2 = (mean_ - anchor_).squaredNorm();
  if (var_g2_ >= sq_above_motion_) {  // dispersion > motion_mg
    still_ = false;
    restart_quiet();
  } else if (var_g2_ < sq_from_still_ && var_g2_ >= 0.0 &&
             drift_g2 < sq_from_still_) {  // both < still_mg
    quiet_s_ += dt_s;
    if (quiet_s_ >= cfg_.min_still_s) still_ = true;
  } else if (!still_ || drift_g2 >= sq_from_motion_) {  // drift >= motion_mg
    // In the hysteresis band: a still state holds, a pending quiet period starts over.
    still_ = false;
    restart_quiet();
  }
}

}  // namespace inclino::calib
