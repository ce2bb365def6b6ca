#include "protocol/sdo.hpp"

#include <algorithm>
#include <array>

#include "protocol/frames.hpp"

namespace inclino::protocol {

namespace {

CanFrame sdo_frame(std::uint32_t base, int node, std::uint8_t cs, SdoAddress a,
                   std::uint32_t data) {
  CanFrame f;
  f.id = base + static_cast<std::uint32_t>(node & 0x7F);
  f.dlc = 8;
  f.data[0] = cs;
  f.data[1] = static_cast<std::uint8_t>(a.index & 0xFF);
  f.data[2] = static_cast<std::uint8_t>(a.index >> 8);
  f.data[3] = a.sub;
  for (int i = 0; i < 4; ++i) f.data[4 + i] = static_cast<std::uint8_t>(data >> (8 * i));
  return f;
}

std::uint32_t data_of(const CanFrame& f) {
  return static_cast<std::uint32_t>(f.data[4]) | (static_cast<std::uint32_t>(f.data[5]) << 8) |
         (static_cast<std::uint32_t>(f.data[6]) << 16) |
         (static_cast<std::uint32_t>(f.data[7]) << 24);
}

std::uint32_t mask(std::uint32_t data, std::uint8_t size) {
  return size >= 4 ? data : data & ((1u << (8 * size)) - 1);
}

// n: number of bytes in 4..7 that carry no data (bits 3..2 of an expedited specifier).
std::uint8_t size_bits(std::uint8_t size) {
  return static_cast<std::uint8_t>((4 - size) << 2);
}

Status check_id(std::uint32_t base, int node, const CanFrame& f) {
  if (!valid_node(node) || f.extended || f.rtr || f.id != base + static_cast<std::uint32_t>(node))
    return Error::kWrongId;
  if (f.dlc != 8) return Error::kWrongDlc;
  return Ok{};
}

constexpr std::array kAbortCodes = std::to_array<AbortCodeInfo>({
    {0x05030000, "toggle bit not alternated"},
    {0x05040000, "SDO protocol timed out"},
    {0x05040001, "client/server command specifier not valid or unknown"},
    {0x05040005, "out of memory"},
    {0x06010000, "unsupported access to an object"},
    {0x06010001, "attempt to read a write only object"},
    {0x06010002, "attempt to write a read only object"},
    {0x06020000, "object does not exist in the object dictionary"},
    {0x06040041, "object cannot be mapped to the PDO"},
    {0x06040043, "general parameter incompatibility reason"},
    {0x06040047, "general internal incompatibility in the device"},
    {0x06060000, "access failed due to a hardware error"},
    {0x06070010, "data type does not match, length of service parameter does not match"},
    {0x06070012, "data type does not match, length of service parameter too high"},
    {0x06070013, "data type does not match, length of service parameter too low"},
    {0x06090011, "sub-index does not exist"},
    {0x06090030, "invalid value for parameter (download only)"},
    {0x06090031, "value of parameter written too high (download only)"},
    {0x06090032, "value of parameter written too low (download only)"},
    {0x06090036, "maximum value is less than minimum value"},
    {0x08000000, "general error"},
    {0x08000020, "data cannot be transferred or stored to the application"},
    {0x08000021, "data cannot be transferred or stored because of local control"},
    {0x08000022, "data cannot be transferred or stored because of the present device state"},
    {0x08000024, "no data available"},
});

// Copies `data` (at most 7 bytes) into bytes 1-7 of a segment and returns cs bits n and c.
std::uint8_t put_segment(CanFrame& f, std::span<const std::uint8_t> data, bool last) {
  const std::size_t count = std::min(data.size(), kSdoSegmentBytes);
  for (std::size_t i = 0; i < count; ++i) f.data[1 + i] = data[i];
  return static_cast<std::uint8_t>(((kSdoSegmentBytes - count) << 1) | (last ? 0x01 : 0x00));
}

// Reads the 7 - n data bytes of a segment (cs bits 3..1 are n).
template <class Frame>
void get_segment(const CanFrame& f, Frame& out) {
  out.segment_size = static_cast<std::uint8_t>(kSdoSegmentBytes - ((f.data[0] >> 1) & 0x07));
  for (std::size_t i = 0; i < out.segment_size; ++i) out.segment[i] = f.data[1 + i];
}

CanFrame segment_frame(std::uint32_t base, int node, std::uint8_t cs) {
  return sdo_frame(base, node, cs, SdoAddress{}, 0);
}

std::uint8_t toggle_bit(bool toggle) {
  return toggle ? 0x10 : 0x00;
}

}  // namespace

CanFrame sdo_upload_request(int node, SdoAddress address) {
  return sdo_frame(kSdoRxBase, node, kSdoUploadRequest, address, 0);
}

CanFrame sdo_download_request(int node, SdoAddress address, std::uint32_t data, std::uint8_t size) {
  if (size < 1 || size > 4) size = 4;
  return sdo_frame(kSdoRxBase, node, static_cast<std::uint8_t>(0x23 | size_bits(size)), address,
                   mask(data, size));
}

CanFrame sdo_client_abort(int node, SdoAddress address, std::uint32_t code) {
  return sdo_frame(kSdoRxBase, node, kSdoAbort, address, code);
}

Result<SdoResponse> parse_sdo_response(int node, const CanFrame& f) {
  if (auto s = check_id(kSdoTxBase, node, f); !s) return s.error();
  const std::uint8_t cs = f.data[0];
  const SdoAddress a = sdo_address_of(f);
  if (cs == kSdoAbort) return SdoResponse{SdoResponse::Kind::kAbort, a, data_of(f), 4};
  if (cs == kSdoDownloadResponse) return SdoResponse{SdoResponse::Kind::kDownloadAck, a, 0, 0};
  if ((cs & 0xE0) == 0x40 && (cs & 0x02)) {   // scs 2, expedited
    if (cs & 0x10) return Error::kMalformed;  // reserved bit 4 must be 0
    const std::uint8_t size =
        (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : std::uint8_t{4};
    return SdoResponse{SdoResponse::Kind::kUploadData, a, mask(data_of(f), size), size};
  }
  return Error::kInvalidCommand;
}

Status match_sdo_response(const SdoRequest& request, const SdoResponse& response) {
  if (response.address != request.address) return Error::kUnexpected;
  if (response.kind == SdoResponse::Kind::kAbort) return Error::kAborted;
  const bool ok = (request.kind == SdoRequest::Kind::kUpload &&
                   response.kind == SdoResponse::Kind::kUploadData) ||
                  (request.kind == SdoRequest::Kind::kDownload &&
                   response.kind == SdoResponse::Kind::kDownloadAck);
  return ok ? Status(Ok{}) : Status(Error::kUnexpected);
}

Result<SdoRequest> parse_sdo_request(int node, const CanFrame& f) {
  if (auto s = check_id(kSdoRxBase, node, f); !s) return s.error();
  const std::uint8_t cs = f.data[0];
  const SdoAddress a = sdo_address_of(f);
  if (cs == kSdoUploadRequest) return SdoRequest{SdoRequest::Kind::kUpload, a, 0, 0};
  if (cs == kSdoAbort) return SdoRequest{SdoRequest::Kind::kAbort, a, data_of(f), 4};
  if ((cs & 0xF2) == 0x22) {  // ccs 1, reserved bit 4 clear, expedited
    if (cs & 0x01) {
      const auto size = static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03));
      return SdoRequest{SdoRequest::Kind::kDownload, a, mask(data_of(f), size), size};
    }
    if (cs != kSdoDownloadUnsized) return Error::kInvalidCommand;
    return SdoRequest{SdoRequest::Kind::kDownload, a, data_of(f), 0};
  }
  return Error::kInvalidCommand;  // segmented/block transfers, unknown specifiers
}

CanFrame sdo_upload_response(int node, SdoAddress address, std::uint32_t data, std::uint8_t size) {
  if (size < 1 || size > 4) size = 4;
  return sdo_frame(kSdoTxBase, node, static_cast<std::uint8_t>(0x43 | size_bits(size)), address,
                   mask(data, size));
}

CanFrame sdo_download_response(int node, SdoAddress address) {
  return sdo_frame(kSdoTxBase, node, kSdoDownloadResponse, address, 0);
}

CanFrame sdo_server_abort(int node, SdoAddress address, std::uint32_t code) {
  return sdo_frame(kSdoTxBase, node, kSdoAbort, address, code);
}

CanFrame sdo_abort_for(int node, const CanFrame& request_frame, Error error) {
  std::uint32_t code = sdo_abort_code(error);
  if (code == 0) code = 0x08000000;
  return sdo_server_abort(node, sdo_address_of(request_frame), code);
}

Result<SdoClientFrame> parse_sdo_client_frame(int node, const CanFrame& f) {
  if (auto s = check_id(kSdoRxBase, node, f); !s) return s.error();
  using Kind = SdoClientFrame::Kind;
  const std::uint8_t cs = f.data[0];
  SdoClientFrame r;
  switch (cs >> 5) {
    case 0:  // download segment 000t nnnc
      r.kind = Kind::kDownloadSegment;
      r.toggle = (cs & 0x10) != 0;
      r.last = (cs & 0x01) != 0;
      get_segment(f, r);
      return r;
    case 1: {  // initiate download 001x nnes
      if (cs & 0x10) return Error::kInvalidCommand;
      const bool expedited = (cs & 0x02) != 0;
      const auto n = static_cast<std::uint8_t>((cs >> 2) & 0x03);
      r.address = sdo_address_of(f);
      r.size_indicated = (cs & 0x01) != 0;
      if (!r.size_indicated && n != 0) return Error::kInvalidCommand;  // n only valid with s
      if (expedited) {
        r.kind = Kind::kDownloadExpedited;
        r.size = r.size_indicated ? 4u - n : 0u;
        r.data =
            r.size_indicated ? mask(data_of(f), static_cast<std::uint8_t>(r.size)) : data_of(f);
      } else {
        if (n != 0) return Error::kInvalidCommand;  // n only valid for expedited
        r.kind = Kind::kDownloadInitiate;
        r.size = r.size_indicated ? data_of(f) : 0;
      }
      return r;
    }
    case 2:  // initiate upload 0100 0000
      if (cs != kSdoUploadRequest) return Error::kInvalidCommand;
      r.kind = Kind::kUploadInitiate;
      r.address = sdo_address_of(f);
      return r;
    case 3:  // upload segment 011t 0000
      if (cs & 0x0F) return Error::kInvalidCommand;
      r.kind = Kind::kUploadSegment;
      r.toggle = (cs & 0x10) != 0;
      return r;
    case 4:  // abort 1000 0000
      if (cs != kSdoAbort) return Error::kInvalidCommand;
      r.kind = Kind::kAbort;
      r.address = sdo_address_of(f);
      r.data = data_of(f);
      return r;
    case 5:
      r.kind = Kind::kBlockUpload;
      r.address = sdo_address_of(f);
      return r;
    case 6:
      r.kind = Kind::kBlockDownload;
      r.address = sdo_address_of(f);
      return r;
    default:
      return Error::kInvalidCommand;
  }
}

Result<SdoServerFrame> parse_sdo_server_frame(int node, const CanFrame& f) {
  if (auto s = check_id(kSdoTxBase, node, f); !s) return s.error();
  using Kind = SdoServerFrame::Kind;
  const std::uint8_t cs = f.data[0];
  SdoServerFrame r;
  switch (cs >> 5) {
    case 0:  // upload segment 000t nnnc
      r.kind = Kind::kUploadSegment;
      r.toggle = (cs & 0x10) != 0;
      r.last = (cs & 0x01) != 0;
      get_segment(f, r);
      return r;
    case 1:  // download segment response 001t 0000
      if (cs & 0x0F) return Error::kMalformed;
      r.kind = Kind::kDownloadSegmentAck;
      r.toggle = (cs & 0x10) != 0;
      return r;
    case 2: {  // initiate upload response 010x nnes
      if (cs & 0x10) return Error::kMalformed;
      const auto n = static_cast<std::uint8_t>((cs >> 2) & 0x03);
      r.address = sdo_address_of(f);
      r.size_indicated = (cs & 0x01) != 0;
      if (cs & 0x02) {  // expedited; without s the client takes all 4 bytes
        r.kind = Kind::kUploadExpedited;
        r.size = r.size_indicated ? 4u - n : 4u;
        r.data = mask(data_of(f), static_cast<std::uint8_t>(r.size));
      } else {
        if (n != 0) return Error::kMalformed;
        r.kind = Kind::kUploadInitiate;
        r.size = r.size_indicated ? data_of(f) : 0;
      }
      return r;
    }
    case 3:  // initiate download response 0110 0000
      if (cs & 0x1F) return Error::kMalformed;
      r.kind = Kind::kDownloadInitiateAck;
      r.address = sdo_address_of(f);
      return r;
    case 4:  // abort 1000 0000
      if (cs != kSdoAbort) return Error::kMalformed;
      r.kind = Kind::kAbort;
      r.address = sdo_address_of(f);
      r.data = data_of(f);
      return r;
    default:  // block responses (scs 5, 6), scs 7
      return Error::kInvalidCommand;
  }
}

CanFrame sdo_download_initiate_request(int node, SdoAddress address, std::uint32_t size,
                                       bool size_indicated) {
  return sdo_frame(kSdoRxBase, node,
                   size_indicated ? kSdoDownloadSegmented : kSdoDownloadSegmentedUnsized, address,
                   size_indicated ? size : 0);
}

CanFrame sdo_download_segment_request(int node, bool toggle, std::span<const std::uint8_t> data,
                                      bool last) {
  CanFrame f = segment_frame(kSdoRxBase, node, 0);
  f.data[0] = static_cast<std::uint8_t>(toggle_bit(toggle) | put_segment(f, data, last));
  return f;
}

CanFrame sdo_upload_segment_request(int node, bool toggle) {
  return segment_frame(kSdoRxBase, node,
                       static_cast<std::uint8_t>(kSdoUploadSegmentRequest | toggle_bit(toggle)));
}

CanFrame sdo_upload_initiate_response(int node, SdoAddress address, std::uint32_t size) {
  return sdo_frame(kSdoTxBase, node, kSdoUploadSegmented, address, size);
}

CanFrame sdo_upload_segment_response(int node, bool toggle, std::span<const std::uint8_t> data,
                                     bool last) {
  CanFrame f = segment_frame(kSdoTxBase, node, 0);
  f.data[0] = static_cast<std::uint8_t>(toggle_bit(toggle) | put_segment(f, data, last));
  return f;
}

CanFrame sdo_download_segment_response(int node, bool toggle) {
  return segment_frame(kSdoTxBase, node,
                       static_cast<std::uint8_t>(kSdoDownloadSegmentResponse | toggle_bit(toggle)));
}

SdoAddress sdo_address_of(const CanFrame& f) {
  return SdoAddress{static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8)), f.data[3]};
}

std::span<const AbortCodeInfo> sdo_abort_codes() {
  return kAbortCodes;
}

const char* sdo_abort_meaning(std::uint32_t code) {
  for (const auto& a : kAbortCodes)
    if (a.code == code) return a.meaning;
  return "unknown abort code";
}

}  // namespace inclino::protocol
