// The SDO server state machine; the transition table is at the top of device/canopen/sdo_server.hpp.
#include "device/canopen/sdo_server.hpp"

#include <algorithm>
#include <array>

namespace inclino::device {

namespace P = protocol;
using Kind = P::SdoClientFrame::Kind;

SdoServer::SdoServer(int node, std::int64_t timeout_us) : node_(node), timeout_us_(timeout_us) {}

void SdoServer::set_node(int node) {
  node_ = node;
  reset();
}

void SdoServer::reset() {
  state_ = State::kIdle;
  toggle_ = false;
  size_indicated_ = false;
  size_ = 0;
  offset_ = 0;
  buffer_.clear();
}

SdoServerResult SdoServer::reply(const P::CanFrame& frame) const {
  SdoServerResult r;
  r.reply = frame;
  return r;
}

SdoServerResult SdoServer::abort(P::SdoAddress address, std::uint32_t code) {
  reset();
  SdoServerResult r;
  r.reply = P::sdo_server_abort(node_, address, code);
  r.aborted = true;
  return r;
}

SdoServerResult SdoServer::abort(P::SdoAddress address, P::Error error) {
  const std::uint32_t code = P::sdo_abort_code(error);
  return abort(address, code != 0 ? code : 0x08000000u);
}

SdoServerResult SdoServer::on_request(const P::CanFrame& frame, SdoTarget& target,
                                      std::int64_t now_us) {
  const auto parsed = P::parse_sdo_client_frame(node_, frame);
  if (!parsed) {
    if (parsed.error() != P::Error::kInvalidCommand) {
      SdoServerResult r;
      r.malformed = true;
      return r;
    }
    // Unknown specifier: ends a transfer in progress (its multiplexer), else the frame's.
    return abort(busy() ? address_ : P::sdo_address_of(frame), P::Error::kInvalidCommand);
  }
  const P::SdoClientFrame& request = *parsed;
  if (request.kind == Kind::kAbort) {  // the client gave up: nothing to answer
    reset();
    return {};
  }
  if (state_ == State::kUploading && request.kind == Kind::kUploadSegment)
    return upload_segment(request, now_us);
  if (state_ == State::kDownloading && request.kind == Kind::kDownloadSegment)
    return download_segment(request, target, now_us);
  if (busy()) return abort(address_, P::Error::kInvalidCommand);  // a new initiate, a wrong segment
  return idle_request(request, target, now_us);
}

SdoServerResult SdoServer::idle_request(const P::SdoClientFrame& request, SdoTarget& target,
                                        std::int64_t now_us) {
  switch (request.kind) {
    case Kind::kUploadInitiate: {
      auto value = target.sdo_read(request.address, now_us);
      if (!value) return abort(request.address, value.error());
      const std::vector<std::uint8_t>& bytes = *value;
      if (!bytes.empty() && bytes.size() <= 4) {
        std::uint32_t data = 0;
        for (std::size_t i = 0; i < bytes.size(); ++i)
          data |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
        return reply(P::sdo_upload_response(node_, request.address, data,
                                            static_cast<std::uint8_t>(bytes.size())));
      }
      reset();
      state_ = State::kUploading;
      address_ = request.address;
      buffer_ = bytes;  // the snapshot every segment is cut from
      last_us_ = now_us;
      return reply(P::sdo_upload_initiate_response(node_, request.address,
                                                   static_cast<std::uint32_t>(buffer_.size())));
    }
    case Kind::kDownloadExpedited: {
      std::array<std::uint8_t, 4> bytes{};
      for (std::size_t i = 0; i < bytes.size(); ++i)
        bytes[i] = static_cast<std::uint8_t>(request.data >> (8 * i));
      const std::size_t count = request.size_indicated ? request.size : 4;
      const auto status =
          target.sdo_write(request.address, std::span<const std::uint8_t>(bytes.data(), count),
                           request.size_indicated, now_us);
      if (!status) return abort(request.address, status.error());
      return reply(P::sdo_download_response(node_, request.address));
    }
    case Kind::kDownloadInitiate:
      if (request.size_indicated && request.size > kMaxDownloadBytes)
        return abort(request.address, P::Error::kOutOfMemory);
      reset();
      state_ = State::kDownloading;
      address_ = request.address;
      size_indicated_ = request.size_indicated;
      size_ = request.size;
      last_us_ = now_us;
      return reply(P::sdo_download_response(node_, request.address));
    case Kind::kUploadSegment:
    case Kind::kDownloadSegment:  // no transfer in progress: no multiplexer to name
      return abort(P::SdoAddress{}, P::Error::kInvalidCommand);
    case Kind::kBlockUpload:
    case Kind::kBlockDownload:
    case Kind::kAbort:
      break;
  }
  return abort(request.address, P::Error::kInvalidCommand);  // block transfer: not supported
}

SdoServerResult SdoServer::upload_segment(const P::SdoClientFrame& request, std::int64_t now_us) {
  if (request.toggle != toggle_) return abort(address_, P::Error::kToggleBit);
  const std::size_t count = std::min(P::kSdoSegmentBytes, buffer_.size() - offset_);
  const bool last = offset_ + count == buffer_.size();
  const auto frame = P::sdo_upload_segment_response(
      node_, toggle_, std::span<const std::uint8_t>(buffer_.data() + offset_, count), last);
  if (last) {
    reset();
  } else {
    offset_ += count;
    toggle_ = !toggle_;
    last_us_ = now_us;
  }
  return reply(frame);
}

SdoServerResult SdoServer::download_segment(const P::SdoClientFrame& request, SdoTarget& target,
                                            std::int64_t now_us) {
  if (request.toggle != toggle_) return abort(address_, P::Error::kToggleBit);
  const auto data = request.segment_data();
  const std::size_t total = buffer_.size() + data.size();
  if (size_indicated_ && total > size_) return abort(address_, P::Error::kLengthMismatch);
  if (total > kMaxDownloadBytes) return abort(address_, P::Error::kOutOfMemory);
  buffer_.insert(buffer_.end(), data.begin(), data.end());
  const auto frame = P::sdo_download_segment_response(node_, toggle_);
  if (!request.last) {
    toggle_ = !toggle_;
    last_us_ = now_us;
    return reply(frame);
  }
  if (size_indicated_ && buffer_.size() != size_) return abort(address_, P::Error::kLengthMismatch);
  const auto status = target.sdo_write(address_, buffer_, true, now_us);
  if (!status) return abort(address_, status.error());
  reset();
  return reply(frame);
}

SdoServerResult SdoServer::poll(std::int64_t now_us) {
  if (!busy() || now_us - last_us_ <= timeout_us_) return {};
  return abort(address_, P::Error::kTimeout);
}

}  // namespace inclino::device
