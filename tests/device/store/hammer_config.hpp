// The configuration the store hammer writes as generation g: every field a function of g, all in
// range, so a file mixing two generations is detectable (it matches no single hammer_config).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "device/config/config.hpp"

namespace inclino::device::testing {

inline DeviceConfig hammer_config(std::uint64_t g) {
  DeviceConfig c;
  for (std::size_t i = 0; i < c.calibration.size(); ++i) {
    const auto k = static_cast<long long>((g * 13 + i * 101) % 1999) - 999;  // -999..999
    c.calibration[i] = i % 4 == 0 ? static_cast<float>(k) * 1e-3f : static_cast<float>(k) * 1e-5f;
  }
  c.user_calibration = g % 2 == 1;
  c.node_id = static_cast<std::uint8_t>(1 + g % 127);
  c.tpdo[0].event_timer_ms = static_cast<std::uint16_t>(g % 10001);
  c.tpdo[1].event_timer_ms = static_cast<std::uint16_t>(g * 19 % 10001);
  c.heartbeat_ms = static_cast<std::uint16_t>(g * 3 % 65536);
  c.angle_mode = static_cast<std::uint8_t>(g % 3);
  c.filter_window = static_cast<std::uint16_t>(1 + g % 100);
  c.pitch_offset_cdeg = static_cast<std::int16_t>(static_cast<long long>(g * 17 % 36001) - 18000);
  c.roll_offset_cdeg = static_cast<std::int16_t>(static_cast<long long>(g * 29 % 36001) - 18000);
  c.alarm_pitch_limit_cdeg = static_cast<std::uint16_t>(1 + g * 5 % 18000);
  c.alarm_roll_limit_cdeg = static_cast<std::uint16_t>(1 + g * 11 % 18000);
  c.alarm_hysteresis_cdeg = static_cast<std::uint16_t>(g % 1001);
  c.alarm_debounce_ms = static_cast<std::uint16_t>(g * 7 % 60001);
  c.alarm_enable = static_cast<std::uint8_t>(g % 4);
  c.modbus_slave = static_cast<std::uint8_t>(1 + g % 247);
  constexpr std::array<std::uint32_t, 8> kBauds{1200,  2400,  4800,  9600,
                                                19200, 38400, 57600, 115200};
  c.modbus_baud = kBauds[g % kBauds.size()];
  constexpr std::array<Parity, 3> kParities{Parity::kNone, Parity::kEven, Parity::kOdd};
  c.modbus_parity = kParities[g % kParities.size()];
  // v3: certificate, temperature compensation, mounting.
  c.certificate.p95_mdeg = static_cast<std::uint16_t>(g * 23 % 65536);
  c.certificate.calib_crc = static_cast<std::uint32_t>(g * 2654435761u);
  c.certificate.time_s = static_cast<std::uint32_t>(1765929600u + g);
  c.modbus_word_order = static_cast<std::uint8_t>(g % 2);
  c.thermal.reference_cdegc =
      static_cast<std::int16_t>(static_cast<long long>(g * 31 % 16501) - 4000);
  c.thermal.offset_ulsb_per_c[2] =
      static_cast<std::int32_t>(static_cast<long long>(g * 7919 % 10000001) - 5000000);
  c.thermal.gain_ppb_per_c[0] =
      static_cast<std::int32_t>(static_cast<long long>(g * 104729 % 2000001) - 1000000);
  // v4: the record.
  c.certificate.temperature_cdegc =
      static_cast<std::int16_t>(static_cast<long long>(g * 41 % 16501) - 4000);
  c.certificate.residual_rms_ug = static_cast<std::uint16_t>(g * 43 % 65536);
  c.certificate.capture_crc = static_cast<std::uint32_t>(g * 40503u + 1);
  c.certificate.station.assign("station " + std::to_string(g % 100000));
  c.certificate.operator_name.assign(std::string(g % 33, static_cast<char>('a' + g % 26)));
  c.mounting.mapping = static_cast<std::uint8_t>(g % 48);
  c.mounting.rotation_urad[1] =
      static_cast<std::int32_t>(static_cast<long long>(g * 37 % 6283187) - 3141593);
  return c;
}

}  // namespace inclino::device::testing
