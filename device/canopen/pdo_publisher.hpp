// TPDO scheduler and frame builder (CiA 301 §7.2.2, communication parameter 0x1800..0x1803).
// Four TPDOs with fixed mapping (layouts: protocol/frames.hpp):
//
//   TPDO  index   default COB-ID  data                 default type / event timer
//   1     0x1800  0x180+n         Tilt (E2E counter)   254 / 10 ms
//   2     0x1801  0x280+n         Accel                254 / 100 ms
//   3     0x1802  0x380+n         Raw (while a calibration session streams)  254 / 0 (every sample)
//   4     0x1803  0x480+n         Alarm (E2E counter)  254 / 0 (on change only)
//
//   0x180x sub 1 COB-ID: bit 31 = 1 PDO not valid (off), bit 30 RTR (ignored: never served),
//          bit 29 = 0 (11-bit only), bits 11..28 = 0, CAN-ID not restricted (CiA 301 §7.3.5)
//   sub 2 transmission type:
//     0        synchronous acyclic: on the next SYNC after a change (Tilt/Accel: the payload
//              differs from the last one sent; Raw: a new raw sample; Alarm: a new alarm change)
//     1..240   synchronous cyclic: on every n-th SYNC, with the data of the latest sample. The
//              first SYNC after reset()/configure() counts as SYNC 1, so frames go on SYNC n, 2n..
//              With sync_start s (sub 6, 1..240) and SYNCs carrying a counter, SYNCs are ignored
//              until the one whose counter is s, which counts as SYNC 1 ("regarded as the first
//              received SYNC", CiA 301); a SYNC without counter starts the count itself.
//     241..251 reserved; 252, 253 RTR-only: not supported, refused by check() (kOutOfRange,
//              SDO abort 0x06090030)
//     254, 255 event-driven: when the event timer elapses (sub 5, ms, 0 = off; the maximum gap:
//              a frame sent on a change restarts it) and, for Raw and Alarm, on change (a raw
//              sample / an alarm change offered). A late caller gets one frame, not a burst.
//   sub 3 inhibit time (100 us): minimum gap between two frames of an event-driven TPDO (CiA 301
//         defines it for 254/255 only; SYNC paces the others). A frame held back goes with the
//         first on_sample() at or after the inhibit end, with the latest data (an alarm change
//         superseded inside the inhibit time is not sent on its own).
//   sub 5 event timer (ms), sub 6 SYNC start value (0 = counter not used).
//   While a TPDO is valid its CAN-ID, inhibit time and SYNC start value may not change
//   (CiA 301 §7.5.2.35): check_change() says kDeviceState (SDO abort 0x08000022).
//
// The publisher owns the E2E alive counters of Tilt and Alarm (0..14, +1 per frame sent; they
// are kept across reset() so receivers see one stream) and fills them and the CRC in; a frame on
// a non-default COB-ID gets its CRC over that ID. The device calls on_sample()/on_sync() only
// while NMT is operational and reset() when it enters operational or resets communication.
//
// Sources: CiA 301 v4.2 §7.2.2.2 (transmission types), §7.5.2.35 (TPDO communication
// parameter), as described in CANopenNode 301/CO_PDO.h and implemented in 301/CO_PDO.c
// (OD_write_18xx value rules, CO_TPDO_process: event timer restart, inhibit, SYNC start) and
// node-canopen 6.2.1 source/protocol/pdo.js (n-th SYNC counting).
#pragma once

#include <algorithm>
#include <array>
#include <cassert>
#include <cstdint>
#include <optional>
#include <span>

#include "protocol/can_frame.hpp"
#include "protocol/error.hpp"
#include "protocol/frames.hpp"

namespace inclino::device {

// One TPDO's communication parameter (0x180x sub 1, 2, 3, 5, 6).
struct TpdoComm {
  std::uint32_t cob_id = 0;
  std::uint8_t transmission_type = 254;
  std::uint16_t inhibit_100us = 0;
  std::uint16_t event_timer_ms = 0;
  std::uint8_t sync_start = 0;
  friend bool operator==(const TpdoComm&, const TpdoComm&) = default;
};

// The TPDO numbers (0-based: TPDO1 is 0, parameter 0x1800 + tpdo).
enum Tpdo : int { kTpdoTilt = 0, kTpdoAccel = 1, kTpdoRaw = 2, kTpdoAlarm = 3 };
inline constexpr int kTpdoCount = 4;

// What one sensor sample offers the TPDOs.
struct PdoSample {
  protocol::Tilt tilt;  // counter ignored: the publisher fills it in
  protocol::Accel accel;
  std::optional<protocol::Raw> raw;             // present while a calibration session streams
  std::optional<protocol::Alarm> alarm_change;  // present when the alarm bits changed
  std::uint8_t paused = 0;  // TPDOs not sent now, bit 1 << Tpdo (a session's 0x2200:6)
};

// The frames one on_sample() / on_sync() call sends, in TPDO order: each TPDO sends at most one
// frame per call, so kTpdoCount frames held inline (the sampling path allocates nothing).
class PdoFrames {
 public:
  using value_type = protocol::CanFrame;
  using iterator = const protocol::CanFrame*;
  using const_iterator = const protocol::CanFrame*;

  // Appends a frame; at most kTpdoCount per call (one per TPDO).
  void push_back(const protocol::CanFrame& f) {
    assert(size_ < frames_.size());
    frames_[size_++] = f;
  }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const protocol::CanFrame& operator[](std::size_t i) const { return frames_[i]; }
  const protocol::CanFrame* begin() const { return frames_.data(); }
  const protocol::CanFrame* end() const { return frames_.data() + size_; }
  // The same frames in the same order.
  friend bool operator==(const PdoFrames& a, std::span<const protocol::CanFrame> b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end());
  }

 private:
  std::array<protocol::CanFrame, kTpdoCount> frames_{};
  std::size_t size_ = 0;
};

class PdoPublisher {
 public:
  inline static constexpr std::uint32_t kCobIdInvalid = 0x80000000u;
  inline static constexpr std::uint32_t kCobIdNoRtr = 0x40000000u;

  // node 1..127; every TPDO starts with default_comm().
  explicit PdoPublisher(int node);
  // The device's defaults for `tpdo` of `node` (table above).
  static TpdoComm default_comm(int tpdo, int node);
  // A new node-ID; COB-IDs at their default (base + old node) follow to base + node.
  void set_node(int node);
  // The communication parameter of `tpdo` (0..3).
  const TpdoComm& comm(int tpdo) const { return comm_.at(static_cast<std::size_t>(tpdo)); }

  // Value rules: kNoObject (tpdo not 0..3), kOutOfRange (COB-ID bits, restricted CAN-ID,
  // type 241..253, sync_start above 240).
  static protocol::Status check(int tpdo, const TpdoComm& comm);
  // check() plus the rules against the present value (kDeviceState, see above).
  protocol::Status check_change(int tpdo, const TpdoComm& next) const;
  // Applies a checked parameter; that TPDO's schedule restarts at now_us.
  void configure(int tpdo, const TpdoComm& comm, std::int64_t now_us);

  // A new sample: the frames due now (event timers, changes), counters filled in.
  PdoFrames on_sample(const PdoSample& sample, std::int64_t now_us);
  // A SYNC arrived (counter 0 when the SYNC has none): the synchronous frames due.
  PdoFrames on_sync(std::uint8_t counter, std::int64_t now_us);
  // Restarts every schedule at now_us (entering operational, reset communication): event timers
  // due at the first sample, SYNC counts from the next SYNC, nothing pending.
  void reset(std::int64_t now_us);

  // The alive counters the next Tilt / Alarm frame will carry.
  std::uint8_t tilt_counter() const { return tilt_counter_; }
  std::uint8_t alarm_counter() const { return alarm_counter_; }

 private:
  struct Schedule {
    std::int64_t next_event_us = 0;
    std::optional<std::int64_t> last_sent_us;
    bool pending = false;       // a change or elapsed timer waits (inhibit time / next SYNC)
    bool sync_started = false;  // cyclic: the SYNC counted as 1 has been seen
    std::uint16_t sync_count = 0;
    std::optional<std::array<std::uint8_t, 8>> last_data;  // of the last frame sent
  };
  bool valid(int tpdo) const { return (comm_[tpdo].cob_id & kCobIdInvalid) == 0; }
  bool has_data(int tpdo) const;
  bool changed(int tpdo, const PdoSample& sample) const;
  protocol::CanFrame build(int tpdo) const;
  protocol::CanFrame send(int tpdo, std::int64_t now_us);

  int node_;
  std::array<TpdoComm, kTpdoCount> comm_;
  std::array<Schedule, kTpdoCount> sched_{};
  bool has_sample_ = false;
  std::uint8_t paused_ = 0;  // the last sample's PdoSample::paused
  protocol::Tilt tilt_;
  protocol::Accel accel_;
  std::optional<protocol::Raw> raw_;
  protocol::Alarm alarm_;
  std::uint8_t tilt_counter_ = 0;
  std::uint8_t alarm_counter_ = 0;
};

}  // namespace inclino::device
