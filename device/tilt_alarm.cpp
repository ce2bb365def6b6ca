#include "device/tilt_alarm.hpp"

// update() and bits() are inline in the header (called per sample by the pipeline).

namespace inclino::device {

void TiltAlarm::configure(const AlarmLimits& limits) {
  if (limits.pitch_limit_deg != limits_.pitch_limit_deg) pitch_ = Axis{};
  if (limits.roll_limit_deg != limits_.roll_limit_deg) roll_ = Axis{};
  limits_ = limits;
}

}  // namespace inclino::device
