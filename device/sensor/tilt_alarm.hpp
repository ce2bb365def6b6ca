// Tilt alarm with hysteresis and debounce, per axis (time passed in):
//   raise:  |angle| >= limit                continuously for debounce_ms
//   clear:  |angle| < limit - hysteresis    continuously for debounce_ms
//           (the hysteresis counts at most half the limit, so the alarm can always clear)
// A limit of 0 disables that axis (its bit stays clear).
//
// Per sample both axes are compared on two lanes (calib/lanes2.hpp) against the
// thresholds configure() computes: wants_i = active_i ? |angle_i| < release_i : |angle_i| >=
// raise_i, with release_i = limit_i - min(hysteresis, limit_i / 2) (the expression of before, once
// per configuration instead of per sample) and raise_i = limit_i, or NaN for a disabled axis
// (limit <= 0 or NaN: every comparison false, so it never wants to raise; a disabled axis is
// never active, since configure() clears an axis whose limit changes). When neither axis wants a
// change, both pending debounces end (the common sample); otherwise update_axes() runs the
// debounce of each axis.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "calib/lanes2.hpp"

namespace inclino::device {

struct AlarmLimits {
  double pitch_limit_deg = 0;  // 0 = disabled
  double roll_limit_deg = 0;   // 0 = disabled
  double hysteresis_deg = 1;
  std::int64_t debounce_us = 200'000;
};

class TiltAlarm {
 public:
  // Replaces the limits; an axis whose limit changes starts over (cleared).
  void configure(const AlarmLimits& limits);
  // Feeds the current angles; returns the alarm bits (bit 0 pitch, bit 1 roll). Inline: the
  // device's pipeline calls it per sample.
  std::uint8_t update(double pitch_deg, double roll_deg, std::int64_t now_us) {
    return update(calib::lanes::make(pitch_deg, roll_deg), now_us);
  }
  // update() with (pitch, roll) in lanes 0 and 1.
  std::uint8_t update(calib::lanes::V2 deg, std::int64_t now_us);
  std::uint8_t bits() const { return active_; }

 private:
  // The debounce of each axis whose bit is set in `wants` (the others end their pending one).
  std::uint8_t update_axes(unsigned wants, std::int64_t now_us);

  AlarmLimits limits_;
  alignas(16) double raise_deg_[2] = {std::numeric_limits<double>::quiet_NaN(),
                                      std::numeric_limits<double>::quiet_NaN()};
  alignas(16) double release_deg_[2] = {0, 0};
  std::uint8_t active_ = 0;   // bit i: axis i (0 pitch, 1 roll) in alarm
  std::uint8_t pending_ = 0;  // bit i: axis i wants the opposite state since pending_since_us_[i]
  std::int64_t pending_since_us_[2] = {0, 0};
};

inline std::uint8_t TiltAlarm::update(calib::lanes::V2 deg, std::int64_t now_us) {
  using namespace calib::lanes;
  const V2 magnitude = abs(deg);
  const unsigned below = mask_bits(magnitude < load_aligned(release_deg_));
  const unsigned above = mask_bits(magnitude >= load_aligned(raise_deg_));
  const unsigned wants = (active_ & below) | (~active_ & above);
  if (wants == 0) [[likely]] {
    pending_ = 0;
    return active_;
  }
  return update_axes(wants, now_us);
}

}  // namespace inclino::device
