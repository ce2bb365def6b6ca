// Stillness: mean m and variance v follow each sample a with alpha = 1 - exp(-dt / tau):
//   v += alpha * (|a - m|^2 - v),  m += alpha * (a - m).
// Quiet while sqrt(v) < still_mg and the mean stays within still_mg of where the quiet period
// began (catches slow rotations the dispersion alone would miss); motion when sqrt(v) > motion_mg.
// Jump (jump_mg > 0 and |a - m| > jump_mg): m = a, v = motion_mg^2, motion. After a step of D the
// plain filter needs tau * ln(alpha D^2 / still_mg^2) (~2 s for 2 g at tau 0.25 s, 100 Hz) to go
// quiet; after a jump, v falls from motion_mg^2 to still_mg^2 in tau * ln(motion^2 / still^2)
// (0.35 s for 16 / 8 mg). A continuous rotation keeps jumping (the lag of m is omega * tau), so it
// stays motion.
#include "calib/stillness.hpp"

#include <cmath>

// update() is inline in the header (called per sample by the device's pipeline).

namespace inclino::calib {

StillnessDetector::StillnessDetector(const StillnessConfig& config) : cfg_(config) {
  // f(v) = dispersion_mg() of a variance v (and the drift of a squared distance): monotone.
  const auto f = [](double v) { return 1000.0 * std::sqrt(v); };
  const double motion = cfg_.motion_mg, still = cfg_.still_mg;
  sq_above_motion_ = least_true([&](double v) { return f(v) > motion; });
  sq_from_motion_ = least_true([&](double v) { return f(v) >= motion; });
  sq_from_still_ = least_true([&](double v) { return !(f(v) < still); });
}

void StillnessDetector::reset() {
  primed_ = false;
  still_ = false;
  mean_.setZero();
  anchor_.setZero();
  var_g2_ = 0.0;
  quiet_s_ = 0.0;
}

}  // namespace inclino::calib
