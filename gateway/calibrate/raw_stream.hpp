// The gateway's side of the Raw-window check of a calibration session. Raw frames carry an
// 8-bit counter and a CRC-8 (protocol/frames.hpp); the device closes a window at the end of each
// face (0x2200:3) and reports its first sequence number, count and sums with a MAC (0x2200:4,
// crypto/raw_mac.hpp). This stream unwraps the counters into session-wide sequence numbers
//
//   seq = expected + ((counter - expected) mod 256)      expected: seq of the last frame + 1
//
// (the session's first frame is seq 0), counts lost (counter gaps), corrupt (CRC) and repeated
// frames, keeps the samples of the open window, and accepts a report only when its MAC is right,
// it starts where the previous window ended, and its count and sums equal what was received
// over [first_seq, first_seq + count). More than 255 frames lost in a row are not seen as a gap,
// but they are missing from the sums; so that such a slip costs one window and not every later
// one, anchor(end) renumbers the received samples by a multiple of 256 so that the newest lies
// in [end - 64, end + 192) (the newest frame, read after the report, was sent about when the
// window closed at `end`). Pure: no clock, no I/O.
#pragma once

#include <cstdint>
#include <deque>
#include <span>
#include <string>

#include "crypto/raw_mac.hpp"
#include "protocol/frames.hpp"

namespace inclino::gateway {

class RawStream {
 public:
  // One Raw frame that passed its CRC; its session-wide sequence number (a repeat of the last
  // frame is counted and ignored).
  std::uint32_t add(const protocol::Raw& raw);
  // A frame on the Raw ID that failed its CRC (or was otherwise malformed).
  void note_corrupt() { ++corrupt_, ++window_faults_; }

  // The sequence number the next frame should carry.
  std::uint32_t next_seq() const { return next_seq_; }
  // True when frames up to `end_seq` (exclusive) have been received or passed.
  bool received_through(std::uint32_t end_seq) const {
    return static_cast<std::int32_t>(next_seq_ - end_seq) >= 0;
  }

  // Renumbers the samples (by a multiple of 256) so that the newest one is near `end_seq`, the
  // end of the window just closed; call it with every frame received so far taken. True when
  // they were renumbered (frames were lost unseen).
  bool anchor(std::uint32_t end_seq);
  // Checks the 48-byte report of 0x2200:4 against the samples received. Empty on success (the
  // next window starts after it); otherwise why the face is refused. A refused window is
  // skipped too, so that the next face can be checked.
  std::string check_report(std::span<const std::uint8_t> secret, std::uint32_t serial,
                           std::uint32_t token, std::span<const std::uint8_t> report);

  std::uint64_t lost() const { return lost_; }
  std::uint64_t corrupt() const { return corrupt_; }
  std::uint64_t repeated() const { return repeated_; }
  // Frames lost, corrupt or repeated since the current window started.
  std::uint64_t window_faults() const { return window_faults_; }
  // The first sequence number of the current window.
  std::uint32_t window_start() const { return window_start_; }

 private:
  struct Sample {
    std::uint32_t seq;
    std::int16_t ax, ay, az;
  };
  std::deque<Sample> samples_;  // of the open window, in order
  std::uint32_t next_seq_ = 0;
  std::uint32_t window_start_ = 0;
  bool any_ = false;
  std::uint64_t lost_ = 0, corrupt_ = 0, repeated_ = 0, window_faults_ = 0;
};

}  // namespace inclino::gateway
