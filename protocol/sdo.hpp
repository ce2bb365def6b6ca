// CiA 301 SDO (CiA 301 v4.2 §7.2.4.3): client request builders and response parsers (gateway),
// server request parser and response builders (device). Byte 0 is the command specifier (cs),
// 1-2 the index (little-endian), 3 the subindex, 4-7 the data; a segment has no multiplexer and
// carries up to 7 data bytes in 1-7. Always 8 bytes (DLC 8). Bits of byte 0 (t toggle, n bytes
// without data, e expedited, s size indicated, c last segment):
//
//   client -> server (0x600+n)              cs            server -> client (0x580+n)   cs
//   initiate download (§7.2.4.3.3)          001x nnes     initiate download response   0110 0000
//     expedited 4..1 bytes: 0x23/27/2B/2F, unsized expedited 0x22
//     segmented: 0x21 + size (uint32 in 4-7), 0x20 without size
//   download segment (§7.2.4.3.4)           000t nnnc     download segment response    001t 0000
//   initiate upload (§7.2.4.3.5)            0100 0000     initiate upload response     010x nnes
//     expedited 4..1 bytes: 0x43/47/4B/4F (0x42 unsized), segmented 0x41 + size, 0x40 without
//   upload segment (§7.2.4.3.6)             011t 0000     upload segment response      000t nnnc
//   abort (§7.2.4.3.17)                     1000 0000     abort                        1000 0000
//     + multiplexer + abort code (uint32 in 4-7)
//   block upload (ccs 5)                    101x xxxx     block download (scs 5)       101x xxxx
//   block download (ccs 6)                  110x xxxx     block upload (scs 6)         110x xxxx
//
// Segments: n = 7 - data bytes; the first segment of a transfer has t = 0, each next one flips it;
// the response echoes the request's t. x: reserved, sent as 0.
// Sources: CiA 301 v4.2.0 §7.2.4.3; CANopenNode 301/CO_SDOserver.c (state machine, bit masks);
// node-canopen 6.2.1 source/protocol/sdo_client.js (what the npm master sends and expects).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "protocol/can_frame.hpp"
#include "protocol/error.hpp"

namespace inclino::protocol {

// Command specifier bytes used on the wire.
enum SdoCommand : std::uint8_t {
  kSdoUploadRequest = 0x40,
  kSdoUpload4 = 0x43,  // expedited upload response, 4 bytes (0x47: 3, 0x4B: 2, 0x4F: 1)
  kSdoUpload3 = 0x47,
  kSdoUpload2 = 0x4B,
  kSdoUpload1 = 0x4F,
  kSdoUploadUnsized = 0x42,  // expedited, size not indicated (accepted by the client: 4 bytes)
  kSdoDownload4 = 0x23,      // expedited download request, 4 bytes (0x27: 3, 0x2B: 2, 0x2F: 1)
  kSdoDownload3 = 0x27,
  kSdoDownload2 = 0x2B,
  kSdoDownload1 = 0x2F,
  kSdoDownloadUnsized = 0x22,  // expedited, size not indicated (the server uses the type's size)
  kSdoDownloadResponse = 0x60,
  kSdoAbort = 0x80,
  kSdoDownloadSegmented = 0x21,         // initiate segmented download, size in bytes 4-7
  kSdoDownloadSegmentedUnsized = 0x20,  // initiate segmented download, no size
  kSdoUploadSegmented = 0x41,           // initiate upload response: segmented, size in 4-7
  kSdoUploadSegmentedUnsized = 0x40,    // initiate upload response: segmented, no size
  kSdoUploadSegmentRequest = 0x60,      // | t << 4 (client -> server)
  kSdoDownloadSegmentResponse = 0x20,   // | t << 4 (server -> client)
};

// Bytes of data one segment carries at most.
inline constexpr std::size_t kSdoSegmentBytes = 7;

// An SDO "multiplexer": object index and subindex.
struct SdoAddress {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  friend bool operator==(const SdoAddress&, const SdoAddress&) = default;
};

// A request as the server sees it.
struct SdoRequest {
  enum class Kind : std::uint8_t { kUpload, kDownload, kAbort };
  Kind kind = Kind::kUpload;
  SdoAddress address;
  std::uint32_t data = 0;  // download: the value bytes as little-endian; abort: the code
  std::uint8_t size = 0;   // download: 1..4, or 0 when the size is not indicated (0x22)
  friend bool operator==(const SdoRequest&, const SdoRequest&) = default;
};

// A response as the client sees it.
struct SdoResponse {
  enum class Kind : std::uint8_t { kUploadData, kDownloadAck, kAbort };
  Kind kind = Kind::kDownloadAck;
  SdoAddress address;
  std::uint32_t data = 0;  // upload: the value bytes as little-endian; abort: the abort code
  std::uint8_t size = 0;   // upload: 1..4
  friend bool operator==(const SdoResponse&, const SdoResponse&) = default;
};

// --- client side (gateway) ---
// Builds an upload (read) request to `node`.
CanFrame sdo_upload_request(int node, SdoAddress address);
// Builds an expedited download (write) request of `size` (1..4) bytes of `data` (little-endian).
CanFrame sdo_download_request(int node, SdoAddress address, std::uint32_t data, std::uint8_t size);
// Builds a client abort (0x80 on 0x600+n).
CanFrame sdo_client_abort(int node, SdoAddress address, std::uint32_t code);
// Parses an expedited response from `node` (0x580+n). kWrongId, kWrongDlc, kInvalidCommand (not
// an expedited response: segmented ones parse with parse_sdo_server_frame), kMalformed (bad size
// bits). An abort is a successful parse of Kind::kAbort.
Result<SdoResponse> parse_sdo_response(int node, const CanFrame& frame);
// Checks that `response` answers `request` (same address, matching kind); kAborted for an abort,
// kUnexpected for a mismatch.
Status match_sdo_response(const SdoRequest& request, const SdoResponse& response);

// --- server side (device) ---
// Parses an expedited request to `node` (0x600+n). kWrongId and kWrongDlc: ignore the frame;
// kInvalidCommand (segmented, block or unknown specifiers): answer sdo_abort_for(frame,
// kInvalidCommand). A server with segmented transfer uses parse_sdo_client_frame instead.
Result<SdoRequest> parse_sdo_request(int node, const CanFrame& frame);
// Builds the expedited upload response carrying `size` (1..4) bytes of `data`.
CanFrame sdo_upload_response(int node, SdoAddress address, std::uint32_t data, std::uint8_t size);
// Builds the download confirmation (0x60).
CanFrame sdo_download_response(int node, SdoAddress address);
// Builds a server abort (0x80 on 0x580+n) with a CiA 301 abort code.
CanFrame sdo_server_abort(int node, SdoAddress address, std::uint32_t code);
// Builds the server abort answering `request_frame` (its multiplexer) for `error`.
CanFrame sdo_abort_for(int node, const CanFrame& request_frame, Error error);

// --- segmented transfer (CiA 301 §7.2.4.3.3-6) ---

// Any frame a client sends, as the server sees it.
struct SdoClientFrame {
  enum class Kind : std::uint8_t {
    kUploadInitiate,     // 0x40
    kDownloadExpedited,  // 0x22/0x23/0x27/0x2B/0x2F: data, size (0: not indicated)
    kDownloadInitiate,   // 0x20/0x21: segmented; size_indicated, size
    kDownloadSegment,    // 000t nnnc: toggle, segment, last
    kUploadSegment,      // 011t 0000: toggle
    kAbort,              // 0x80: data = the abort code
    kBlockUpload,        // ccs 5 (not supported by this server)
    kBlockDownload,      // ccs 6 (not supported by this server)
  };
  Kind kind = Kind::kUploadInitiate;
  SdoAddress address;           // initiates, abort, block: bytes 1-3; segments: {0, 0}
  std::uint32_t data = 0;       // expedited download: value bytes little-endian; abort: the code
  std::uint32_t size = 0;       // expedited: 1..4 or 0; segmented initiate: the indicated size
  bool size_indicated = false;  // download initiate (expedited or segmented): s bit
  bool toggle = false;          // segments: t bit
  bool last = false;            // download segment: c bit
  std::array<std::uint8_t, kSdoSegmentBytes> segment{};  // download segment: its data bytes
  std::uint8_t segment_size = 0;                         // 0..7
  // The segment's data bytes.
  std::span<const std::uint8_t> segment_data() const { return {segment.data(), segment_size}; }
  friend bool operator==(const SdoClientFrame&, const SdoClientFrame&) = default;
};

// Any frame a server sends, as the client sees it.
struct SdoServerFrame {
  enum class Kind : std::uint8_t {
    kUploadExpedited,      // 0x42/0x43/0x47/0x4B/0x4F: data, size (1..4)
    kUploadInitiate,       // 0x40/0x41: segmented; size_indicated, size
    kUploadSegment,        // 000t nnnc: toggle, segment, last
    kDownloadInitiateAck,  // 0x60
    kDownloadSegmentAck,   // 001t 0000: toggle
    kAbort,                // 0x80: data = the abort code
  };
  Kind kind = Kind::kDownloadInitiateAck;
  SdoAddress address;           // initiate responses and abort: bytes 1-3; segments: {0, 0}
  std::uint32_t data = 0;       // expedited: value bytes little-endian; abort: the code
  std::uint32_t size = 0;       // expedited: 1..4; segmented initiate: the indicated size
  bool size_indicated = false;  // segmented initiate: s bit
  bool toggle = false;          // segments: t bit
  bool last = false;            // upload segment: c bit
  std::array<std::uint8_t, kSdoSegmentBytes> segment{};  // upload segment: its data bytes
  std::uint8_t segment_size = 0;                         // 0..7
  // The segment's data bytes.
  std::span<const std::uint8_t> segment_data() const { return {segment.data(), segment_size}; }
  friend bool operator==(const SdoServerFrame&, const SdoServerFrame&) = default;
};

// Server side: parses any frame to `node` (0x600+n). kWrongId, kWrongDlc: ignore the frame;
// kInvalidCommand (ccs 7, a reserved bit set, n without s, ...): answer an abort 0x05040001.
// Block requests parse (Kind::kBlockUpload/kBlockDownload) so the server can refuse them.
Result<SdoClientFrame> parse_sdo_client_frame(int node, const CanFrame& frame);
// Client side: parses any frame from `node` (0x580+n). kWrongId, kWrongDlc; kInvalidCommand
// (block responses, scs 7, unknown); kMalformed (reserved bits set).
Result<SdoServerFrame> parse_sdo_server_frame(int node, const CanFrame& frame);

// Client: initiates a segmented download (0x21 + size, or 0x20 when !size_indicated).
CanFrame sdo_download_initiate_request(int node, SdoAddress address, std::uint32_t size,
                                       bool size_indicated = true);
// Client: one download segment (000t nnnc) carrying data (at most 7 bytes; more are cut).
CanFrame sdo_download_segment_request(int node, bool toggle, std::span<const std::uint8_t> data,
                                      bool last);
// Client: asks for the next upload segment (0x60 | t << 4).
CanFrame sdo_upload_segment_request(int node, bool toggle);
// Server: answers an upload initiate with a segmented transfer (0x41 + size).
CanFrame sdo_upload_initiate_response(int node, SdoAddress address, std::uint32_t size);
// Server: one upload segment (000t nnnc) carrying data (at most 7 bytes; more are cut).
CanFrame sdo_upload_segment_response(int node, bool toggle, std::span<const std::uint8_t> data,
                                     bool last);
// Server: confirms a download segment (0x20 | t << 4).
CanFrame sdo_download_segment_response(int node, bool toggle);

// The multiplexer in bytes 1..3 of any SDO frame (no checks).
SdoAddress sdo_address_of(const CanFrame& frame);

// One CiA 301 abort code and its meaning.
struct AbortCodeInfo {
  std::uint32_t code;
  const char* meaning;
};
// The CiA 301 abort codes this device and the gateway use, with their meanings.
std::span<const AbortCodeInfo> sdo_abort_codes();
// The meaning of `code` ("unknown abort code" when it is not in the table).
const char* sdo_abort_meaning(std::uint32_t code);

}  // namespace inclino::protocol
