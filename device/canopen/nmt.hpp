// NMT slave state machine and heartbeat producer (CiA 301 §7.3.2, Figure 48, Table 45).
//
//   from \ command      start (01)    stop (02)   pre-op (80)   reset node (81)   reset comm (82)
//   pre-operational     operational   stopped     -             reset node        reset comm
//   operational         -             stopped     pre-op        reset node        reset comm
//   stopped             operational   -           pre-op        reset node        reset comm
//   initialising        (ignored: the node does not take part in NMT until boot() ends it)
//
// Every command is accepted in every running state, including the resets from stopped (stopped
// only silences PDO, SDO, SYNC and EMCY; NMT and heartbeat stay active). A command naming the
// present state changes nothing. A reset leaves the node initialising until the device has
// performed it and calls boot() again, which sends the boot-up (0x700+n, [0x00]) and enters
// pre-operational, or operational when 0x1F80 bit 2 is 0 (auto_start, CiA 302-2; CANopenNode
// CO_NMT_STARTUP_TO_OPERATIONAL).
//
//   object                  initialising  pre-operational  operational  stopped
//   PDO                                                    x
//   SDO                                   x                x
//   SYNC, TIME, EMCY                      x                x
//   boot-up                 x
//   NMT, heartbeat                        x                x            x
//
// Node-ID 0xFF (unconfigured, CiA 305): no boot-up, no heartbeat, no NMT; the state stays
// initialising until LSS assigns a node-ID (set_node_id) and boot() runs again. This is
// CANopenNode's behaviour (CANopen.c stops initialisation at CO_ERROR_NODE_ID_UNCONFIGURED_LSS).
//
// Heartbeat: the real state every period_ms (0x1017; 0 = off), the first one a period after the
// boot-up; a late caller gets one heartbeat and the schedule restarts from then (no bursts), the
// rule the device's periodic frames always had. A new period restarts the schedule a new period
// from the change.
//
// Sources: CiA 301 v4.2 §7.3.2 (state diagram and Table "NMT states and communication objects",
// as reproduced in node-canopen 6.2.1 source/protocol/nmt.js and device manuals); CANopenNode
// 301/CO_NMT_Heartbeat.c (DLC == 2, node 0 or own, process order), CANopen.c (unconfigured node).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "protocol/can_frame.hpp"
#include "protocol/frames.hpp"

namespace inclino::device {

// What the device must do after an NMT command.
enum class NmtAction : std::uint8_t {
  kNone,
  kResetNode,           // reset the application (reload the store), then boot()
  kResetCommunication,  // reset communication parameters (re-read the node-ID), then boot()
};

class Nmt {
 public:
  inline static constexpr std::uint8_t kUnconfigured = 0xFF;

  // The result of one frame on 0x000.
  struct Outcome {
    bool malformed = false;  // DLC != 2, unknown command or node byte > 127: count it
    NmtAction action = NmtAction::kNone;
    bool state_changed = false;  // state() differs from before the frame
    friend bool operator==(const Outcome&, const Outcome&) = default;
  };

  // node_id 1..127, or 0xFF when unconfigured; auto_start = 0x1F80 bit 2 is 0.
  Nmt(std::uint8_t node_id, bool auto_start);

  // Initialisation done: the boot-up frame, then pre-operational (operational when auto_start).
  // Unconfigured node: no frame, the state stays initialising.
  std::vector<protocol::CanFrame> boot(std::int64_t now_us);
  // Handles a frame on 0x000 addressed to this node or to all (node 0); others are ignored.
  Outcome on_command(const protocol::CanFrame& frame, std::int64_t now_us);
  // The heartbeat when one is due at now_us (period_ms from 0x1017, 0 = off).
  std::optional<protocol::CanFrame> poll_heartbeat(std::uint16_t period_ms, std::int64_t now_us);

  // The present state (kBootUp while initialising).
  protocol::NmtState state() const { return state_; }
  // PDOs may be sent and received (operational only).
  bool pdo_allowed() const { return state_ == protocol::NmtState::kOperational; }
  // SDO requests are served (pre-operational and operational).
  bool sdo_allowed() const { return pre_or_operational(); }
  // EMCY (and SYNC) are active (pre-operational and operational).
  bool emcy_allowed() const { return pre_or_operational(); }
  // The node-ID used from the next boot() on (after LSS or a reset communication).
  void set_node_id(std::uint8_t node_id) { node_id_ = node_id; }
  std::uint8_t node_id() const { return node_id_; }
  // The node-ID is 1..127 (not 0xFF).
  bool configured() const { return protocol::valid_node(node_id_); }

 private:
  bool pre_or_operational() const {
    return state_ == protocol::NmtState::kPreOperational ||
           state_ == protocol::NmtState::kOperational;
  }

  std::uint8_t node_id_;
  bool auto_start_;
  protocol::NmtState state_ = protocol::NmtState::kBootUp;
  std::int64_t heartbeat_from_us_ = 0;  // the schedule's origin (boot-up or period change)
  std::optional<std::int64_t> next_heartbeat_us_;
  std::optional<std::uint16_t> period_ms_;  // the period of the last poll since boot()
};

}  // namespace inclino::device
