// Frame layouts of SPEC §4 (11-bit IDs, node 1..127, little-endian): encoders take physical
// values and return a CanFrame; decoders take the node and a CanFrame and return the value or an
// Error (wrong DLC, wrong ID, CRC mismatch, out-of-range or reserved field), never a partial one.
// Scaling and saturation rules: protocol/scaling.hpp. SDO frames: protocol/sdo.hpp.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <optional>

#include "calib/always_inline.hpp"
#include "calib/lanes2.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/e2e.hpp"
#include "protocol/error.hpp"

namespace inclino::protocol {

// Function codes (CiA 301 pre-defined connection set): COB-ID = base + node.
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTiltBase = 0x180;   // TPDO1
inline constexpr std::uint32_t kAccelBase = 0x280;  // TPDO2
inline constexpr std::uint32_t kRawBase = 0x380;    // TPDO3
inline constexpr std::uint32_t kAlarmBase = 0x480;  // TPDO4
inline constexpr std::uint32_t kSdoTxBase = 0x580;  // server -> client (response)
inline constexpr std::uint32_t kSdoRxBase = 0x600;  // client -> server (request)
inline constexpr std::uint32_t kHeartbeatBase = 0x700;

inline constexpr int kMinNode = 1;
inline constexpr int kMaxNode = 127;
constexpr bool valid_node(int node) {
  return node >= kMinNode && node <= kMaxNode;
}

// Tilt status bits (byte 4), SPEC §4.
enum TiltStatusBit : std::uint8_t {
  kStatusUserCalibration = 1u << 0,  // user calibration active (not the factory default)
  kStatusTiltAlarm = 1u << 1,        // a tilt alarm is active
  kStatusSensorFault = 1u << 2,      // sensor fault: angles not valid
  kStatusMotion = 1u << 3,           // moving (not still)
  kStatusCalibSession = 1u << 4,     // calibration session active (Raw frames streaming)
  kStatusStoreFault = 1u << 5,       // parameter store fault: defaults in use
  kStatusInverted = 1u << 6,         // Zb points up (Az1 < 0)
  kStatusOlderStore = 1u << 7,       // the newest store file was refused: an older one in use
};
inline constexpr std::uint8_t kStatusReservedMask = 0x00;  // every bit has a meaning

// Alarm bits (Alarm byte 0, Modbus input register 3).
enum AlarmBit : std::uint8_t {
  kAlarmPitch = 1u << 0,  // |pitch| beyond the pitch limit
  kAlarmRoll = 1u << 1,   // |roll| beyond the roll limit
};
inline constexpr std::uint8_t kAlarmReservedMask = 0xFC;

// NMT states as carried by the heartbeat (CiA 301).
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};

// CiA 301 EMCY error codes this device uses.
enum EmcyCode : std::uint16_t {
  kEmcyNoError = 0x0000,         // error reset: the condition cleared
  kEmcyDeviceHardware = 0x5000,  // sensor fault (no data, out-of-range readings)
  kEmcyDataSet = 0x6300,         // parameter store corrupt: defaults in use
  kEmcyCommunication = 0x8100,   // CAN interface refused a frame
  kEmcyCanOverrun = 0x8110,      // CAN receive overrun (frames lost)
};

// Tilt (TPDO1, 0x180+n, 8 bytes): 0-1 pitch int16 0.01 deg; 2-3 roll int16 0.01 deg;
// 4 status; 5 counter 0..14 (high nibble 0); 6 reserved 0; 7 CRC-8 (protocol/e2e.hpp).
struct Tilt {
  double pitch_deg = 0;      // [-180, 180], 0.01 deg steps
  double roll_deg = 0;       // [-180, 180], 0.01 deg steps
  std::uint8_t status = 0;   // TiltStatusBit; bit 7 reserved 0
  std::uint8_t counter = 0;  // 0..14
  friend bool operator==(const Tilt&, const Tilt&) = default;
};
// Encodes a Tilt frame (counter taken modulo 15, status bit 7 cleared) with its CRC. Inline
// (below): the device encodes one per sample and its caller keeps the angles in registers.
inline CanFrame encode_tilt(int node, const Tilt& tilt);
// Decodes a Tilt frame of `node`; checks DLC, ID, CRC, counter, ranges and reserved bits.
Result<Tilt> decode_tilt(int node, const CanFrame& frame);

// Accel (TPDO2, 0x280+n, 8 bytes): 0-1/2-3/4-5 calibrated Ax1/Ay1/Az1 int16 0.1 mg;
// 6-7 temperature int16 0.01 degC, 0x8000 (-32768) when the sensor has no temperature.
inline constexpr std::int16_t kTemperatureNotAvailable = -32768;
struct Accel {
  double ax_g = 0, ay_g = 0, az_g = 0;  // [-3.2767, 3.2767] g
  std::optional<double> temperature_c;  // [-327.67, 327.67] degC; nullopt: not available
  friend bool operator==(const Accel&, const Accel&) = default;
};
// Encodes an Accel frame.
CanFrame encode_accel(int node, const Accel& accel);
// Decodes an Accel frame (-32768 in an acceleration is refused as out of range; in the
// temperature it is "not available").
// The int16 of a temperature on the wire (0.01 degC, saturated; 0x8000 when not available).
std::int16_t temperature_wire(std::optional<double> temperature_c);
Result<Accel> decode_accel(int node, const CanFrame& frame);

// Raw (TPDO3, 0x380+n, 8 bytes), sent only during a calibration session:
//   0-1 / 2-3 / 4-5  raw Ax, Ay, Az int16 LSB
//   6                counter 0..255 (wraps): the low byte of the frame's session-wide sequence
//                    number (the session's first Raw frame sent is seq 0)
//   7                CRC-8/SAE-J1850 over the CAN ID (low byte first) and bytes 0..6, the
//                    E2E CRC of Tilt and Alarm (protocol/e2e.hpp e2e_crc)
// Loss shows as a counter gap, corruption as a CRC mismatch; a forged stream is caught by the
// window MAC of 0x2200:4 (crypto/raw_mac.hpp), not here.
struct Raw {
  std::int16_t ax_lsb = 0, ay_lsb = 0, az_lsb = 0;
  std::uint8_t sample_counter = 0;
  friend bool operator==(const Raw&, const Raw&) = default;
};
// Encodes a Raw frame with its CRC.
CanFrame encode_raw(int node, const Raw& raw);
// Decodes a Raw frame; checks DLC, ID and CRC (kCrcMismatch).
Result<Raw> decode_raw(int node, const CanFrame& frame);

// Alarm (TPDO4, 0x480+n, 8 bytes, sent on every change of the alarm bits), laid out like Tilt:
// 0-1 pitch and 2-3 roll int16 0.01 deg at the change (the angles that tripped or cleared it);
// 4 alarm bits; 5 counter 0..14 (high nibble 0); 6 reserved 0; 7 CRC-8, the same E2E rule.
struct Alarm {
  std::uint8_t bits = 0;  // AlarmBit
  double pitch_deg = 0;   // [-180, 180]
  double roll_deg = 0;    // [-180, 180]
  std::uint8_t counter = 0;
  friend bool operator==(const Alarm&, const Alarm&) = default;
};
// Encodes an Alarm frame with its counter and CRC.
CanFrame encode_alarm(int node, const Alarm& alarm);
// Decodes an Alarm frame; checks DLC, ID, CRC, counter, ranges and reserved bits.
Result<Alarm> decode_alarm(int node, const CanFrame& frame);

// Heartbeat (0x700+n, 1 byte): the NMT state.
// Encodes a heartbeat.
CanFrame encode_heartbeat(int node, NmtState state);
// Decodes a heartbeat (unknown state bytes are refused).
Result<NmtState> decode_heartbeat(int node, const CanFrame& frame);

// EMCY (0x080+n, 8 bytes, CiA 301): 0-1 error code; 2 error register (0x1001); 3-7 manufacturer.
struct Emcy {
  std::uint16_t error_code = 0;
  std::uint8_t error_register = 0;
  std::array<std::uint8_t, 5> manufacturer{};
  friend bool operator==(const Emcy&, const Emcy&) = default;
};
// Encodes an EMCY frame.
CanFrame encode_emcy(int node, const Emcy& emcy);
// Decodes an EMCY frame.
Result<Emcy> decode_emcy(int node, const CanFrame& frame);

// The node a frame comes from given its function-code base, or 0 when it is not such a frame.
int node_of(std::uint32_t base, const CanFrame& frame);

// The per-sample part of the encoders, inline.
namespace detail {

// angle_to_centideg (protocol/scaling.hpp) for every double, its fast path first (frames.cpp has
// the derivation and the exact fallback).
std::int16_t angle_centideg(double deg);

// angle_centideg of two angles at once, as the little-endian int16s of the Tilt frame's bytes
// 0..3 (pitch in bits 0..15, roll in 16..31): each lane the fast path's operations
// (calib/lanes2.hpp), angle_centideg itself for both when either lane is off the fast path. The
// value q < 0 ? -t : t, t = trunc(m), is trunc(q < 0 ? -m : m) (truncation is odd), converted
// once: cvttpd2dq gives the int32 the cast gives, and |t| < 17999 fits the int16 unchanged.
inline std::uint32_t angle_centideg2(double deg0, double deg1) {
  using calib::lanes::V2, calib::lanes::splat, calib::lanes::constant, calib::lanes::bits;
  const V2 q = calib::lanes::make(deg0, deg1) * constant<bits(100.0)>();
  const V2 m = calib::lanes::abs(q) + constant<bits(0.5)>();
  if (calib::lanes::all(m < constant<bits(17999.0)>())) [[likely]] {
    const V2 t = calib::lanes::trunc_small(m);
    const V2 frac = m - t;  // exact
    if (calib::lanes::all((frac > constant<bits(1e-9)>()) & (frac < constant<bits(1.0 - 1e-9)>())))
        [[likely]]
      return calib::lanes::trunc_int16x2(calib::lanes::negate_where(q < splat(0.0), m));
  }
  return static_cast<std::uint16_t>(angle_centideg(deg0)) |
         static_cast<std::uint32_t>(static_cast<std::uint16_t>(angle_centideg(deg1))) << 16;
}

}  // namespace detail

INCLINO_ALWAYS_INLINE CanFrame encode_tilt(int node, const Tilt& tilt) {
  CanFrame f;
  f.id = kTiltBase + static_cast<std::uint32_t>(node & 0x7F);
  f.dlc = 8;
  const std::uint32_t angles = detail::angle_centideg2(tilt.pitch_deg, tilt.roll_deg);
  // Bytes 0..6 in one register, byte i at bits 8i (little-endian int16s; byte 6 reserved 0), the
  // E2E counter as e2e_protect sets it and the CRC from the register (e2e_crc_le): the bytes of
  // put_i16 and e2e_protect, written once.
  const std::uint64_t data = static_cast<std::uint64_t>(angles) |
                             static_cast<std::uint64_t>(tilt.status) << 32 |
                             static_cast<std::uint64_t>(tilt.counter % kCounterModulo) << 40;
  const std::uint64_t bytes = data | static_cast<std::uint64_t>(e2e_crc_le(f.id, data)) << 56;
  if constexpr (std::endian::native == std::endian::little)
    std::memcpy(f.data.data(), &bytes, sizeof bytes);  // one store
  else
    for (std::size_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(bytes >> (8 * i));
  return f;
}

}  // namespace inclino::protocol
