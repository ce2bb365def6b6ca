// The bus load of a calibration batch (gateway/bus_plan.hpp).
#include "gateway/bus_plan.hpp"

#include <array>

#include "protocol/bus_load.hpp"

namespace inclino::gateway {

namespace P = protocol;

BusPlan bus_of(const BusPlanInput& in, int raw_divider, bool quiet) {
  BusPlan plan;
  plan.raw_divider = raw_divider < 1 ? 1 : raw_divider;
  plan.quiet = quiet;
  plan.raw_hz = in.odr_hz / plan.raw_divider;
  const double sdo_per_s = 2.0 + (in.capture_s > 0 ? 20.0 / in.capture_s : 0.0);
  const std::array<P::FrameRate, 5> frames = {{
      {false, 8, plan.raw_hz},
      {false, 8, quiet || in.tilt_period_ms <= 0 ? 0.0 : 1000.0 / in.tilt_period_ms},
      {false, 8, quiet || in.accel_period_ms <= 0 ? 0.0 : 1000.0 / in.accel_period_ms},
      {false, 1, in.heartbeat_ms <= 0 ? 0.0 : 1000.0 / in.heartbeat_ms},
      {false, 8, sdo_per_s},
  }};
  const auto one = P::bus_load(frames, P::Stuffing::kWorstCase);
  plan.frames_per_s = in.units * one.frames_per_s;
  plan.bits_per_s = in.units * one.bits_per_s;
  plan.load_percent = P::load_percent(plan.bits_per_s, in.bit_rate_bps);
  plan.fits = plan.load_percent <= in.max_load_percent;
  return plan;
}

BusPlan plan_bus(const BusPlanInput& in) {
  const bool quiet = in.units > 1;
  BusPlan plan;
  for (int divider = 1; divider <= 100; ++divider) {
    plan = bus_of(in, divider, quiet);
    if (plan.fits) break;
  }
  return plan;
}

}  // namespace inclino::gateway
