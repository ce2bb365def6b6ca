#include "device/canopen/nmt.hpp"

#include "protocol/nmt.hpp"

namespace inclino::device {

namespace P = protocol;

Nmt::Nmt(std::uint8_t node_id, bool auto_start) : node_id_(node_id), auto_start_(auto_start) {}

std::vector<P::CanFrame> Nmt::boot(std::int64_t now_us) {
  state_ = P::NmtState::kBootUp;
  period_ms_.reset();
  next_heartbeat_us_.reset();
  heartbeat_from_us_ = now_us;
  if (!configured()) return {};
  state_ = auto_start_ ? P::NmtState::kOperational : P::NmtState::kPreOperational;
  return {P::encode_heartbeat(node_id_, P::NmtState::kBootUp)};
}

Nmt::Outcome Nmt::on_command(const P::CanFrame& frame, std::int64_t /*now_us*/) {
  // A well-formed frame for another node is not ours to judge, whatever its command byte.
  if (frame.dlc == 2 && frame.data[1] != P::kNmtBroadcast && frame.data[1] != node_id_) return {};
  const auto request = P::parse_nmt(frame);
  if (!request) return Outcome{request.error() != P::Error::kWrongId, NmtAction::kNone, false};
  if (!configured() || state_ == P::NmtState::kBootUp) return {};  // not taking part in NMT yet

  const P::NmtState before = state_;
  Outcome out;
  switch (request->command) {
    case P::NmtCommand::kStart:
      state_ = P::NmtState::kOperational;
      break;
    case P::NmtCommand::kStop:
      state_ = P::NmtState::kStopped;
      break;
    case P::NmtCommand::kEnterPreOperational:
      state_ = P::NmtState::kPreOperational;
      break;
    case P::NmtCommand::kResetNode:
      state_ = P::NmtState::kBootUp;
      out.action = NmtAction::kResetNode;
      break;
    case P::NmtCommand::kResetCommunication:
      state_ = P::NmtState::kBootUp;
      out.action = NmtAction::kResetCommunication;
      break;
  }
  out.state_changed = state_ != before;
  return out;
}

std::optional<P::CanFrame> Nmt::poll_heartbeat(std::uint16_t period_ms, std::int64_t now_us) {
  if (!configured() || state_ == P::NmtState::kBootUp) return std::nullopt;
  if (!period_ms_) {
    period_ms_ = period_ms;  // the first poll after boot(): the schedule counts from the boot-up
  } else if (*period_ms_ != period_ms) {
    period_ms_ = period_ms;  // off, on or a new period: the schedule starts again from now
    heartbeat_from_us_ = now_us;
    next_heartbeat_us_.reset();
  }
  if (period_ms == 0) return std::nullopt;
  const std::int64_t period_us = static_cast<std::int64_t>(period_ms) * 1000;
  if (!next_heartbeat_us_) next_heartbeat_us_ = heartbeat_from_us_ + period_us;
  if (now_us < *next_heartbeat_us_) return std::nullopt;
  *next_heartbeat_us_ += period_us;
  if (*next_heartbeat_us_ <= now_us) *next_heartbeat_us_ = now_us + period_us;
  return P::encode_heartbeat(node_id_, state_);
}

}  // namespace inclino::device
