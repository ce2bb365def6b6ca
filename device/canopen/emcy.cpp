#include "device/canopen/emcy.hpp"

#include <algorithm>

#include "protocol/nmt.hpp"

namespace inclino::device {

namespace P = protocol;

namespace {

constexpr std::uint32_t kCanIdMask = 0x7FF;
constexpr std::uint32_t kReservedMask = 0x7FFFF800;  // bits 11..30

std::uint32_t default_cob_id(int node) {
  return P::kEmcyBase + static_cast<std::uint32_t>(node & 0x7F);
}

}  // namespace

Emcy::Emcy(int node) : node_(node), cob_id_(default_cob_id(node)) {}

void Emcy::set_node(int node) {
  if ((cob_id_ & kCanIdMask) == default_cob_id(node_))
    cob_id_ = (cob_id_ & ~kCanIdMask) | default_cob_id(node);
  node_ = node;
}

bool Emcy::raise(std::uint16_t code, std::uint8_t register_bits, const Manufacturer& manufacturer) {
  if (active(code)) return false;
  active_.push_back({code, register_bits});
  history_.push_front(static_cast<std::uint32_t>(code) |
                      static_cast<std::uint32_t>(manufacturer[0]) << 16 |
                      static_cast<std::uint32_t>(manufacturer[1]) << 24);
  if (history_.size() > kHistoryDepth) history_.pop_back();
  queue(code, manufacturer);
  return true;
}

bool Emcy::clear(std::uint16_t code, const Manufacturer& manufacturer) {
  const auto it = std::find_if(active_.begin(), active_.end(),
                               [&](const Condition& c) { return c.code == code; });
  if (it == active_.end()) return false;
  active_.erase(it);
  queue(emcy_code::kErrorReset, manufacturer);
  return true;
}

bool Emcy::active(std::uint16_t code) const {
  return std::any_of(active_.begin(), active_.end(),
                     [&](const Condition& c) { return c.code == code; });
}

std::uint8_t Emcy::error_register() const {
  if (active_.empty()) return 0;
  std::uint8_t reg = kErrRegGeneric;
  for (const Condition& c : active_) reg |= c.register_bits;
  return static_cast<std::uint8_t>(reg & ~0x40u);  // bit 6 reserved
}

void Emcy::queue(std::uint16_t code, const Manufacturer& manufacturer) {
  if (!valid()) return;
  if (queue_.size() >= kQueueDepth) {
    ++dropped_;
    return;
  }
  queue_.push_back(P::Emcy{code, error_register(), manufacturer});
}

std::optional<P::CanFrame> Emcy::poll(std::int64_t now_us) {
  if (queue_.empty()) return std::nullopt;
  if (!valid()) {
    queue_.clear();
    return std::nullopt;
  }
  const std::int64_t inhibit_us = static_cast<std::int64_t>(inhibit_100us_) * 100;
  if (last_sent_us_ && now_us - *last_sent_us_ < inhibit_us) return std::nullopt;
  P::CanFrame frame = P::encode_emcy(node_, queue_.front());
  frame.id = cob_id_ & kCanIdMask;
  queue_.pop_front();
  last_sent_us_ = now_us;
  return frame;
}

P::Result<std::uint32_t> Emcy::read_history(std::uint8_t sub) const {
  if (sub == 0) return static_cast<std::uint32_t>(history_.size());
  if (sub > history_.size()) return P::Error::kNoSubindex;
  return history_[sub - 1];
}

P::Status Emcy::write_history(std::uint8_t sub, std::uint32_t value) {
  if (sub > kHistoryDepth) return P::Error::kNoSubindex;
  if (sub != 0) return P::Error::kReadOnly;
  if (value != 0) return P::Error::kOutOfRange;
  history_.clear();
  return P::Ok{};
}

P::Status Emcy::check_cob_id(std::uint32_t value) {
  if (value & kReservedMask) return P::Error::kOutOfRange;
  if ((value & kCobIdInvalid) == 0 && P::restricted_can_id(value & kCanIdMask))
    return P::Error::kOutOfRange;
  return P::Ok{};
}

P::Status Emcy::set_cob_id(std::uint32_t value) {
  if (auto s = check_cob_id(value); !s) return s;
  const bool new_valid = (value & kCobIdInvalid) == 0;
  if (valid() && new_valid && (value & kCanIdMask) != (cob_id_ & kCanIdMask))
    return P::Error::kDeviceState;
  cob_id_ = value;
  if (!new_valid) queue_.clear();
  return P::Ok{};
}

}  // namespace inclino::device
