#include "protocol/nmt.hpp"

#include "protocol/frames.hpp"

namespace inclino::protocol {

namespace {

bool known_command(std::uint8_t cs) {
  switch (static_cast<NmtCommand>(cs)) {
    case NmtCommand::kStart:
    case NmtCommand::kStop:
    case NmtCommand::kEnterPreOperational:
    case NmtCommand::kResetNode:
    case NmtCommand::kResetCommunication:
      return true;
  }
  return false;
}

}  // namespace

CanFrame encode_nmt(NmtCommand command, std::uint8_t node) {
  CanFrame f;
  f.id = kNmtCobId;
  f.dlc = 2;
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

Result<NmtRequest> parse_nmt(const CanFrame& frame) {
  if (frame.extended || frame.rtr || frame.id != kNmtCobId) return Error::kWrongId;
  if (frame.dlc != 2) return Error::kWrongDlc;
  if (!known_command(frame.data[0]) || frame.data[1] > kMaxNode) return Error::kMalformed;
  return NmtRequest{static_cast<NmtCommand>(frame.data[0]), frame.data[1]};
}

CanFrame encode_sync(std::optional<std::uint8_t> counter, std::uint32_t cob_id) {
  CanFrame f;
  f.id = cob_id & 0x7FF;
  if (counter) {
    f.dlc = 1;
    f.data[0] = *counter;
  }
  return f;
}

Result<Sync> parse_sync(const CanFrame& frame, std::uint32_t cob_id) {
  if (frame.extended || frame.rtr || frame.id != (cob_id & 0x7FF)) return Error::kWrongId;
  if (frame.dlc > 1) return Error::kWrongDlc;
  if (frame.dlc == 0) return Sync{};
  if (frame.data[0] == 0 || frame.data[0] > kSyncCounterMax) return Error::kOutOfRange;
  return Sync{frame.data[0]};
}

}  // namespace inclino::protocol
