// The SDO budget a calibration batch shares (no second of the batch over the bus load
// limit, not only its mean). Every window (s, s + W] of W = window_ms (1 s) must carry
//
//   integral of R(t) dt over the window  +  135 bit * (admitted + 3 * units)  <=  limit * W
//
//   R(t)      the total at time t of the continuous streams (Raw, Tilt, Accel, heartbeat; bit/s
//             at worst-case stuffing: gateway/calibrate/bus_plan.hpp) of the units in their session, as
//             each unit sets them when it changes them: a step function, integrated exactly
//   admitted  the SDO frames admitted in the window: a request counts 2 (itself and its
//             answer); every SDO frame is 8 bytes (CiA 301), 135 bits at worst
//   units     the units with a stream in the window. Each keeps 3 frames in reserve for what the
//             integral does not count: a periodic stream's frame at the window's edge (50 Hz
//             integrates to 50 frames a second where a window can hold 51), and two Alarm TPDO
//             frames (pitch and roll change state at a table turn: at most 2 per unit in any 1 s
//             of a 16-unit batch, counted in a lossless candump capture on 2026-12-18)
//
// A request (or a unit raising its streams) at time t is checked against every window holding t:
// its part up to t as it was, its part after t with the streams as they are now (or as raised).
// Why that holds every window: a window's content changes only through events inside it. Its last
// admission or rise checked it with its future at the rate then in force, and the rate can only
// fall after that without a check. A window with no admission or rise holds streams no higher
// than one that was checked.
//
// A request that would overrun a window waits until enough of that window has left. One that
// exceeds even an empty window's budget (the streams alone at or over the limit) goes when the
// window holds no other SDO frame: waiting cannot make it fit, and the batch must not stall.
// Admitted frames cannot be taken back, so a unit raising its streams (starting its session)
// waits in the same way, before the request that raises them; lowering them never waits.
// Pure: time is passed in (ms on any monotonic clock), no I/O.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <utility>

#include "protocol/bus_load.hpp"

namespace inclino::gateway {

class SdoBudget {
 public:
  // An 8-byte standard frame at worst-case stuffing: 135 bits.
  static constexpr int kSdoFrameBits =
      protocol::can_frame_bits(false, 8, protocol::Stuffing::kWorstCase);
  // Frames each unit with a stream keeps in reserve in every window (see the top of this file).
  static constexpr int kReserveFramesPerUnit = 3;

  // How soon a unit whose rise had to wait asks again, at the most (ms).
  static constexpr std::int64_t kRiseRecheckMs = 20;

  explicit SdoBudget(double limit_bits_per_s, std::int64_t window_ms = 1000);
  // From now_ms on, `unit`'s continuous streams take bits_per_s (0: none, its session is over):
  // 0 when set; else (a rise the windows have no room for yet) nothing changes and the ms to wait
  // before asking again (1 ..kRiseRecheckMs). now_ms never goes back, here or in admit().
  std::int64_t set_streams(int unit, double bits_per_s, std::int64_t now_ms);
  // 0 when `frames` SDO frames may go now (they are counted from now_ms on); else how many ms to
  // wait before asking again (>= 1).
  std::int64_t admit(int frames, std::int64_t now_ms);
  // The SDO frames that could be admitted at now_ms (may be negative: the streams alone over).
  int frames_allowed(std::int64_t now_ms);

 private:
  // Forgets admitted frames, stream totals and stopped units that no longer touch a window
  // holding now_ms.
  void expire(std::int64_t now_ms);
  // The units whose streams reach into a window holding now_ms: streaming, or stopped after
  // now_ms - window_ms; with `extra` (a unit about to start) counted too.
  int reserve_units(int extra) const;
  // The bits the reserve of `units` units takes in every window.
  static double reserve_bits_of(int units);
  // The fullest window holding now_ms, in bits (the reserve of `units` included), with the
  // streams at future_bits_per_s after now_ms; in *clear_ms the time by which every window over
  // threshold_bits has left (0 when none is over).
  double fullest(double future_bits_per_s, int units, std::int64_t now_ms, double threshold_bits,
                 std::int64_t* clear_ms) const;
  // 0 when every window holding now_ms stays within the limit with `frames` more and the streams
  // at future_bits_per_s (or the window holds no SDO frame when nothing could fit), else the ms
  // until it would.
  std::int64_t wait_for(int frames, double future_bits_per_s, int units, std::int64_t now_ms) const;

  double limit_bits_per_s_;
  std::int64_t window_ms_;
  std::map<int, double> streams_;
  std::map<int, std::int64_t> stopped_ms_;  // units whose streams ended, and when
  double streams_total_ = 0;
  // (from_ms, total): the stream total from from_ms on; the first entry is in force at the
  // window's start.
  std::deque<std::pair<std::int64_t, double>> totals_;
  std::deque<std::pair<std::int64_t, int>> admitted_;  // (at_ms, frames), one entry per ms
  int admitted_in_window_ = 0;
};

}  // namespace inclino::gateway
