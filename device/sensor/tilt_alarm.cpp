#include "device/sensor/tilt_alarm.hpp"

// update() and bits() are inline in the header (called per sample by the pipeline).

namespace inclino::device {

void TiltAlarm::configure(const AlarmLimits& limits) {
  const double limit[2] = {limits.pitch_limit_deg, limits.roll_limit_deg};
  const double before[2] = {limits_.pitch_limit_deg, limits_.roll_limit_deg};
  for (int i = 0; i < 2; ++i) {
    const auto bit = static_cast<std::uint8_t>(1u << i);
    if (limit[i] != before[i]) {  // starts over, cleared
      active_ &= static_cast<std::uint8_t>(~bit);
      pending_ &= static_cast<std::uint8_t>(~bit);
      pending_since_us_[i] = 0;
    }
    // A hysteresis as large as the limit would latch the alarm for ever: at most half the limit.
    release_deg_[i] = limit[i] - std::min(limits.hysteresis_deg, limit[i] / 2);
    raise_deg_[i] = limit[i] > 0 ? limit[i] : std::numeric_limits<double>::quiet_NaN();
  }
  limits_ = limits;
}

std::uint8_t TiltAlarm::update_axes(unsigned wants, std::int64_t now_us) {
  for (int i = 0; i < 2; ++i) {
    const auto bit = static_cast<std::uint8_t>(1u << i);
    if (!(wants & bit)) {
      pending_ &= static_cast<std::uint8_t>(~bit);
      continue;
    }
    if (!(pending_ & bit)) {
      pending_ |= bit;
      pending_since_us_[i] = now_us;
    }
    if (now_us - pending_since_us_[i] >= limits_.debounce_us) {
      active_ ^= bit;
      pending_ &= static_cast<std::uint8_t>(~bit);
    }
  }
  return active_;
}

}  // namespace inclino::device
