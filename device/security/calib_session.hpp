// The calibration session (0x2200) and the staging of a new calibration (0x2100), one state
// machine with the time passed in:
//
//   Idle --start--> Streaming --write 0x2100:1..12--> Staged --commit CRC ok, valid--> Committed
//   any --stop / timeout / store--> Idle; the calibration (with its certificate 0x2101 and its
//   temperature compensation 0x2102) goes back to what the session started with, unless a store
//   made the new one permanent.
//
// Start and stop need the unlock (the OD table). The start draws a session token (0x2200:2):
// CAN frames carry no sender, so the owner proves it is the owner by echoing the token in its
// keep-alives (0x2200:2 written with the token). Only those and the session's protected writes
// feed the watchdog: a master polling 0x1000 does not keep a dead gateway's session alive.
//
// A commit is also possible outside a session (the twelve staged values, then 0x2100:14).
//
// Bus settings of the session (0x2200:5, :6), for a fixture of many units on one bus: one Raw
// frame every n samples (n = raw_divider, 1..100) carrying their mean, a boxcar decimator:
//   raw_k = round( (1/m) * sum of the m good samples of the k-th block of n ),  m <= n
// (no frame for a block without a good sample), so a capture's mean loses nothing and each
// frame's noise falls by sqrt(n); and the Tilt and Accel TPDOs paused (quiet mask bit 0, bit 1).
// Both go back to 1 and 0 when the session ends, however it ends (stop, store, watchdog), so a
// gateway that dies leaves nothing changed. The Alarm TPDO is never paused.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "calib/validate.hpp"
#include "crypto/raw_mac.hpp"
#include "device/config/config.hpp"
#include "protocol/error.hpp"

namespace inclino::device {

enum class SessionState { kIdle, kStreaming, kStaged, kCommitted };
const char* to_string(SessionState state);

class CalibSession {
 public:
  SessionState state() const { return state_; }
  bool active() const { return state_ != SessionState::kIdle; }

  // 0x2200:1 = 1: starts streaming with `token` (non-zero) at now_us (no effect while a session
  // runs); remembers the calibration of `config` to go back to.
  void start(const DeviceConfig& config, std::uint32_t token, std::int64_t now_us);
  // The session's token (0 when idle).
  std::uint32_t token() const { return active() ? token_ : 0; }
  // 0x2200:2 = token: a keep-alive; kOutOfRange (0x06090030) for another token, kDeviceState when
  // idle.
  protocol::Status keep_alive(std::uint32_t token, std::int64_t now_us);
  // A protected write of the session's owner at now_us: feeds the watchdog.
  void feed(std::int64_t now_us) { last_fed_us_ = now_us; }
  // Whether the owner has been silent for more than timeout_us (the session then ends).
  bool expired(std::int64_t now_us, std::int64_t timeout_us) const {
    return active() && now_us - last_fed_us_ > timeout_us;
  }
  // 0x2100:sub (1..12) = value: stages one parameter.
  void stage(std::uint8_t sub, float value);
  // 0x2100:14 = crc: validates the twelve staged values against `limits` and makes them the
  // calibration of `config`. kDeviceState (not all staged), kCrcMismatch, kInvalidParams (with
  // the findings in `why`).
  protocol::Status commit(std::uint32_t crc, const calib::ParameterLimits& limits,
                          DeviceConfig& config, std::string& why);
  // Ends the session; true when `config`'s calibration (certificate, temperature compensation)
  // went back to the session's start.
  bool end(DeviceConfig& config);
  // A store made `config` permanent: the session now ends on it.
  void stored(const DeviceConfig& config);
  // A Raw frame with these samples was sent: adds them to the open window and returns the
  // frame's counter (the session-wide index of the frames sent, mod 256).
  std::uint8_t record_raw(std::int16_t ax_lsb, std::int16_t ay_lsb, std::int16_t az_lsb);
  // The counter the next Raw frame will carry.
  std::uint8_t raw_counter() const {
    return static_cast<std::uint8_t>(window_.first_seq + window_.count);
  }
  // 0x2200:3 = token: closes the open window (it becomes closed_window()) and opens the next;
  // kOutOfRange for another token, kDeviceState when idle.
  protocol::Status close_window(std::uint32_t token);
  // 0x2200:5 = n: Raw every n-th sample from the next one on (1..100, the table's range);
  // kDeviceState when idle.
  protocol::Status set_raw_divider(std::uint8_t n);
  std::uint8_t raw_divider() const { return raw_divider_; }
  // Called once per sample while the session streams (`ok`: a good sample): the Raw frame's
  // values when this sample ends a block of raw_divider samples, else nullopt.
  std::optional<std::array<std::int16_t, 3>> raw_block(const std::int16_t (&lsb)[3], bool ok);
  // 0x2200:6 = mask: bit 0 pauses the Tilt TPDO, bit 1 the Accel TPDO while the session runs;
  // kDeviceState when idle.
  protocol::Status set_quiet(std::uint8_t mask);
  std::uint8_t quiet() const { return active() ? quiet_ : 0; }
  // The last closed window of this session (0x2200:4), or none yet.
  const std::optional<crypto::RawWindow>& closed_window() const { return closed_; }

 private:
  SessionState state_ = SessionState::kIdle;
  // What the session goes back to: the calibration and what describes it (certificate,
  // temperature compensation).
  struct Saved {
    std::array<float, 12> calibration{};
    bool user_calibration = false;
    CertificateConfig certificate;
    ThermalConfig thermal;
    friend bool operator==(const Saved&, const Saved&) = default;
  };
  static Saved saved_of(const DeviceConfig& c) {
    return {c.calibration, c.user_calibration, c.certificate, c.thermal};
  }
  Saved start_;
  std::array<float, 12> staged_{};
  std::uint16_t staged_mask_ = 0;
  crypto::RawWindow window_;
  std::optional<crypto::RawWindow> closed_;
  std::uint32_t token_ = 0;
  std::int64_t last_fed_us_ = 0;
  std::uint8_t raw_divider_ = 1, raw_phase_ = 0, quiet_ = 0;
  std::array<std::int32_t, 3> block_sum_{};  // the good samples of the block so far
  int block_count_ = 0;
};

}  // namespace inclino::device
