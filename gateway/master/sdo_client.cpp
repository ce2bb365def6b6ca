#include "gateway/master/sdo_client.hpp"

#include "gateway/common.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "crypto/security_key.hpp"
#include "protocol/frames.hpp"

namespace inclino::gateway {

namespace P = protocol;

namespace {

std::int64_t now_ms() {
  return steady_us() / 1000;
}

std::string where(P::SdoAddress a) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%04X:%u", a.index, a.sub);
  return buf;
}

std::string abort_text(P::SdoAddress a, std::uint32_t code) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s: SDO abort 0x%08X (%s)", where(a).c_str(), code,
                P::sdo_abort_meaning(code));
  return buf;
}

std::uint32_t little_endian(const std::vector<std::uint8_t>& bytes) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < bytes.size() && i < 4; ++i)
    v |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
  return v;
}

}  // namespace

SdoClient::SdoClient(bus::CanIface& bus, int node, int timeout_ms)
    : bus_(bus), node_(node), timeout_ms_(timeout_ms) {}

bool SdoClient::transfer(const P::CanFrame& request, const P::SdoRequest& expect,
                         P::SdoResponse& response) {
  if (!send(request, expect.address)) return false;
  const auto deadline = now_ms() + timeout_ms_;
  for (;;) {
    const auto left = deadline - now_ms();
    if (left <= 0) break;
    bus::RxFrame rx;
    const auto s = bus_.receive(rx, static_cast<int>(left));
    if (s == bus::BusStatus::kTimeout) break;
    if (s != bus::BusStatus::kOk) {
      failure_ = {P::Error::kGeneral, 0, where(expect.address) + ": " + bus_.last_error()};
      return false;
    }
    if (rx.frame.id != P::kSdoTxBase + static_cast<std::uint32_t>(node_)) continue;
    const auto parsed = P::parse_sdo_response(node_, rx.frame);
    if (!parsed || parsed->address != expect.address) continue;  // stale: not this request's
    answered_ = expect.address;
    response = *parsed;
    const auto match = P::match_sdo_response(expect, response);
    if (match) return true;
    if (response.kind == P::SdoResponse::Kind::kAbort) {
      failure_ = {P::Error::kAborted, response.data, abort_text(expect.address, response.data)};
    } else {
      failure_ = {match.error(), 0, where(expect.address) + ": unexpected response"};
    }
    return false;
  }
  answered_.reset();
  failure_ = {P::Error::kTimeout, 0,
              where(expect.address) + ": no SDO response from node " + std::to_string(node_) +
                  " within " + std::to_string(timeout_ms_) + " ms"};
  return false;
}

bool SdoClient::drain_channel(P::SdoAddress address) {
  bool second = false;
  bus::RxFrame rx;
  for (;;) {
    const auto s = bus_.receive(rx, 0);
    if (s == bus::BusStatus::kEvent) continue;
    if (s != bus::BusStatus::kOk) break;
    const auto f = P::parse_sdo_server_frame(node_, rx.frame);
    if (!f) continue;
    const bool segment = f->kind == P::SdoServerFrame::Kind::kUploadSegment ||
                         f->kind == P::SdoServerFrame::Kind::kDownloadSegmentAck;
    // Another client's answers (other objects) and late answers are dropped; an answer for the
    // object just answered is a second node's.
    if (!segment && answered_ && f->address == *answered_) {
      second = true;
    } else {
      ++stale_answers_;
    }
  }
  if (!second) return true;
  answered_.reset();
  failure_ = {P::Error::kUnexpected, 0,
              where(address) + ": two nodes answer as node " + std::to_string(node_) +
                  " (a second SDO response to one request; node-IDs must be unique)"};
  return false;
}

bool SdoClient::send(const P::CanFrame& frame, P::SdoAddress address) {
  if (!drain_channel(address)) return false;
  if (pacer_) pacer_();
  if (bus_.send(frame) == bus::BusStatus::kOk) return true;
  failure_ = {P::Error::kGeneral, 0, where(address) + ": send failed: " + bus_.last_error()};
  return false;
}

bool SdoClient::await(P::SdoAddress address, bool segments, P::SdoServerFrame& frame) {
  using Kind = P::SdoServerFrame::Kind;
  const auto deadline = now_ms() + timeout_ms_;
  for (;;) {
    const auto left = deadline - now_ms();
    if (left <= 0) break;
    bus::RxFrame rx;
    const auto s = bus_.receive(rx, static_cast<int>(left));
    if (s == bus::BusStatus::kTimeout) break;
    if (s != bus::BusStatus::kOk) {
      failure_ = {P::Error::kGeneral, 0, where(address) + ": " + bus_.last_error()};
      return false;
    }
    const auto parsed = P::parse_sdo_server_frame(node_, rx.frame);
    if (!parsed) continue;  // not an SDO response from our node
    const bool segment =
        parsed->kind == Kind::kUploadSegment || parsed->kind == Kind::kDownloadSegmentAck;
    const bool ours = parsed->kind == Kind::kAbort
                          ? segments || parsed->address == address
                          : segment == segments && (segment || parsed->address == address);
    if (!ours) continue;  // stale: not this request's
    if (!segment) answered_ = address;
    frame = *parsed;
    return true;
  }
  answered_.reset();
  failure_ = {P::Error::kTimeout, 0,
              where(address) + ": no SDO response from node " + std::to_string(node_) + " within " +
                  std::to_string(timeout_ms_) + " ms"};
  return false;
}

bool SdoClient::server_aborted(P::SdoAddress address, std::uint32_t code) {
  failure_ = {P::Error::kAborted, code, abort_text(address, code)};
  return false;
}

bool SdoClient::client_abort(P::SdoAddress address, P::Error error, const std::string& why) {
  const std::uint32_t code = P::sdo_abort_code(error);
  char buf[48];
  std::snprintf(buf, sizeof buf, " (client abort 0x%08X)", code);
  if (!send(P::sdo_client_abort(node_, address, code), address)) return false;
  failure_ = {error, 0, where(address) + ": " + why + buf};
  return false;
}

bool SdoClient::upload(P::SdoAddress address, std::vector<std::uint8_t>& value,
                       std::size_t max_bytes, P::Error too_long) {
  using Kind = P::SdoServerFrame::Kind;
  if (!send(P::sdo_upload_request(node_, address), address)) return false;
  P::SdoServerFrame r;
  if (!await(address, false, r)) return false;
  if (r.kind == Kind::kAbort) return server_aborted(address, r.data);
  if (r.kind == Kind::kUploadExpedited) {
    value.clear();
    for (std::uint32_t i = 0; i < r.size; ++i)
      value.push_back(static_cast<std::uint8_t>(r.data >> (8 * i)));
    return true;
  }
  if (r.kind != Kind::kUploadInitiate) {
    failure_ = {P::Error::kUnexpected, 0, where(address) + ": unexpected response"};
    return false;
  }
  const bool sized = r.size_indicated;
  const std::uint32_t size = r.size;
  auto too_long_text = [&](std::size_t n) {
    return "value is " + std::to_string(n) + " bytes, more than the " + std::to_string(max_bytes) +
           " this read takes" + (max_bytes == 4 ? " (use read_bytes)" : "");
  };
  if (sized && size > max_bytes) return client_abort(address, too_long, too_long_text(size));
  std::vector<std::uint8_t> bytes;
  bool toggle = false;
  for (;;) {
    if (!exchange_segment(P::sdo_upload_segment_request(node_, toggle), address,
                          Kind::kUploadSegment, toggle, r))
      return false;
    const auto data = r.segment_data();
    bytes.insert(bytes.end(), data.begin(), data.end());
    if (bytes.size() > max_bytes)
      return client_abort(address, too_long, too_long_text(bytes.size()));
    if (sized && (bytes.size() > size || (r.last && bytes.size() != size)))
      return client_abort(address, P::Error::kLengthMismatch,
                          "received " + std::to_string(bytes.size()) +
                              " bytes, the server indicated " + std::to_string(size));
    if (r.last) break;
    toggle = !toggle;
  }
  value = std::move(bytes);
  return true;
}

bool SdoClient::exchange_segment(const P::CanFrame& request, P::SdoAddress address,
                                 P::SdoServerFrame::Kind expected, bool toggle,
                                 P::SdoServerFrame& r) {
  if (!send(request, address)) return false;
  if (!await(address, true, r)) {
    if (failure_.error == P::Error::kTimeout)
      (void)bus_.send(P::sdo_client_abort(node_, address, P::sdo_abort_code(P::Error::kTimeout)));
    return false;
  }
  if (r.kind == P::SdoServerFrame::Kind::kAbort) return server_aborted(address, r.data);
  if (r.kind != expected)
    return client_abort(address, P::Error::kUnexpected, "unexpected response");
  if (r.toggle != toggle)
    return client_abort(address, P::Error::kToggleBit, "toggle bit not alternated");
  return true;
}

bool SdoClient::download_segmented(P::SdoAddress address, std::span<const std::uint8_t> value) {
  using Kind = P::SdoServerFrame::Kind;
  const auto size = static_cast<std::uint32_t>(value.size());
  if (!send(P::sdo_download_initiate_request(node_, address, size), address)) return false;
  P::SdoServerFrame r;
  if (!await(address, false, r)) return false;
  if (r.kind == Kind::kAbort) return server_aborted(address, r.data);
  if (r.kind != Kind::kDownloadInitiateAck)
    return client_abort(address, P::Error::kUnexpected, "unexpected response");
  std::size_t offset = 0;
  bool toggle = false;
  for (;;) {
    const std::size_t count = std::min(P::kSdoSegmentBytes, value.size() - offset);
    const bool last = offset + count == value.size();
    if (!exchange_segment(
            P::sdo_download_segment_request(node_, toggle, value.subspan(offset, count), last),
            address, Kind::kDownloadSegmentAck, toggle, r))
      return false;
    if (last) return true;
    offset += count;
    toggle = !toggle;
  }
}

bool SdoClient::read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
  std::vector<std::uint8_t> bytes;
  if (!upload({index, sub}, bytes, 4, P::Error::kLengthTooHigh)) return false;
  value = little_endian(bytes);
  return true;
}

bool SdoClient::read_bytes(std::uint16_t index, std::uint8_t sub,
                           std::vector<std::uint8_t>& value) {
  return upload({index, sub}, value, kMaxUploadBytes, P::Error::kOutOfMemory);
}

bool SdoClient::write_bytes(std::uint16_t index, std::uint8_t sub,
                            std::span<const std::uint8_t> value) {
  if (value.empty() || value.size() > 4) return download_segmented({index, sub}, value);
  std::uint32_t raw = 0;
  for (std::size_t i = 0; i < value.size(); ++i)
    raw |= static_cast<std::uint32_t>(value[i]) << (8 * i);
  return write(index, sub, raw, static_cast<std::uint8_t>(value.size()));
}

bool SdoClient::write(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                      std::uint8_t size) {
  P::SdoRequest expect;
  expect.kind = P::SdoRequest::Kind::kDownload;
  expect.address = {index, sub};
  expect.data = value;
  expect.size = size;
  P::SdoResponse r;
  return transfer(P::sdo_download_request(node_, expect.address, value, size), expect, r);
}

bool SdoClient::read(const P::OdEntry& entry, double& value) {
  std::uint32_t raw = 0;
  if (!read(entry.index, entry.sub, raw)) return false;
  value = P::decode_value(entry.type, raw);
  return true;
}

bool SdoClient::write(const P::OdEntry& entry, double value) {
  return write(entry.index, entry.sub, P::encode_value(entry.type, value),
               P::type_size(entry.type));
}

bool SdoClient::read_float(std::uint16_t index, std::uint8_t sub, float& value) {
  std::uint32_t raw = 0;
  if (!read(index, sub, raw)) return false;
  std::memcpy(&value, &raw, sizeof value);
  return true;
}

bool SdoClient::write_float(std::uint16_t index, std::uint8_t sub, float value) {
  std::uint32_t raw = 0;
  std::memcpy(&raw, &value, sizeof raw);
  return write(index, sub, raw, 4);
}

bool SdoClient::read(const P::OdEntry& entry, std::uint32_t& raw) {
  return read(entry.index, entry.sub, raw);
}

bool SdoClient::write_raw(const P::OdEntry& entry, std::uint32_t raw) {
  return write(entry.index, entry.sub, raw, P::type_size(entry.type));
}

bool SdoClient::read_bytes(const P::OdEntry& entry, std::vector<std::uint8_t>& value) {
  return read_bytes(entry.index, entry.sub, value);
}

bool SdoClient::write_bytes(const P::OdEntry& entry, std::span<const std::uint8_t> value) {
  return write_bytes(entry.index, entry.sub, value);
}

bool SdoClient::read_float(const P::OdEntry& entry, float& value) {
  return read_float(entry.index, entry.sub, value);
}

bool SdoClient::write_float(const P::OdEntry& entry, float value) {
  return write_float(entry.index, entry.sub, value);
}

bool SdoClient::unlock(std::span<const std::uint8_t> secret) {
  std::uint32_t serial = 0;
  if (!read(P::od::kSerialNumber, serial)) return false;
  std::vector<std::uint8_t> seed;
  // New seeds come at most one a second (0x08000021, docs/security.md): a seed asked for just
  // after another tool's unlock is asked for again once that second is over.
  for (int attempt = 0;; ++attempt) {
    if (read_bytes(P::od::kSecuritySeed, seed)) break;
    if (failure_.abort_code != 0x08000021u || attempt == 2) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // the device's rule, in time
  }
  if (seed.size() != crypto::kSeedBytes) {
    failure_ = {P::Error::kLengthMismatch, 0,
                "0x2300:1: the seed is " + std::to_string(seed.size()) + " bytes, not " +
                    std::to_string(crypto::kSeedBytes) + " (a device older than unlock v2?)"};
    return false;
  }
  const crypto::Key key = crypto::unlock_key(
      secret, serial, std::span<const std::uint8_t, crypto::kSeedBytes>(seed.data(), seed.size()));
  return write_bytes(P::od::kSecurityKey, key);
}

int find_node(bus::CanIface& bus, int node, int timeout_ms) {
  const auto deadline = now_ms() + timeout_ms;
  for (;;) {
    const auto left = deadline - now_ms();
    if (left <= 0) return 0;
    bus::RxFrame rx;
    if (bus.receive(rx, static_cast<int>(left)) != bus::BusStatus::kOk) continue;
    const int from = P::node_of(P::kHeartbeatBase, rx.frame);
    if (from != 0 && (node == 0 || from == node)) return from;
  }
}

}  // namespace inclino::gateway
