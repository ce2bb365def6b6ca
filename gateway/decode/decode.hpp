// The pure part of `inclino-gateway decode`: classify one logged CAN frame as an inclino frame,
// check its E2E protection against the stream so far, decode its signals, and append it to an
// output buffer as one JSON line or one CSV line. No I/O, no clock: the command feeds it.
//
// Streams (continuity per node and frame type):
//   Tilt, Alarm  counter c = byte 5 in 0..14, lost = (c - last - 1) mod 15 when c != last + 1
//   Raw          counter c = byte 6 in 0..255, lost = (c - last - 1) mod 256
//   CRC          byte 7 = CRC-8/SAE-J1850 over (id & 0xFF), (id >> 8) & 0xFF, bytes 0..6
// A CRC error or a malformed frame leaves its stream unchanged; a repeat too (docs/protocol.md §2).
// There is no timeout: a log is read after the fact, and a gap in time is not a lost frame.
//
// Bus statistics (`decode --stats`), per stream and for the whole log, over its time span
// T = last time - first time of the log's classic frames (protocol/bus_load.hpp for the bits):
//   frames/s = frames / T,   bit/s = sum of can_frame_bits(frame) / T,   load % = 100 bit/s / rate
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "protocol/bus_load.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/candump.hpp"
#include "protocol/e2e.hpp"
#include "protocol/error.hpp"
#include "protocol/frames.hpp"
#include "protocol/j1939.hpp"

namespace inclino::gateway {

// The inclino frames `decode` knows: the CANopen PDOs, then the J1939 PGNs.
enum class FrameKind : std::uint8_t { kTilt, kAccel, kRaw, kAlarm, kSsi2, kSsi, kDm1 };
inline constexpr int kFrameKinds = 7;
// "Tilt", "SSI2", ...
const char* to_string(FrameKind kind);
// True for the J1939 kinds (addressed by source address, not by node).
constexpr bool is_j1939(FrameKind kind) {
  return kind >= FrameKind::kSsi2;
}

// One decoded frame. Only the member of `kind` is meaningful, and only when `valid`.
struct Decoded {
  FrameKind kind = FrameKind::kTilt;
  int address = 0;  // CANopen node 1..127, or J1939 source address 0..255
  // The E2E verdict (protocol/e2e.hpp, never kTimedOut); none for the frames without protection
  // (Accel, J1939).
  std::optional<protocol::E2eStatus> e2e;
  int lost = 0;  // frames missing before this one (kLost only)
  // The signals were decoded: false after a CRC error, a malformed frame or a refused value.
  bool valid = false;
  std::optional<protocol::Error> error;  // why a decoder refused the frame (valid false)
  protocol::Tilt tilt;
  protocol::Accel accel;
  protocol::Raw raw;
  protocol::Alarm alarm;
  protocol::j1939::Ssi2 ssi2;
  protocol::j1939::Ssi ssi;
  protocol::j1939::Dm1 dm1;
};

// Counts of one stream (one node or source address, one frame kind).
struct StreamStats {
  std::uint64_t frames = 0, ok = 0, crc = 0, repeated = 0, malformed = 0;
  std::uint64_t gaps = 0, lost_frames = 0;  // kLost verdicts, and the frames they miss
  std::uint64_t refused = 0;                // signals refused by the decoder
};

// Decodes a log frame by frame, keeping the E2E state of every stream.
class LogDecoder {
 public:
  // Decodes `frame` into `out`; false (and `out` untouched) when it is not an inclino frame.
  bool decode(const protocol::CanFrame& frame, Decoded& out);
  // The counts of the stream of `kind` from `address`.
  const StreamStats& stats(FrameKind kind, int address) const {
    return streams_[static_cast<int>(kind)][address & 0xFF].stats;
  }

 private:
  struct Stream {
    protocol::CounterStream counter;
    StreamStats stats;
  };
  // The E2E verdict, given what the frame's decoder said (nullopt: decoded).
  static protocol::E2eVerdict check(Stream& s, const protocol::CanFrame& frame,
                                    std::optional<protocol::Error> decoded);
  std::array<std::array<Stream, 256>, kFrameKinds> streams_{};
};

// Where a frame was logged.
struct LogStamp {
  std::int64_t time_us = 0;
  std::string_view iface;
};

// One candump -L line with its interface as a view into the line.
struct LogLine {
  LogStamp stamp;
  protocol::CanFrame frame;
};

// Parses one candump -L line as protocol::parse_candump_view does (protocol/candump.hpp's one
// parser); false for any text it refuses.
bool parse_candump_fast(std::string_view text, LogLine& out);
// Parses the line at p in a buffer ending at `end` as protocol::parse_candump_line does: the
// address of its newline, or nullptr (`out` then unspecified) when the line is not well-formed or
// has no newline before `end`.
inline const char* parse_candump_fast_line(const char* p, const char* end, LogLine& out) {
  return protocol::parse_candump_line(p, end, out.stamp.time_us, out.stamp.iface, out.frame);
}

// The most bytes write_json or write_csv writes for a frame logged on `iface`.
std::size_t line_bytes_max(std::string_view iface);
// Writes one JSON object and a newline at `p` (room for line_bytes_max(stamp.iface) bytes) and
// returns its end, e.g.
// {"time":1700000000.000100,"iface":"vcan0","node":1,"frame":"Tilt","e2e":"ok",
//  "pitch_deg":12.34,"roll_deg":-5.67,"status":1,"counter":3}
// Times are >= 0 (the parsers give no other).
char* write_json(char* p, const LogStamp& stamp, const Decoded& d);
// Appends what write_json writes to `out`.
void append_json(std::string& out, const LogStamp& stamp, const Decoded& d);
// The CSV header line (with its newline): time,iface,node,sa,frame,e2e,lost,error,signals
std::string_view csv_header();
// Writes one CSV line at `p` as write_json does; `signals` is name=value pairs joined by ';'.
char* write_csv(char* p, const LogStamp& stamp, const Decoded& d);
// Appends what write_csv writes to `out`.
void append_csv(std::string& out, const LogStamp& stamp, const Decoded& d);

// Frames and wire bits of a log, per stream and in all, for `decode --stats`.
class LogStats {
 public:
  struct Count {
    std::uint64_t frames = 0;
    std::uint64_t bits_worst = 0, bits_nominal = 0;  // sums of can_frame_bits
  };
  // Counts one classic frame of the log (every frame, inclino's or not) logged at time_us.
  void add(const protocol::CanFrame& frame, std::int64_t time_us);
  // Counts `frame` (already given to add) to the stream of kind and address too.
  void add_stream(FrameKind kind, int address, const protocol::CanFrame& frame);
  const Count& total() const { return total_; }
  const Count& stream(FrameKind kind, int address) const {
    return streams_[static_cast<int>(kind)][address & 0xFF];
  }
  // The frames of no inclino stream: total minus the streams.
  Count other() const;
  // Last minus first frame time, microseconds (0 for fewer than two frames).
  std::int64_t span_us() const { return total_.frames < 2 ? 0 : last_us_ - first_us_; }

 private:
  Count total_;
  std::int64_t first_us_ = 0, last_us_ = 0;
  std::array<std::array<Count, 256>, kFrameKinds> streams_{};
};

// The bit rates the summary gives the load for: 125, 250, 500, 1000 kbit/s.
inline constexpr std::array<int, 4> kStatsBitRates = {125000, 250000, 500000, 1000000};
// The J1939 PGN of a J1939 kind (SSI2 61481, SSI 61459, DM1 65226); 0 for the CANopen kinds.
std::uint32_t pgn_of(FrameKind kind);

// Appends the summary as text: the log's span, frames/s, bit/s and load per bit rate, then one
// row per stream (frames, frames/s, bit/s worst and nominal, E2E counts) and the other frames.
void append_stats_text(std::string& out, const LogStats& stats, const LogDecoder& decoder);
// Appends the summary as one JSON object and a newline: {"type":"stats",...} (see cmd_decode).
void append_stats_json(std::string& out, const LogStats& stats, const LogDecoder& decoder);

}  // namespace inclino::gateway
