#include "protocol/frames.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>

#include "calib/lanes2.hpp"

#include "protocol/e2e.hpp"
#include "protocol/scaling.hpp"

namespace inclino::protocol {

namespace {

void put_u16(CanFrame& f, int at, std::uint16_t v) {
  f.data[at] = static_cast<std::uint8_t>(v & 0xFF);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put_i16(CanFrame& f, int at, std::int16_t v) {
  put_u16(f, at, static_cast<std::uint16_t>(v));
}
std::uint16_t get_u16(const CanFrame& f, int at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
std::int16_t get_i16(const CanFrame& f, int at) {
  return static_cast<std::int16_t>(get_u16(f, at));
}

CanFrame make(std::uint32_t base, int node, std::uint8_t dlc) {
  CanFrame f;
  f.id = base + static_cast<std::uint32_t>(node & 0x7F);
  f.dlc = dlc;
  return f;
}

// Common checks: the ID is base+node, a classic data frame, and the DLC matches.
Status check_frame(std::uint32_t base, int node, const CanFrame& f, std::uint8_t dlc) {
  if (!valid_node(node) || f.extended || f.rtr || f.id != base + static_cast<std::uint32_t>(node))
    return Error::kWrongId;
  if (f.dlc != dlc) return Error::kWrongDlc;
  return Ok{};
}

// The E2E part of Tilt and Alarm: counter nibble, reserved byte 6, CRC.
Status check_e2e(const CanFrame& f) {
  if (f.data[5] >= kCounterModulo) return Error::kOutOfRange;
  if (f.data[6] != 0) return Error::kMalformed;
  if (e2e_crc(f.id, std::span<const std::uint8_t, 7>(f.data.data(), 7)) != f.data[7])
    return Error::kCrcMismatch;
  return Ok{};
}

}  // namespace

// angle_to_centideg (protocol/scaling.hpp), the same value for every double, faster:
//   scaled = deg / 0.01 (rounded), the value sign(scaled) floor(|scaled| + 0.5) saturated to
//   +-18000. |scaled| + 0.5 lies in [0.5, 18000.5) unsaturated, where floor is truncation.
//   Fast path: q = deg * 100 instead of the division. With D = 0.01 as a double (0.01 (1 + e),
//   e = 2.1e-17) and u = 2^-53: |scaled - 100 deg| <= u |scaled| + e |100 deg|, |q - 100 deg| <=
//   u |100 deg|, so below 18000 |scaled - q| <= 18000 (2u + e) = 4.4e-12; |q| + 0.5 and |scaled|
//   + 0.5 round by <= 1.8e-12 each: they differ by < 8.1e-12. When |q| + 0.5 is more than 1e-9
//   from an integer (and below 17999), both truncate to the same integer; otherwise (a few in 1e9
//   of all angles, and NaN, saturation) the division itself. tests/protocol/angle_encode_test.cpp
//   compares with angle_to_centideg around every rounding boundary.
std::int16_t detail::angle_centideg(double deg) {
  const double q = deg * 100.0;
  const double m = std::fabs(q) + 0.5;
  if (m < 17999.0) [[likely]] {  // false for NaN
    const auto t = static_cast<std::int32_t>(m);
    const double frac = m - t;  // exact
    if (frac > 1e-9 && frac < 1.0 - 1e-9) [[likely]]
      return static_cast<std::int16_t>(q < 0 ? -t : t);
  }
  if (deg != deg) return 0;  // NaN
  const double scaled = deg / 0.01;
  if (scaled <= -18000.0) return -18000;
  if (scaled >= 18000.0) return 18000;
  const auto t = static_cast<std::int32_t>(std::fabs(scaled) + 0.5);
  return static_cast<std::int16_t>(scaled < 0 ? -t : t);
}

namespace {

bool angle_in_range(std::int16_t raw) {
  return raw >= -18000 && raw <= 18000;
}

}  // namespace

Result<Tilt> decode_tilt(int node, const CanFrame& f) {
  if (auto s = check_frame(kTiltBase, node, f, 8); !s) return s.error();
  if (auto s = check_e2e(f); !s) return s.error();
  const std::int16_t pitch = get_i16(f, 0);
  const std::int16_t roll = get_i16(f, 2);
  if (!angle_in_range(pitch) || !angle_in_range(roll)) return Error::kOutOfRange;
  return Tilt{centideg_to_deg(pitch), centideg_to_deg(roll), f.data[4], f.data[5]};
}

CanFrame encode_accel(int node, const Accel& a) {
  CanFrame f = make(kAccelBase, node, 8);
  put_i16(f, 0, g_to_decimg(a.ax_g));
  put_i16(f, 2, g_to_decimg(a.ay_g));
  put_i16(f, 4, g_to_decimg(a.az_g));
  put_i16(f, 6, temperature_wire(a.temperature_c));
  return f;
}

std::int16_t temperature_wire(std::optional<double> temperature_c) {
  if (!temperature_c) return kTemperatureNotAvailable;
  return celsius_to_centi(*temperature_c);  // saturates at +-32767, never -32768
}

Result<Accel> decode_accel(int node, const CanFrame& f) {
  if (auto s = check_frame(kAccelBase, node, f, 8); !s) return s.error();
  for (int at = 0; at < 6; at += 2)
    if (get_i16(f, at) == INT16_MIN) return Error::kOutOfRange;
  const std::int16_t t = get_i16(f, 6);
  return Accel{
      decimg_to_g(get_i16(f, 0)), decimg_to_g(get_i16(f, 2)), decimg_to_g(get_i16(f, 4)),
      t == kTemperatureNotAvailable ? std::nullopt : std::optional<double>(centi_to_celsius(t))};
}

CanFrame encode_raw(int node, const Raw& r) {
  CanFrame f = make(kRawBase, node, 8);
  put_i16(f, 0, r.ax_lsb);
  put_i16(f, 2, r.ay_lsb);
  put_i16(f, 4, r.az_lsb);
  f.data[6] = r.sample_counter;
  f.data[7] = e2e_crc(f.id, std::span<const std::uint8_t, 7>(f.data.data(), 7));
  return f;
}

Result<Raw> decode_raw(int node, const CanFrame& f) {
  if (auto s = check_frame(kRawBase, node, f, 8); !s) return s.error();
  if (e2e_crc(f.id, std::span<const std::uint8_t, 7>(f.data.data(), 7)) != f.data[7])
    return Error::kCrcMismatch;
  return Raw{get_i16(f, 0), get_i16(f, 2), get_i16(f, 4), f.data[6]};
}

CanFrame encode_alarm(int node, const Alarm& a) {
  CanFrame f = make(kAlarmBase, node, 8);
  put_i16(f, 0, detail::angle_centideg(a.pitch_deg));
  put_i16(f, 2, detail::angle_centideg(a.roll_deg));
  f.data[4] = static_cast<std::uint8_t>(a.bits & ~kAlarmReservedMask);
  e2e_protect(f, a.counter);
  return f;
}

Result<Alarm> decode_alarm(int node, const CanFrame& f) {
  if (auto s = check_frame(kAlarmBase, node, f, 8); !s) return s.error();
  if (auto s = check_e2e(f); !s) return s.error();
  const std::int16_t pitch = get_i16(f, 0);
  const std::int16_t roll = get_i16(f, 2);
  if (!angle_in_range(pitch) || !angle_in_range(roll)) return Error::kOutOfRange;
  if (f.data[4] & kAlarmReservedMask) return Error::kMalformed;
  return Alarm{f.data[4], centideg_to_deg(pitch), centideg_to_deg(roll), f.data[5]};
}

CanFrame encode_heartbeat(int node, NmtState state) {
  CanFrame f = make(kHeartbeatBase, node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

Result<NmtState> decode_heartbeat(int node, const CanFrame& f) {
  if (auto s = check_frame(kHeartbeatBase, node, f, 1); !s) return s.error();
  switch (f.data[0]) {
    case 0x00:
      return NmtState::kBootUp;
    case 0x04:
      return NmtState::kStopped;
    case 0x05:
      return NmtState::kOperational;
    case 0x7F:
      return NmtState::kPreOperational;
    default:
      return Error::kOutOfRange;
  }
}

CanFrame encode_emcy(int node, const Emcy& e) {
  CanFrame f = make(kEmcyBase, node, 8);
  put_u16(f, 0, e.error_code);
  f.data[2] = e.error_register;
  for (int i = 0; i < 5; ++i) f.data[3 + i] = e.manufacturer[i];
  return f;
}

Result<Emcy> decode_emcy(int node, const CanFrame& f) {
  if (auto s = check_frame(kEmcyBase, node, f, 8); !s) return s.error();
  Emcy e;
  e.error_code = get_u16(f, 0);
  e.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) e.manufacturer[i] = f.data[3 + i];
  return e;
}

int node_of(std::uint32_t base, const CanFrame& f) {
  if (f.extended || f.id <= base || f.id > base + kMaxNode) return 0;
  return static_cast<int>(f.id - base);
}

}  // namespace inclino::protocol
