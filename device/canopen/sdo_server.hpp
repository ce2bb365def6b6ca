// The CiA 301 SDO server state machine (expedited and segmented, upload and download): frames in,
// frames out, time passed in. No clock, no I/O, no locks (the caller serialises calls).
//
//   state        frame from the client               action / reply
//   idle         0x40 upload initiate                read once; <= 4 bytes: 0x43..0x4F (stay idle)
//                                                    > 4 bytes (or 0): 0x41 + size -> uploading
//   idle         0x22..0x2F expedited download        write at once; 0x60 (stay idle)
//   idle         0x21 + size / 0x20 segmented init   0x60 -> downloading (size > 256: 0x05040005)
//   uploading    0x60|t<<4 upload segment, t ok      next <= 7 bytes t<<4|n<<1|c; c: -> idle
//   downloading  000t nnnc download segment, t ok    0x20|t<<4; c: write all bytes, -> idle
//   up/down      wrong t                             abort 0x05030000 -> idle
//   up/down      anything else (a new initiate too)  abort 0x05040001 (transfer's index) -> idle
//   idle         a segment (no transfer)             abort 0x05040001, multiplexer 0:0
//   any          block (ccs 5/6), ccs 7, bad bits    abort 0x05040001
//   any          0x80 client abort                   no reply -> idle
//   any          DLC != 8, wrong id, RTR, extended   ignored, reported malformed (no timer reset)
//   up/down      poll(): idle > timeout_us           abort 0x05040000 -> idle
//
// Download checks: more than kMaxDownloadBytes collected -> 0x05040005 (out of memory: the
// server's buffer, CiA 301 §7.2.4.3.17; the object's own length is the target's check, 0x06070012);
// more bytes than the indicated size, or fewer at the last segment -> 0x06070010.
// A new initiate while a transfer is in progress aborts that transfer with 0x05040001 and is not
// served (as CANopenNode's CO_SDOserver.c: in a segment state, any other specifier is CO_SDO_AB_CMD
// and the server goes idle); the client sends it again. An empty value uploads segmented with
// size 0 and one last segment without data (0x0F).
// Sources: CiA 301 v4.2.0 §7.2.4.3.3-6 and §7.2.4.3.17; CANopenNode 301/CO_SDOserver.c
// (CO_SDO_receive, CO_SDOserver_process); node-canopen 6.2.1 source/protocol/sdo_client.js.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "protocol/can_frame.hpp"
#include "protocol/error.hpp"
#include "protocol/sdo.hpp"

namespace inclino::device {

// The object dictionary as the SDO server sees it (the device implements it).
class SdoTarget {
 public:
  virtual ~SdoTarget() = default;
  // index:sub's value as its wire bytes (numbers little-endian; a VISIBLE_STRING's characters, no
  // NUL).
  virtual protocol::Result<std::vector<std::uint8_t>> sdo_read(protocol::SdoAddress address,
                                                               std::int64_t now_us) = 0;
  // Writes `data` to index:sub; size_indicated false: an expedited download that gave no size
  // (all 4 data bytes passed; the target uses its type's size). The target checks access,
  // length, range.
  virtual protocol::Status sdo_write(protocol::SdoAddress address,
                                     std::span<const std::uint8_t> data, bool size_indicated,
                                     std::int64_t now_us) = 0;
};

struct SdoServerResult {
  std::optional<protocol::CanFrame> reply;  // to send on 0x580+node
  bool malformed = false;                   // ignored frame (wrong DLC...): count it
  bool aborted = false;                     // reply is an abort (count it)
};

class SdoServer {
 public:
  // Bytes a segmented download may carry (the server's buffer).
  static constexpr std::size_t kMaxDownloadBytes = 256;

  explicit SdoServer(int node, std::int64_t timeout_us = 1'000'000);
  // Changes the node id (0x600+node in, 0x580+node out); drops a transfer in progress.
  void set_node(int node);
  // A frame on 0x600+node: answers it (expedited or segmented, upload or download).
  SdoServerResult on_request(const protocol::CanFrame& frame, SdoTarget& target,
                             std::int64_t now_us);
  // Abort 0x05040000 for a segmented transfer idle longer than timeout_us (the device's CAN
  // thread polls every 20 ms while busy()).
  SdoServerResult poll(std::int64_t now_us);
  // Drops any transfer in progress without a frame (NMT reset communication, stopped state).
  void reset();
  // True while a segmented transfer is in progress.
  bool busy() const { return state_ != State::kIdle; }
  int node() const { return node_; }

 private:
  enum class State : std::uint8_t { kIdle, kUploading, kDownloading };

  SdoServerResult idle_request(const protocol::SdoClientFrame& request, SdoTarget& target,
                               std::int64_t now_us);
  SdoServerResult upload_segment(const protocol::SdoClientFrame& request, std::int64_t now_us);
  SdoServerResult download_segment(const protocol::SdoClientFrame& request, SdoTarget& target,
                                   std::int64_t now_us);
  // Ends the transfer and answers abort `code` with `address`.
  SdoServerResult abort(protocol::SdoAddress address, std::uint32_t code);
  SdoServerResult abort(protocol::SdoAddress address, protocol::Error error);
  SdoServerResult reply(const protocol::CanFrame& frame) const;

  int node_;
  std::int64_t timeout_us_;
  State state_ = State::kIdle;
  protocol::SdoAddress address_;      // the transfer's multiplexer
  bool toggle_ = false;               // the t bit the next segment request must carry
  bool size_indicated_ = false;       // download: the initiate gave a size
  std::uint32_t size_ = 0;            // download: the indicated size
  std::vector<std::uint8_t> buffer_;  // upload: the snapshot; download: the bytes so far
  std::size_t offset_ = 0;            // upload: bytes already sent
  std::int64_t last_us_ = 0;          // time of the transfer's last frame
};

}  // namespace inclino::device
