// Tilt alarm with hysteresis and debounce, per axis (time passed in):
//   raise:  |angle| >= limit                continuously for debounce_ms
//   clear:  |angle| < limit - hysteresis    continuously for debounce_ms
//           (the hysteresis counts at most half the limit, so the alarm can always clear)
// A limit of 0 disables that axis (its bit stays clear).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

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
  std::uint8_t update(double pitch_deg, double roll_deg, std::int64_t now_us);
  std::uint8_t bits() const;

 private:
  struct Axis {
    bool active = false;
    bool pending = false;  // the opposite condition holds, since pending_since_us
    std::int64_t pending_since_us = 0;
    void update(double angle_deg, double limit_deg, double hysteresis_deg, std::int64_t debounce_us,
                std::int64_t now_us);
  };
  AlarmLimits limits_;
  Axis pitch_, roll_;
};

inline void TiltAlarm::Axis::update(double angle_deg, double limit_deg, double hysteresis_deg,
                                    std::int64_t debounce_us, std::int64_t now_us) {
  if (limit_deg <= 0) {
    *this = Axis{};
    return;
  }
  const double magnitude = std::fabs(angle_deg);
  // A hysteresis as large as the limit would latch the alarm for ever: at most half the limit.
  const double release_deg = limit_deg - std::min(hysteresis_deg, limit_deg / 2);
  const bool wants_change = active ? magnitude < release_deg : magnitude >= limit_deg;
  if (!wants_change) {
    pending = false;
    return;
  }
  if (!pending) {
    pending = true;
    pending_since_us = now_us;
  }
  if (now_us - pending_since_us >= debounce_us) {
    active = !active;
    pending = false;
  }
}

inline std::uint8_t TiltAlarm::update(double pitch_deg, double roll_deg, std::int64_t now_us) {
  pitch_.update(pitch_deg, limits_.pitch_limit_deg, limits_.hysteresis_deg, limits_.debounce_us,
                now_us);
  roll_.update(roll_deg, limits_.roll_limit_deg, limits_.hysteresis_deg, limits_.debounce_us,
               now_us);
  return bits();
}

inline std::uint8_t TiltAlarm::bits() const {
  return static_cast<std::uint8_t>((pitch_.active ? 1u : 0u) | (roll_.active ? 2u : 0u));
}

}  // namespace inclino::device
