// NMT node control and SYNC frames (CiA 301 §7.2.8.3.1 and §7.2.5.3.1), 11-bit IDs:
//
//   frame   COB-ID   DLC  byte 0                         byte 1
//   NMT     0x000    2    command specifier (cs)         node-ID (0 = all nodes, 1..127)
//   SYNC    0x080    0/1  counter 1..240 (only when 0x1019 > 1)
//
//   cs    command                      cs    command
//   0x01  start remote node            0x81  reset node
//   0x02  stop remote node             0x82  reset communication
//   0x80  enter pre-operational
//
// The SYNC COB-ID is 0x1005 (default 0x080); the counter runs 1..0x1019 and wraps to 1 (§7.5.2.41).
// Sources: CiA 301 v4.2 (as quoted in node-canopen 6.2.1 source/protocol/nmt.js and sync.js),
// CANopenNode 301/CO_NMT_Heartbeat.h (command values, DLC == 2 rule) and 301/CO_SYNC.c.
// NmtState itself is in protocol/frames.hpp (the heartbeat byte).
#pragma once

#include <cstdint>
#include <optional>

#include "protocol/can_frame.hpp"
#include "protocol/error.hpp"

namespace inclino::protocol {

inline constexpr std::uint32_t kNmtCobId = 0x000;
inline constexpr std::uint32_t kSyncCobId = 0x080;  // 0x1005 default
inline constexpr std::uint8_t kNmtBroadcast = 0;    // node byte addressing every node
inline constexpr std::uint8_t kSyncCounterMax = 240;

// NMT command specifiers (byte 0 of the NMT frame).
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};

// One NMT node-control request: the command and the node it addresses (0 = all).
struct NmtRequest {
  NmtCommand command = NmtCommand::kStart;
  std::uint8_t node = 0;
  friend bool operator==(const NmtRequest&, const NmtRequest&) = default;
};

// Encodes an NMT command frame (0x000, DLC 2, [cs, node]).
CanFrame encode_nmt(NmtCommand command, std::uint8_t node);
// Parses an NMT command frame: kWrongId (not a classic data frame on 0x000), kWrongDlc (DLC != 2),
// kMalformed (unknown command specifier or node byte above 127).
Result<NmtRequest> parse_nmt(const CanFrame& frame);

// A SYNC: its counter, or none when the SYNC has no data byte.
struct Sync {
  std::optional<std::uint8_t> counter;
  friend bool operator==(const Sync&, const Sync&) = default;
};

// Encodes a SYNC on cob_id: DLC 0 without a counter, DLC 1 with it.
CanFrame encode_sync(std::optional<std::uint8_t> counter, std::uint32_t cob_id = kSyncCobId);
// Parses a SYNC on cob_id: kWrongId (other ID, RTR or extended), kWrongDlc (DLC above 1),
// kOutOfRange (counter 0 or above 240).
Result<Sync> parse_sync(const CanFrame& frame, std::uint32_t cob_id = kSyncCobId);

// CiA 301 §7.3.5 Table "Restricted CAN-IDs": no configurable COB (SYNC, EMCY, PDO, SDO) may use
// 0x000, 0x001-0x07F, 0x101-0x180, 0x581-0x5FF, 0x601-0x67F, 0x6E0-0x6FF, 0x701-0x77F, 0x780-0x7FF.
constexpr bool restricted_can_id(std::uint32_t can_id) {
  return can_id <= 0x07F || (can_id >= 0x101 && can_id <= 0x180) ||
         (can_id >= 0x581 && can_id <= 0x5FF) || (can_id >= 0x601 && can_id <= 0x67F) ||
         (can_id >= 0x6E0 && can_id <= 0x6FF) || can_id >= 0x701;
}

}  // namespace inclino::protocol
