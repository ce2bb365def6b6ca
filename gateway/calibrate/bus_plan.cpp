// The bus load of a calibration batch (gateway/calibrate/bus_plan.hpp).
#include "gateway/calibrate/bus_plan.hpp"

#include <array>
#include <cmath>
#include <optional>

#include "protocol/bus_load.hpp"

namespace inclino::gateway {

namespace P = protocol;

namespace {

P::BusLoad streams_of(const BusPlanInput& in, int raw_divider, bool tilt_on, bool accel_on) {
  const std::array<P::FrameRate, 4> frames = {{
      {false, 8, in.odr_hz / (raw_divider < 1 ? 1 : raw_divider)},
      {false, 8, !tilt_on || in.tilt_period_ms <= 0 ? 0.0 : 1000.0 / in.tilt_period_ms},
      {false, 8, !accel_on || in.accel_period_ms <= 0 ? 0.0 : 1000.0 / in.accel_period_ms},
      {false, 1, in.heartbeat_ms <= 0 ? 0.0 : 1000.0 / in.heartbeat_ms},
  }};
  return P::bus_load(frames, P::Stuffing::kWorstCase);
}

}  // namespace

double unit_stream_bits_per_s(const BusPlanInput& in, int raw_divider, bool tilt_on,
                              bool accel_on) {
  return streams_of(in, raw_divider, tilt_on, accel_on).bits_per_s;
}

BusPlan bus_of(const BusPlanInput& in, int raw_divider, bool quiet) {
  BusPlan plan;
  plan.raw_divider = raw_divider < 1 ? 1 : raw_divider;
  plan.quiet = quiet;
  plan.raw_hz = in.odr_hz / plan.raw_divider;
  const auto one = streams_of(in, plan.raw_divider, !quiet, !quiet);
  const double face_ends_busiest = in.capture_s > 0 ? std::ceil(1.0 / in.capture_s) : 0.0;
  const double face_ends_mean = in.capture_s > 0 ? 1.0 / in.capture_s : 0.0;
  const double sdo_bits = P::can_frame_bits(false, 8, P::Stuffing::kWorstCase);
  const auto sdo_frames = [](double face_ends) { return 2.0 + 20.0 * face_ends; };
  plan.stream_bits_per_s = in.units * one.bits_per_s;
  plan.frames_per_s = in.units * (one.frames_per_s + sdo_frames(face_ends_busiest));
  plan.bits_per_s = plan.stream_bits_per_s + in.units * sdo_frames(face_ends_busiest) * sdo_bits;
  plan.load_percent = P::load_percent(plan.bits_per_s, in.bit_rate_bps);
  plan.mean_load_percent = P::load_percent(
      plan.stream_bits_per_s + in.units * sdo_frames(face_ends_mean) * sdo_bits, in.bit_rate_bps);
  plan.fits = plan.load_percent <= in.max_load_percent;
  return plan;
}

BusPlan plan_bus(const BusPlanInput& in) {
  const bool quiet = in.units > 1;
  const double limit_bits_per_s = in.bit_rate_bps * in.max_load_percent / 100.0;
  std::optional<BusPlan> first_fit;
  for (int divider = 1; divider <= 100; ++divider) {
    const BusPlan plan = bus_of(in, divider, quiet);
    if (!plan.fits) continue;
    if (plan.stream_bits_per_s <= kMinSdoShare * limit_bits_per_s) return plan;
    if (!first_fit) first_fit = plan;
  }
  return first_fit ? *first_fit : bus_of(in, 100, quiet);
}

}  // namespace inclino::gateway
