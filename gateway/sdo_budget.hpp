// The SDO budget a calibration batch shares (issue 15: no second of the batch over the bus load
// limit, not only its mean). In every window of window_ms (1 s) the bus carries
//
//   streams_max * window_s + admitted_frames * 135 bit  <=  limit_bits_per_s * window_s
//
//   streams_max     the largest total, during the window, of the continuous streams (Raw, Tilt,
//                   Accel, heartbeat; bit/s, worst-case stuffing: gateway/bus_plan.hpp) of the
//                   units in their session, as each unit sets them when it changes them
//   admitted_frames the SDO frames admitted in the window: a request counts 2 (itself and its
//                   answer); every SDO frame is 8 bytes (CiA 301), 135 bits at worst
//
// A request that would overrun the window waits until enough earlier frames have left it. One
// that exceeds even an empty window's budget (the streams alone at or over the limit) goes when
// the window holds no other SDO frame: waiting cannot make it fit, and the batch must not stall.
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

  explicit SdoBudget(double limit_bits_per_s, std::int64_t window_ms = 1000);
  // From now_ms on, `unit`'s continuous streams take bits_per_s (0: none, its session is over):
  // 0 when set; else (a rise the window has no room for yet) nothing changes and the ms to wait
  // before asking again (>= 1).
  std::int64_t set_streams(int unit, double bits_per_s, std::int64_t now_ms);
  // 0 when `frames` SDO frames may go now (they are counted from now_ms on); else how many ms to
  // wait before asking again (>= 1).
  std::int64_t admit(int frames, std::int64_t now_ms);
  // The SDO frames a window ending at now_ms may hold (streams_max taken out; may be negative).
  int frames_allowed(std::int64_t now_ms);

 private:
  // Forgets admitted frames and stream totals that no longer touch the window ending at now_ms.
  void expire(std::int64_t now_ms);
  // The largest stream total in force in the window ending at now_ms (after expire).
  double streams_max() const;
  // The SDO frames a window may hold beside streams of streams_max bit/s.
  int allowed_beside(double streams_max) const;
  // 0 when `frames` more fit beside streams_max (or the window holds no SDO frame), else the
  // ms until enough admitted frames have left the window.
  std::int64_t wait_for(int frames, double streams_max, std::int64_t now_ms) const;

  double limit_bits_per_s_;
  std::int64_t window_ms_;
  std::map<int, double> streams_;
  double streams_total_ = 0;
  // (from_ms, total): the stream total from from_ms on; the first entry is in force at the
  // window's start.
  std::deque<std::pair<std::int64_t, double>> totals_;
  std::deque<std::pair<std::int64_t, int>> admitted_;  // (at_ms, frames)
  int admitted_in_window_ = 0;
};

}  // namespace inclino::gateway
