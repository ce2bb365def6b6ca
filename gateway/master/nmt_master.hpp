// The few NMT master services the gateway needs (CiA 301 §7.2.8.3): learn a node's state from
// its heartbeat, and command a state change.
#pragma once

#include <optional>

#include "bus/can_iface.hpp"
#include "protocol/frames.hpp"
#include "protocol/nmt.hpp"

namespace inclino::gateway {

// The NMT state in the next heartbeat of `node` (the bus must pass 0x700 + node), or none when
// no heartbeat comes within timeout_ms.
std::optional<protocol::NmtState> heartbeat_state(bus::CanIface& bus, int node, int timeout_ms);
// Sends the NMT command to `node` (0: every node); false when the bus refused the frame.
bool send_nmt(bus::CanIface& bus, protocol::NmtCommand command, int node);
// The state `node` shows first: its next heartbeat, or kOperational at once when one of its PDOs
// (TPDO1..4 at their default COB-IDs 0x180/0x280/0x380/0x480 + node) arrives first, since PDOs
// flow in operational only (CiA 301 7.3.2.2, table 84). The bus must pass those identifiers to
// benefit: a node sending Tilt every 10 ms is found in ~10 ms instead of up to one heartbeat
// period. None when neither comes within timeout_ms.
std::optional<protocol::NmtState> observed_state(bus::CanIface& bus, int node, int timeout_ms);
// Makes `node` operational: returns its state once operational (observed_state), starting it
// from pre-operational (NMT start, then its heartbeat says 0x05) or none when it does not answer.
std::optional<protocol::NmtState> ensure_operational(bus::CanIface& bus, int node, int timeout_ms,
                                                     bool& started);

}  // namespace inclino::gateway
