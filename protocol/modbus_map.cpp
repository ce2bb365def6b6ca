// The Modbus register table (SPEC §6). Edit here; docs/protocol.md is generated from it.
#include "protocol/modbus_map.hpp"

#include <algorithm>
#include <bit>

namespace inclino::protocol {

namespace {

using RK = RegisterKind;
using RT = RegisterType;
using AC = Access;

// kind, address, name, type, scale, unit, od_index, od_sub, own limits (registers without an OD
// entry only: access, min, max, default, needs_unlock), description.
constexpr RegisterLimits kFromOd{AC::kRo, 0, 0, 0, false};  // unused: the OD entry's limits apply
constexpr std::array kRegisters = std::to_array<ModbusRegister>({
    {RK::kInput, 0, "pitch", RT::kInt16, 0.01, "deg", od::kPitch.index, od::kPitch.sub, kFromOd,
     "Pitch"},
    {RK::kInput, 1, "roll", RT::kInt16, 0.01, "deg", od::kRoll.index, od::kRoll.sub, kFromOd,
     "Roll"},
    {RK::kInput, 2, "status", RT::kUint16, 1, "", od::kStatus.index, od::kStatus.sub, kFromOd,
     "Status bits, as the Tilt frame byte 4"},
    {RK::kInput, 3, "alarm_bits", RT::kUint16, 1, "", od::kAlarmBits.index, od::kAlarmBits.sub,
     kFromOd, "Alarm bits: bit 0 pitch, bit 1 roll"},
    {RK::kInput, 4, "temperature", RT::kInt16, 0.01, "degC", od::kTemperature.index,
     od::kTemperature.sub, kFromOd,
     "Sensor temperature; -32768 (0x8000): not available (the sensor has none)"},
    {RK::kInput, 5, "sample_counter", RT::kUint16, 1, "", od::kSampleCounter.index,
     od::kSampleCounter.sub, kFromOd, "Sample counter, wraps"},
    {RK::kInput, 6, "pitch_float", RT::kFloat32, 1, "deg", od::kPitchFloat.index,
     od::kPitchFloat.sub, kFromOd,
     "Pitch, float32 in the word order of holding 15 (ABCD high word first by default, or "
     "CDAB)"},
    {RK::kInput, 8, "roll_float", RT::kFloat32, 1, "deg", od::kRollFloat.index, od::kRollFloat.sub,
     kFromOd, "Roll, float32 in the word order of holding 15 (ABCD by default, or CDAB)"},
    {RK::kInput, 10, "ax1", RT::kInt16, 0.0001, "g", od::kAx1.index, od::kAx1.sub, kFromOd,
     "Calibrated Ax1"},
    {RK::kInput, 11, "ay1", RT::kInt16, 0.0001, "g", od::kAy1.index, od::kAy1.sub, kFromOd,
     "Calibrated Ay1"},
    {RK::kInput, 12, "az1", RT::kInt16, 0.0001, "g", od::kAz1.index, od::kAz1.sub, kFromOd,
     "Calibrated Az1"},
    {RK::kInput, 13, "vendor_id", RT::kUint32, 1, "", od::kVendorId.index, od::kVendorId.sub,
     kFromOd, "Vendor ID (as 0x1018:1), uint32 in the word order of holding 15"},
    {RK::kInput, 15, "product_code", RT::kUint32, 1, "", od::kProductCode.index,
     od::kProductCode.sub, kFromOd,
     "Product code (as 0x1018:2), uint32 in the word order of holding 15"},
    {RK::kInput, 17, "revision", RT::kUint32, 1, "", od::kRevision.index, od::kRevision.sub,
     kFromOd,
     "Revision number (as 0x1018:3: major in the high 16 bits), uint32 in the word order of "
     "holding 15"},
    {RK::kInput, 19, "serial_number", RT::kUint32, 1, "", od::kSerialNumber.index,
     od::kSerialNumber.sub, kFromOd,
     "Serial number (as 0x1018:4), uint32 in the word order of holding 15"},
    {RK::kInput, 21, "calib_crc", RT::kUint32, 1, "", od::kCalibCrc.index, od::kCalibCrc.sub,
     kFromOd,
     "CRC-32 of the live calibration (as 0x2100:13), uint32 in the word order of holding 15"},
    {RK::kInput, 23, "cert_sigma", RT::kUint16, 0.001, "deg", od::kCertSigma.index,
     od::kCertSigma.sub, kFromOd,
     "Certificate: predicted 1-sigma tilt uncertainty (as 0x2101:1; 0 = none)"},
    {RK::kInput, 24, "cert_p95", RT::kUint16, 0.001, "deg", od::kCertP95.index, od::kCertP95.sub,
     kFromOd, "Certificate: predicted 95th percentile error (as 0x2101:2)"},
    {RK::kInput, 25, "cert_p95_high", RT::kUint16, 0.001, "deg", od::kCertP95High.index,
     od::kCertP95High.sub, kFromOd,
     "Certificate: upper bound of that 95th percentile (as 0x2101:3)"},
    {RK::kInput, 26, "cert_fixture_tolerance", RT::kUint16, 0.001, "deg",
     od::kCertFixtureTolerance.index, od::kCertFixtureTolerance.sub, kFromOd,
     "Certificate: fixture tolerance declared at the calibration (as 0x2101:4)"},
    {RK::kInput, 27, "cert_placement", RT::kUint16, 0.001, "deg", od::kCertPlacement.index,
     od::kCertPlacement.sub, kFromOd, "Certificate: largest placement estimate (as 0x2101:5)"},
    {RK::kInput, 28, "cert_verify_error", RT::kUint16, 0.001, "deg", od::kCertVerifyError.index,
     od::kCertVerifyError.sub, kFromOd,
     "Certificate: largest verification error (as 0x2101:6; 0xFFFF: none made)"},
    {RK::kInput, 29, "cert_calib_crc", RT::kUint32, 1, "", od::kCertCalibCrc.index,
     od::kCertCalibCrc.sub, kFromOd,
     "Certificate: CRC-32 of the calibration it describes (as 0x2101:7; differs from calib_crc "
     "when the calibration changed after it), uint32 in the word order of holding 15"},
    {RK::kInput, 31, "cert_time", RT::kUint32, 1, "s", od::kCertTime.index, od::kCertTime.sub,
     kFromOd,
     "Certificate: calibration time, seconds since 1970-01-01 UTC (as 0x2101:8; 0 = not "
     "recorded), uint32 in the word order of holding 15"},
    {RK::kHolding, 0, "slave_address", RT::kUint16, 1, "", od::kModbusSlave.index,
     od::kModbusSlave.sub, kFromOd,
     "Modbus slave address; applied by command 3 (holding 12) or at the next start (store "
     "first)"},
    {RK::kHolding, 1, "baud_rate", RT::kUint16, 1, "", od::kModbusBaud.index, od::kModbusBaud.sub,
     kFromOd,
     "0 9600, 1 19200, 2 38400, 3 57600, 4 115200, 5 1200, 6 2400, 7 4800 baud; applied by "
     "command 3 or at the next start"},
    {RK::kHolding, 2, "parity", RT::kUint16, 1, "", od::kModbusParity.index, od::kModbusParity.sub,
     kFromOd,
     "0 none (2 stop bits), 1 even, 2 odd (1 stop bit); applied by command 3 or at the next "
     "start"},
    {RK::kHolding, 3, "angle_mode", RT::kUint16, 1, "", od::kAngleMode.index, od::kAngleMode.sub,
     kFromOd, "Angle mode: 0 full, 1 horizon, 2 euler"},
    {RK::kHolding, 4, "filter_window", RT::kUint16, 1, "samples", od::kFilterWindow.index,
     od::kFilterWindow.sub, kFromOd, "Moving-average window (1 = off)"},
    {RK::kHolding, 5, "alarm_pitch_limit", RT::kUint16, 0.01, "deg", od::kAlarmPitchLimit.index,
     od::kAlarmPitchLimit.sub, kFromOd, "Pitch alarm limit"},
    {RK::kHolding, 6, "alarm_roll_limit", RT::kUint16, 0.01, "deg", od::kAlarmRollLimit.index,
     od::kAlarmRollLimit.sub, kFromOd, "Roll alarm limit"},
    {RK::kHolding, 7, "alarm_hysteresis", RT::kUint16, 0.01, "deg", od::kAlarmHysteresis.index,
     od::kAlarmHysteresis.sub, kFromOd, "Alarm hysteresis"},
    {RK::kHolding, 8, "alarm_debounce", RT::kUint16, 1, "ms", od::kAlarmDebounce.index,
     od::kAlarmDebounce.sub, kFromOd, "Alarm debounce time"},
    {RK::kHolding, 9, "alarm_enable", RT::kUint16, 1, "", od::kAlarmEnable.index,
     od::kAlarmEnable.sub, kFromOd, "Enabled alarms: bit 0 pitch, bit 1 roll"},
    {RK::kHolding, 10, "pitch_preset", RT::kInt16, 0.01, "deg", od::kPitchPreset.index,
     od::kPitchPreset.sub, kFromOd, "Zero-set: writing P makes the present mounting read pitch P"},
    {RK::kHolding, 11, "roll_preset", RT::kInt16, 0.01, "deg", od::kRollPreset.index,
     od::kRollPreset.sub, kFromOd, "Zero-set: writing R makes the present mounting read roll R"},
    {RK::kHolding,
     12,
     "command",
     RT::kUint16,
     1,
     "",
     0x0000,
     0,
     {AC::kRw, 1, 3, 0, true},
     "Write 1 to store all parameters (as 0x1010:1), 2 to restore defaults (as 0x1011:1), 3 to "
     "apply the line settings 0..2 now (the reply on the old settings, then the line reopened "
     "with the new ones; not stored); reads 0"},
    {RK::kHolding, 13, "mount_mapping", RT::kUint16, 1, "", od::kMountMapping.index,
     od::kMountMapping.sub, kFromOd,
     "Mounting axis mapping 0..47 (as 0x2103:1; 0 = +x+y+z, docs/mounting.md)"},
    {RK::kHolding, 14, "mount_teach", RT::kUint16, 1, "", od::kMountTeach.index,
     od::kMountTeach.sub, kFromOd,
     "Write 1 to teach level (the present mounting reads pitch 0, roll 0 by a rotation), 0 to "
     "clear it (as 0x2103:2); write-only"},
    {RK::kHolding, 15, "word_order", RT::kUint16, 1, "", od::kModbusWordOrder.index,
     od::kModbusWordOrder.sub, kFromOd,
     "Word order of every 32-bit register (float32, uint32), reads and writes, from the next "
     "request: 0 ABCD (high word first), 1 CDAB (low word first) (as 0x2600:4)"},
    {RK::kHolding, 20, "security_unlocked", RT::kUint16, 1, "", od::kSecurityUnlocked.index,
     od::kSecurityUnlocked.sub, kFromOd, "Reads 1 while unlocked; write 0 to relock"},
    {RK::kHolding, 24, "security_seed", RT::kOctets16, 1, "", od::kSecuritySeed.index,
     od::kSecuritySeed.sub, kFromOd,
     "The 16-byte seed of 0x2300:1, word i = seed[2i] << 8 | seed[2i+1]; read all 8 words in one "
     "request (a part answers 02); the same seed while it is outstanding (until a key is tried "
     "or 5 s), new seeds rate-limited (01)"},
    {RK::kHolding, 32, "security_key", RT::kOctets16, 1, "", od::kSecurityKey.index,
     od::kSecurityKey.sub, kFromOd,
     "The 16-byte key for the seed (as 0x2300:2), word i = key[2i] << 8 | key[2i+1]: the first "
     "16 bytes of HMAC-SHA256(secret, \"inclino-unlock-v2\" || serial 0x1018:4 as 4 bytes "
     "little-endian || the 16 seed bytes); one FC16 of all 8 words (a part answers 02)"},
});

}  // namespace

std::span<const ModbusRegister> modbus_registers() {
  return kRegisters;
}

Result<std::uint32_t> modbus_baud_of_code(std::uint16_t code) {
  for (const ModbusBaud& b : kModbusBauds)
    if (b.code == code) return b.baud;
  return Error::kOutOfRange;
}

Result<std::uint16_t> modbus_code_of_baud(std::uint32_t baud) {
  for (const ModbusBaud& b : kModbusBauds)
    if (b.baud == baud) return b.code;
  return Error::kOutOfRange;
}

RegisterLimits register_limits(const ModbusRegister& r) {
  if (r.od_index == 0) return r.own;
  const auto e = find_entry(r.od_index, r.od_sub);
  if (!e) return r.own;  // a table error; tests/protocol/modbus_test.cpp finds it
  const OdEntry& entry = **e;
  // An input register is read-only and so never needs the unlock, whatever its entry.
  const bool input = r.kind == RegisterKind::kInput;
  return {input ? Access::kRo : entry.access, entry.min, entry.max, entry.default_value,
          !input && entry.needs_unlock};
}

std::uint8_t word_count(RegisterType type) {
  switch (type) {
    case RegisterType::kInt16:
    case RegisterType::kUint16:
      return 1;
    case RegisterType::kUint32:
    case RegisterType::kFloat32:
      return 2;
    case RegisterType::kOctets16:
      return kOctetRegisterBytes / 2;
  }
  return 1;
}

Result<const ModbusRegister*> find_register(RegisterKind kind, std::uint16_t address) {
  for (const ModbusRegister& r : kRegisters) {
    if (r.kind != kind) continue;
    if (address >= r.address && address < r.address + word_count(r.type)) return &r;
  }
  return Error::kNoObject;
}

const ModbusRegister* find_register(std::string_view name) {
  for (const ModbusRegister& r : kRegisters)
    if (r.name == name) return &r;
  return nullptr;
}

Status check_register_read(RegisterKind kind, std::uint16_t address, std::uint16_t count) {
  if (count == 0 || count > 125) return Error::kLengthMismatch;  // §6.3/§6.4: 1..0x7D
  const std::uint32_t end = static_cast<std::uint32_t>(address) + count;
  for (std::uint32_t a = address; a < end; ++a) {
    if (a > 0xFFFF) return Error::kNoObject;
    auto found = find_register(kind, static_cast<std::uint16_t>(a));
    if (!found) return found.error();
    const ModbusRegister& r = **found;
    // An OCTET_STRING register exists only as a whole: a range cutting it is not valid (02).
    if (r.type == RegisterType::kOctets16 &&
        (r.address < address || r.address + word_count(r.type) > end))
      return Error::kNoObject;
  }
  for (std::uint32_t a = address; a < end; ++a) {
    if (register_limits(**find_register(kind, static_cast<std::uint16_t>(a))).access == Access::kWo)
      return Error::kWriteOnly;
  }
  return Ok{};
}

Status check_holding_write(std::uint16_t address, std::span<const std::uint16_t> values,
                           bool unlocked, WordOrder order) {
  if (values.empty() || values.size() > 123) return Error::kLengthMismatch;  // §6.12: 1..0x7B
  // First the address range (02), as a whole, then unlock and values.
  for (std::size_t i = 0; i < values.size();) {
    const std::uint32_t at = static_cast<std::uint32_t>(address) + i;
    if (at > 0xFFFF) return Error::kNoObject;
    auto found = find_register(RegisterKind::kHolding, static_cast<std::uint16_t>(at));
    if (!found) return found.error();
    const ModbusRegister& r = **found;
    const std::uint8_t words = word_count(r.type);
    if (r.type == RegisterType::kOctets16 && (at != r.address || values.size() != words))
      return Error::kNoObject;  // a part of it, or with other registers in one request
    const RegisterLimits lim = register_limits(r);
    if (lim.access == Access::kRo || lim.access == Access::kConst) return Error::kReadOnly;
    if (at != r.address || i + words > values.size()) return Error::kLengthMismatch;
    i += words;
  }
  std::size_t i = 0;
  while (i < values.size()) {
    const ModbusRegister& r =
        **find_register(RegisterKind::kHolding, static_cast<std::uint16_t>(address + i));
    const RegisterLimits lim = register_limits(r);
    if (lim.needs_unlock && !unlocked) return Error::kLocked;
    double raw = 0;
    switch (r.type) {
      case RegisterType::kInt16:
        raw = static_cast<std::int16_t>(values[i]);
        break;
      case RegisterType::kUint16:
        raw = values[i];
        break;
      case RegisterType::kUint32:
        raw = words_to_u32(values[i], values[i + 1], order);
        break;
      case RegisterType::kFloat32:
        raw = std::bit_cast<float>(words_to_u32(values[i], values[i + 1], order));
        break;
      case RegisterType::kOctets16:
        raw = kOctetRegisterBytes;  // bytes, no value range: the length is the check
        break;
    }
    if (raw != raw || raw < lim.min || raw > lim.max) return Error::kOutOfRange;
    i += word_count(r.type);
  }
  return Ok{};
}

std::array<std::uint16_t, 2> float_to_words(float value) {
  return u32_to_words(std::bit_cast<std::uint32_t>(value));
}

float words_to_float(std::uint16_t high, std::uint16_t low) {
  return std::bit_cast<float>(words_to_u32(high, low));
}

std::array<std::uint16_t, 2> u32_to_words(std::uint32_t value) {
  return {static_cast<std::uint16_t>(value >> 16), static_cast<std::uint16_t>(value & 0xFFFF)};
}

std::uint32_t words_to_u32(std::uint16_t high, std::uint16_t low) {
  return (static_cast<std::uint32_t>(high) << 16) | low;
}

std::array<std::uint16_t, 2> u32_to_words(std::uint32_t value, WordOrder order) {
  const auto w = u32_to_words(value);
  return order == WordOrder::kCdab ? std::array<std::uint16_t, 2>{w[1], w[0]} : w;
}

std::uint32_t words_to_u32(std::uint16_t first, std::uint16_t second, WordOrder order) {
  return order == WordOrder::kCdab ? words_to_u32(second, first) : words_to_u32(first, second);
}

std::vector<std::uint16_t> octets_to_words(std::span<const std::uint8_t> bytes) {
  std::vector<std::uint16_t> words((bytes.size() + 1) / 2, 0);
  for (std::size_t i = 0; i < bytes.size(); ++i)
    words[i / 2] |= static_cast<std::uint16_t>(bytes[i] << (i % 2 == 0 ? 8 : 0));
  return words;
}

std::vector<std::uint8_t> words_to_octets(std::span<const std::uint16_t> words) {
  std::vector<std::uint8_t> bytes;
  bytes.reserve(2 * words.size());
  for (const std::uint16_t w : words) {
    bytes.push_back(static_cast<std::uint8_t>(w >> 8));
    bytes.push_back(static_cast<std::uint8_t>(w & 0xFF));
  }
  return bytes;
}

std::int64_t modbus_reopen_delay_ms(unsigned failures) {
  constexpr std::int64_t kFirstMs = 100, kMaxMs = 5000;
  return failures >= 6 ? kMaxMs : std::min(kMaxMs, kFirstMs << failures);
}

std::uint16_t modbus_crc16(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0xFFFF;
  for (const std::uint8_t b : bytes) {
    crc ^= b;
    for (int bit = 0; bit < 8; ++bit) crc = (crc & 1) ? (crc >> 1) ^ 0xA001 : crc >> 1;
  }
  return crc;
}

}  // namespace inclino::protocol
