// The calibration session (0x2200) and the staging of a new calibration (0x2100), one state
// machine with the time passed in:
//
//   Idle --start--> Streaming --write 0x2100:1..12--> Staged --commit CRC ok, valid--> Committed
//   any --stop / timeout--> Idle; the calibration goes back to what the session started with,
//   unless a store made the new one permanent.
//
// A commit is also possible outside a session (the twelve staged values, then 0x2100:14).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "calib/validate.hpp"
#include "device/config.hpp"
#include "protocol/error.hpp"

namespace inclino::device {

enum class SessionState { kIdle, kStreaming, kStaged, kCommitted };
const char* to_string(SessionState state);

class CalibSession {
 public:
  SessionState state() const { return state_; }
  bool active() const { return state_ != SessionState::kIdle; }

  // 0x2200:1 = 1: starts streaming (no effect while a session runs); remembers the calibration
  // of `config` to go back to.
  void start(const DeviceConfig& config);
  // 0x2100:sub (1..12) = value: stages one parameter.
  void stage(std::uint8_t sub, float value);
  // 0x2100:14 = crc: validates the twelve staged values against `limits` and makes them the
  // calibration of `config`. kDeviceState (not all staged), kCrcMismatch, kInvalidParams (with
  // the findings in `why`).
  protocol::Status commit(std::uint32_t crc, const calib::ParameterLimits& limits,
                          DeviceConfig& config, std::string& why);
  // Ends the session; true when `config`'s calibration went back to the session's start.
  bool end(DeviceConfig& config);
  // A store made `config` permanent: the session now ends on it.
  void stored(const DeviceConfig& config);
  // The Raw frame counter of this session (wraps), then advanced.
  std::uint16_t take_raw_counter() { return raw_counter_++; }
  std::uint16_t raw_counter() const { return raw_counter_; }

 private:
  SessionState state_ = SessionState::kIdle;
  std::array<float, 12> start_calibration_{};
  bool start_user_calibration_ = false;
  std::array<float, 12> staged_{};
  std::uint16_t staged_mask_ = 0;
  std::uint16_t raw_counter_ = 0;
};

}  // namespace inclino::device
