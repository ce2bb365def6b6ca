#include "device/security/calib_session.hpp"

#include "calib/model.hpp"
#include "protocol/object_dictionary.hpp"

namespace inclino::device {

namespace P = protocol;

const char* to_string(SessionState state) {
  switch (state) {
    case SessionState::kIdle:
      return "idle";
    case SessionState::kStreaming:
      return "streaming";
    case SessionState::kStaged:
      return "staged";
    case SessionState::kCommitted:
      return "committed";
  }
  return "?";
}

void CalibSession::start(const DeviceConfig& config, std::uint32_t token, std::int64_t now_us) {
  if (state_ != SessionState::kIdle) return;
  state_ = SessionState::kStreaming;
  token_ = token;
  last_fed_us_ = now_us;
  start_ = saved_of(config);
  staged_mask_ = 0;
  window_ = {};
  closed_.reset();
  raw_divider_ = 1;
  raw_phase_ = 0;
  quiet_ = 0;
  block_sum_ = {};
  block_count_ = 0;
}

P::Status CalibSession::set_raw_divider(std::uint8_t n) {
  if (!active()) return P::Error::kDeviceState;
  raw_divider_ = n < 1 ? 1 : n;
  raw_phase_ = 0;  // a new block starts with the next sample
  block_sum_ = {};
  block_count_ = 0;
  return P::Ok{};
}

std::optional<std::array<std::int16_t, 3>> CalibSession::raw_block(const std::int16_t (&lsb)[3],
                                                                   bool ok) {
  if (ok) {
    for (int i = 0; i < 3; ++i) block_sum_[i] += lsb[i];
    ++block_count_;
  }
  if (++raw_phase_ < raw_divider_) return std::nullopt;
  raw_phase_ = 0;
  if (block_count_ == 0) return std::nullopt;
  std::array<std::int16_t, 3> mean{};
  for (int i = 0; i < 3; ++i) {  // round half away from zero, in integers
    const std::int32_t s = block_sum_[i], m = block_count_;
    mean[i] = static_cast<std::int16_t>(s >= 0 ? (2 * s + m) / (2 * m) : -((-2 * s + m) / (2 * m)));
  }
  block_sum_ = {};
  block_count_ = 0;
  return mean;
}

P::Status CalibSession::set_quiet(std::uint8_t mask) {
  if (!active()) return P::Error::kDeviceState;
  quiet_ = mask;
  return P::Ok{};
}

std::uint8_t CalibSession::record_raw(std::int16_t ax_lsb, std::int16_t ay_lsb,
                                      std::int16_t az_lsb) {
  const auto counter = raw_counter();
  crypto::add_sample(window_, ax_lsb, ay_lsb, az_lsb);
  return counter;
}

P::Status CalibSession::close_window(std::uint32_t token) {
  if (!active()) return P::Error::kDeviceState;
  if (token != token_) return P::Error::kOutOfRange;
  closed_ = window_;
  window_ = crypto::next_window(window_);
  return P::Ok{};
}

P::Status CalibSession::keep_alive(std::uint32_t token, std::int64_t now_us) {
  if (!active()) return P::Error::kDeviceState;
  if (token != token_) return P::Error::kOutOfRange;
  last_fed_us_ = now_us;
  return P::Ok{};
}

void CalibSession::stage(std::uint8_t sub, float value) {
  if (sub < 1 || sub > 12) return;
  staged_[sub - 1u] = value;
  staged_mask_ = static_cast<std::uint16_t>(staged_mask_ | (1u << (sub - 1u)));
  if (state_ == SessionState::kStreaming && staged_mask_ == 0x0FFF) state_ = SessionState::kStaged;
}

P::Status CalibSession::commit(std::uint32_t crc, const calib::ParameterLimits& limits,
                               DeviceConfig& config, std::string& why) {
  if (staged_mask_ != 0x0FFF) return P::Error::kDeviceState;  // not all twelve staged
  if (crc != P::calib_crc32(staged_)) return P::Error::kCrcMismatch;
  calib::Params12 p{};
  std::copy(staged_.begin(), staged_.end(), p.begin());
  const auto findings = calib::validate(calib::from_params(p), limits);
  if (!findings.empty()) {
    why.clear();
    // The abort is the one calib/errors.hpp gives the findings: 0x08000020 when any finding
    // says so (non-finite, ill-conditioned), else 0x06090030.
    P::Error error = P::Error::kInvalidParams;
    for (const auto& f : findings) {
      if (!why.empty()) why += "; ";
      why += calib::reason_text(f.reason);
      why += ": " + f.detail;
      if (calib::sdo_abort_code(f.reason) == P::sdo_abort_code(P::Error::kCannotStore))
        error = P::Error::kCannotStore;
    }
    return error;
  }
  config.calibration = staged_;
  config.user_calibration = true;
  staged_mask_ = 0;
  if (state_ != SessionState::kIdle) state_ = SessionState::kCommitted;
  return P::Ok{};
}

bool CalibSession::end(DeviceConfig& config) {
  if (state_ == SessionState::kIdle) return false;
  state_ = SessionState::kIdle;
  staged_mask_ = 0;
  closed_.reset();
  raw_divider_ = 1;  // the session's bus settings end with it
  raw_phase_ = 0;
  quiet_ = 0;
  block_sum_ = {};
  block_count_ = 0;
  if (saved_of(config) == start_) return false;
  config.calibration = start_.calibration;
  config.user_calibration = start_.user_calibration;
  config.certificate = start_.certificate;
  config.thermal = start_.thermal;
  return true;
}

void CalibSession::stored(const DeviceConfig& config) {
  start_ = saved_of(config);
}

}  // namespace inclino::device
