// EMCY producer and error history (CiA 301 §7.2.7, objects 0x1001, 0x1003, 0x1014, 0x1015).
//
// EMCY frame (COB-ID 0x1014, default 0x080+n, 8 bytes):
//   0-1 error code (LE)   2 error register 0x1001   3-7 manufacturer-specific
//
// Error state machine (CiA 301 §7.2.7.1): raising a condition that is not active sends its code
// and pushes it into 0x1003; clearing one sends 0x0000 "error reset" with the error register
// that remains (0x00 once the last one has cleared; CiA 301 transition "one, but not all errors
// gone" allows the reset with the remaining register, CANopenNode sends it on every clear).
// Raising an active condition, or clearing one that is not active, does nothing.
//
//   0x1001 bit  0 generic (any error active)  1 current  2 voltage  3 temperature
//               4 communication  5 device profile  6 reserved (0)  7 manufacturer
//   0x1003 sub 0 = number of entries (0..8; write 0 to clear, other values are refused),
//          sub k = k-th newest error: bits 0-15 error code, bits 16-31 additional information
//          (here manufacturer bytes 3-4 of its EMCY frame, little-endian).
//   0x1014 bit 31 = 1: EMCY not valid (no frames; register and history still kept),
//          bits 11-30 = 0, bits 0-10 the CAN-ID (not one of CiA 301's restricted CAN-IDs);
//          the CAN-ID may only change while bit 31 is set.
//   0x1015 inhibit time in 100 us: two EMCY frames are at least that far apart.
//
// Frames wait in a FIFO of kQueueDepth; poll() hands out the oldest once the inhibit time allows.
// Overflow: a frame raised while kQueueDepth frames wait is dropped and counted (dropped());
// the register and 0x1003 still record it. The device calls poll() only while NMT allows EMCY
// (pre-operational, operational): frames raised while stopped wait for it.
//
// Error codes: CiA 301 v4.2 Table 21 "Emergency error codes" (as listed in device manuals, e.g.
// Lika SFA-5000/10000 CANopen manual §6, and CANopenNode 301/CO_Emergency.h CO_EMC_*).
// Sources: CiA 301 §7.2.7 and §7.5.2 (0x1001, 0x1003, 0x1014, 0x1015 descriptions as in
// CANopenNode's CANopenEditor object texts); CANopenNode 301/CO_Emergency.c (0x1003 read/write,
// 0x1014 write rules, inhibit timer), node-canopen 6.2.1 source/protocol/emcy.js.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "protocol/can_frame.hpp"
#include "protocol/error.hpp"
#include "protocol/frames.hpp"

namespace inclino::device {

// CiA 301 Table 21 error codes this device uses.
namespace emcy_code {
inline constexpr std::uint16_t kErrorReset = 0x0000;       // error reset or no error
inline constexpr std::uint16_t kDeviceHardware = 0x5000;   // device hardware: sensor fault
inline constexpr std::uint16_t kDataSet = 0x6300;          // data set: parameter store corrupt
inline constexpr std::uint16_t kCommunication = 0x8100;    // communication, generic
inline constexpr std::uint16_t kCanOverrun = 0x8110;       // CAN overrun (objects lost)
inline constexpr std::uint16_t kErrorPassive = 0x8120;     // CAN in error passive mode
inline constexpr std::uint16_t kBusOffRecovered = 0x8140;  // recovered from bus off
static_assert(kDeviceHardware == protocol::kEmcyDeviceHardware &&
              kDataSet == protocol::kEmcyDataSet && kCanOverrun == protocol::kEmcyCanOverrun &&
              kCommunication == protocol::kEmcyCommunication);
}  // namespace emcy_code

// Error register (0x1001) bits, CiA 301 §7.5.2.2.
enum ErrorRegisterBit : std::uint8_t {
  kErrRegGeneric = 1u << 0,
  kErrRegCurrent = 1u << 1,
  kErrRegVoltage = 1u << 2,
  kErrRegTemperature = 1u << 3,
  kErrRegCommunication = 1u << 4,
  kErrRegDeviceProfile = 1u << 5,
  kErrRegManufacturer = 1u << 7,
};

class Emcy {
 public:
  inline static constexpr std::size_t kQueueDepth = 8;
  inline static constexpr std::uint8_t kHistoryDepth = 8;  // 0x1003 sub 1..8
  inline static constexpr std::uint32_t kCobIdInvalid = 0x80000000u;
  using Manufacturer = std::array<std::uint8_t, 5>;

  // node 1..127: the COB-ID is 0x080+node until set_cob_id says otherwise.
  explicit Emcy(int node);
  // A new node-ID; a COB-ID at its default (0x080+old node) follows to 0x080+node.
  void set_node(int node);

  // Raises condition `code` with its 0x1001 bits (bit 0 is implied); true when it was not active.
  bool raise(std::uint16_t code, std::uint8_t register_bits, const Manufacturer& manufacturer = {});
  // Clears condition `code`; true when it was active (an error reset is then queued).
  bool clear(std::uint16_t code, const Manufacturer& manufacturer = {});
  // Condition `code` is active.
  bool active(std::uint16_t code) const;
  // The error register 0x1001.
  std::uint8_t error_register() const;

  // The next frame when one waits and the inhibit time since the last frame has passed.
  std::optional<protocol::CanFrame> poll(std::int64_t now_us);
  // Frames waiting.
  std::size_t pending() const { return queue_.size(); }
  // Frames dropped because kQueueDepth frames were already waiting.
  std::uint32_t dropped() const { return dropped_; }

  // 0x1003 read: sub 0 = count, sub 1..count = entry (kNoSubindex beyond).
  protocol::Result<std::uint32_t> read_history(std::uint8_t sub) const;
  // 0x1003 write: sub 0 value 0 clears; other values kOutOfRange (0x06090030); sub 1..8
  // kReadOnly; above kNoSubindex.
  protocol::Status write_history(std::uint8_t sub, std::uint32_t value);

  // 0x1014 as read.
  std::uint32_t cob_id() const { return cob_id_; }
  // The value rules of 0x1014 (reserved bits, restricted CAN-IDs): kOutOfRange.
  static protocol::Status check_cob_id(std::uint32_t value);
  // Writes 0x1014: check_cob_id, and kDeviceState for a new CAN-ID while the EMCY is valid.
  protocol::Status set_cob_id(std::uint32_t value);
  // 0x1015 (100 us units).
  std::uint16_t inhibit_100us() const { return inhibit_100us_; }
  void set_inhibit_100us(std::uint16_t inhibit_100us) { inhibit_100us_ = inhibit_100us; }

 private:
  struct Condition {
    std::uint16_t code;
    std::uint8_t register_bits;
  };
  void queue(std::uint16_t code, const Manufacturer& manufacturer);
  bool valid() const { return (cob_id_ & kCobIdInvalid) == 0; }

  int node_;
  std::uint32_t cob_id_;
  std::uint16_t inhibit_100us_ = 0;
  std::vector<Condition> active_;
  std::deque<protocol::Emcy> queue_;
  std::uint32_t dropped_ = 0;
  std::deque<std::uint32_t> history_;  // newest first
  std::optional<std::int64_t> last_sent_us_;
};

}  // namespace inclino::device
