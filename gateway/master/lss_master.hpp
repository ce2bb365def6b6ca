// CiA 305 LSS master of inclino-gateway: LSS fastscan finds unconfigured slaves (node-ID 0xFF)
// one at a time, then configure node-ID, store configuration and switch state global give each
// its node-ID. Frame layouts: protocol/lss.hpp; the slave: device/lss/lss_slave.hpp.
//
// Fastscan (CiA 305 "LSS identify fastscan", cs 0x51 [IDNumber BitChecked LSSSub LSSNext]):
//
//   step                               request (IDNumber, BitChecked, LSSSub, LSSNext)  steps
//   reset + presence check             (0, 0x80, 0, 0)      no answer: nobody unconfigured   1
//   per LSS number n, if scanned:      (id, b, n, n) for b = 31..0; a 0x4F answer means     32
//                                      "bit b of some slave's number n is as in id" (0);
//                                      silence means it is 1: id |= 1 << b
//   per LSS number n, always:          (id, 0, n, (n+1) mod 4): the slaves whose number n   1
//                                      equals id move on to n+1; after n = 3 (LSSNext 0 <
//                                      LSSSub) the one slave left is in LSS configuration
//
// So a full scan takes 1 + 4 x 33 = 133 steps; a number already known ("match", CANopenNode's
// CO_LSSmaster_FS_MATCH) takes 1. With several slaves the smallest number wins at each bit.
//
// Timing: a slave says "no" by keeping quiet, and identical answers of several slaves are one
// frame on a real bus but separate, skewed frames on vcan. So every fastscan step waits out its
// whole window (timeout_ms) and counts any 0x4F in it, as CANopenNode's CO_LSSmaster.c does
// (CO_LSSmaster_FsScanWait reads its receive flag only once the timeout expired); stale answers
// are dropped before each request. A copy later than the window corrupts the scan, which the
// check step then reports (kLost): choose the window above the bus's worst answer delay.
//
// Sources: CiA 305 v3.0 (LSS) as quoted in vendor manuals (TR-Electronic CM-36, maxon EPOS4
// communication guide); CANopenNode 305/CO_LSSmaster.c and CO_LSSmaster.h (fastscan state
// machine, scan/match per number, the per-step timeout); node-canopen 6.2.1
// source/protocol/lss.js (fastscan, configureNodeId, switchModeGlobal).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bus/can_iface.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/lss.hpp"
#include "protocol/nmt.hpp"

namespace inclino::gateway {

// Per LSS number (0 vendor-ID, 1 product-code, 2 revision-number, 3 serial-number): the value to
// match in one step, or nothing to scan its 32 bits.
using FastscanPlan = std::array<std::optional<std::uint32_t>, 4>;

// The master's side of one fastscan as a pure state machine: no I/O, no clock. start() gives the
// first request; after each request's window the caller reports whether any slave answered.
class Fastscan {
 public:
  enum class Status {
    kSend,       // send request() and report its window with step()
    kFound,      // found(): one slave with that address is now in LSS configuration
    kNoneFound,  // nobody answered the presence check: no unconfigured slave in waiting
    kLost,       // a check step went unanswered (a slave left, or an answer came late)
  };

  explicit Fastscan(FastscanPlan plan = {});
  // Starts over: the reset + presence-check request.
  protocol::CanFrame start();
  // The window of the last request ended; `answered`: at least one 0x4F came in it.
  Status step(bool answered);
  // The request to send now (after start() or a kSend).
  const protocol::CanFrame& request() const { return request_; }
  // The LSS address found (valid after kFound).
  const protocol::LssNumbers& found() const { return found_; }
  // Requests handed out since start().
  int steps() const { return steps_; }
  // The LSS number (LSSSub) being scanned or checked.
  std::uint8_t lss_sub() const { return sub_; }

 private:
  enum class Phase { kConfirm, kScan, kCheck, kDone };
  void begin_number(std::uint8_t sub);
  void emit(std::uint8_t bit_checked, std::uint8_t lss_next);

  FastscanPlan plan_;
  Phase phase_ = Phase::kDone;
  std::uint8_t sub_ = 0;
  std::uint8_t bit_ = 31;
  std::uint32_t id_number_ = 0;
  protocol::LssNumbers found_{};
  protocol::CanFrame request_;
  int steps_ = 0;
};

// The answer of a configure / store service: the slave's error code, or a timeout.
struct LssResult {
  bool answered = false;
  std::uint8_t error = 0;       // byte 1: 0 ok
  std::uint8_t spec_error = 0;  // byte 2 (meaningful when error is 255)
  bool ok() const { return answered && error == protocol::kLssOk; }
};

// "error 1 (node-ID out of range)" for a refused `command` (0x11, 0x13, 0x17), "no answer" for
// a timeout, "ok".
std::string lss_result_text(protocol::LssCommand command, const LssResult& result);

// What one fastscan over the bus came to.
struct FastscanOutcome {
  Fastscan::Status status = Fastscan::Status::kNoneFound;  // never kSend
  protocol::LssNumbers address{};                          // kFound
  int steps = 0;
  std::uint8_t lost_at_sub = 0;  // kLost: the LSS number whose check went unanswered
};

// The LSS services over a CAN interface. Time comes from `clock` (monotonic microseconds).
class LssMaster {
 public:
  using Clock = std::function<std::int64_t()>;
  // Default window of each LSS request: above vcan's answer skew in a TCG VM (docs/lss.md).
  static constexpr int kDefaultTimeoutMs = 200;
  // Default wait for the store configuration answer: the slave answers after writing its store
  // (an fsync; 200 ms and more in the TCG VM), and only one slave is in configuration, so a long
  // wait costs nothing when the answer comes early.
  static constexpr int kDefaultStoreTimeoutMs = 3000;

  // `bus` must outlive the master; the master sets its filters to 0x7E4 and 0x700..0x77F.
  LssMaster(bus::CanIface& bus, int timeout_ms = kDefaultTimeoutMs, Clock clock = nullptr);

  // One fastscan; on kFound the slave found is in LSS configuration.
  FastscanOutcome fastscan(const FastscanPlan& plan);
  // Switch state global (no answer); false when the bus refused the frame.
  bool switch_global(protocol::LssMode mode);
  // Switch state selective; true when the slave with `address` answered 0x44.
  bool switch_selective(const protocol::LssNumbers& address);
  // Configure node-ID (sent as given: the slave checks 1..127 and 0xFF).
  LssResult configure_node_id(std::uint8_t node_id);
  // Store configuration; the answer is awaited up to store_timeout_ms().
  LssResult store_configuration();
  void set_store_timeout_ms(int timeout_ms) { store_timeout_ms_ = timeout_ms; }
  int store_timeout_ms() const { return store_timeout_ms_; }
  // Inquire identity / node-ID (0x5A..0x5E): every value answered within one whole window
  // (several when several slaves are in configuration).
  std::vector<std::uint32_t> inquire(protocol::LssCommand command);
  // Waits up to timeout_ms for the boot-up 0x700+node [00]; true when it came. Boot-ups of
  // other nodes seen meanwhile are kept for later calls.
  bool wait_boot_up(int node, int timeout_ms);
  // Sends an NMT command to `node` (0: every node); false when the bus refused it.
  bool send_nmt(protocol::NmtCommand command, int node);
  // The bus refused a frame (text in last_error()).
  const std::string& last_error() const { return last_error_; }
  // 0x7E4 frames that came outside any window of theirs (dropped before a request).
  std::uint64_t stale_answers() const { return stale_answers_; }
  // LSS requests sent.
  std::uint64_t requests_sent() const { return requests_; }
  int timeout_ms() const { return timeout_ms_; }

 private:
  std::int64_t now_us() const;
  bool send(const protocol::CanFrame& frame);
  // Every LSS answer until `deadline_us`; stop_at: return at the first answer with that cs.
  std::vector<protocol::LssResponse> collect(std::int64_t deadline_us,
                                             std::optional<std::uint8_t> stop_at);
  // Sends `request`, waits up to timeout_ms for the first answer with cs `reply`.
  std::optional<protocol::LssResponse> exchange(const protocol::CanFrame& request,
                                                std::uint8_t reply, int timeout_ms);
  void drain();
  void note_frame(const bus::RxFrame& rx);

  bus::CanIface& bus_;
  int timeout_ms_;
  int store_timeout_ms_ = kDefaultStoreTimeoutMs;
  Clock clock_;
  std::string last_error_;
  std::uint64_t stale_answers_ = 0;
  std::uint64_t requests_ = 0;
  std::vector<int> boot_ups_;  // nodes whose boot-up was seen and not yet waited for
};

// inclino's identity matched in one step each (vendor-ID, product-code and revision: the 0x1018
// defaults of the object dictionary), the serial scanned: 37 fastscan steps a unit, not 133.
FastscanPlan inclino_identity_plan();

// One unit given a node-ID by assign().
struct LssAssignment {
  protocol::LssNumbers address{};
  int node = 0;
  bool booted = false;  // its boot-up with the new node-ID was heard
};

// What assign() came to.
struct AssignOutcome {
  std::vector<LssAssignment> assigned;
  bool ok = true;     // false: a scan was lost, a slave refused, or a unit did not boot
  std::string error;  // why not ok ("" when ok)
  int steps = 0;      // fastscan requests in all
};

// Fastscans until nobody answers; each unit found gets node-ID first_node, first_node + 1, ...
// (sent as is: the slave refuses 0 and 128..254), is told to store it, and is switched back to
// waiting, upon which it boots with it (awaited up to boot_timeout_ms). Stops at the first
// refusal or lost scan, which `error` names. `on_unit` is called as each unit is assigned.
AssignOutcome assign(LssMaster& master, int first_node, const FastscanPlan& plan,
                     int boot_timeout_ms,
                     const std::function<void(const LssAssignment&)>& on_unit = nullptr);

// Fastscans until nobody answers, leaving each unit found in configuration (so that the next
// scan skips it), then switches all back to waiting; their node-IDs are unchanged. `lost` is
// set when a scan was lost. `on_unit` is called as each unit is found.
std::vector<protocol::LssNumbers> scan_all(
    LssMaster& master, const FastscanPlan& plan, bool& lost, int& steps,
    const std::function<void(const protocol::LssNumbers&)>& on_unit = nullptr);

// What set_node_id() came to.
struct SetIdOutcome {
  bool ok = false;
  std::string error;        // why not ok
  int old_node = -1;        // the active node-ID the unit answered (0xFF unconfigured), -1 unknown
  bool reset_sent = false;  // an NMT reset communication went to old_node to apply the new one
  bool booted = false;      // the boot-up with the new node-ID was heard
};

// Selects the unit with `address` (switch state selective), configures and stores `node`, and
// switches it back to waiting. An unconfigured unit then boots with it (CiA 305); a configured
// one applies it at its next reset communication, which an NMT reset communication to its old
// node-ID asks for now. The boot-up is awaited up to boot_timeout_ms.
SetIdOutcome set_node_id(LssMaster& master, const protocol::LssNumbers& address, int node,
                         int boot_timeout_ms);

}  // namespace inclino::gateway
