// The device's transmit trace (--trace-tx FILE): every CAN frame the device's CANopen socket
// accepted, one candump -L line each, so can-utils' canplayer and log2asc read the file:
//
//   (SECONDS.MICROS) IFACE ID#DATA        e.g. (1797465600.000250) vcan0 181#A00F000000000047
//
// The time is CLOCK_REALTIME in microseconds: for a frame that carries a sample (the TPDOs:
// Tilt, Accel, Raw, Alarm, also when a SYNC sends them) the time at which that sample was read
// from the source, for every other frame (boot-up, heartbeat, EMCY, SDO and LSS replies) the time
// it was sent. A listener's kernel receive timestamp minus this time is the sample-to-wire
// latency (bench/latency_bench.py). Lines are buffered and written out when the buffer fills
// and at flush() or destruction (a SIGKILL loses what was buffered). Thread-safe: the sampling
// and CAN threads both send.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>

#include "protocol/can_frame.hpp"

namespace inclino::device {

class TxTrace {
 public:
  // Creates or truncates `path`; throws std::runtime_error naming it when it cannot. `iface` is
  // the interface name written on each line; buffer_bytes is how much is kept before a write.
  TxTrace(const std::string& path, std::string iface, std::size_t buffer_bytes = 64 * 1024);
  ~TxTrace();
  TxTrace(const TxTrace&) = delete;
  TxTrace& operator=(const TxTrace&) = delete;

  // Appends the line of `frame` stamped time_us (CLOCK_REALTIME, microseconds since the epoch).
  void record(const protocol::CanFrame& frame, std::int64_t time_us);
  // Writes out what is buffered; false once a write has failed (later lines are dropped).
  bool flush();
  // Lines recorded so far.
  std::uint64_t lines() const;

 private:
  bool write_out_locked();

  mutable std::mutex mutex_;
  int fd_ = -1;
  std::string path_;
  std::string iface_;
  std::string buffer_;
  std::size_t buffer_bytes_;
  std::uint64_t lines_ = 0;
  bool failed_ = false;
};

// The current CLOCK_REALTIME time in microseconds since the Unix epoch.
std::int64_t realtime_now_us();

}  // namespace inclino::device
