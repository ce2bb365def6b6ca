// A classic CAN frame as the codecs see it: identifier, length, up to 8 data bytes.
// Pure data: the bus layer converts it to and from struct can_frame.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <initializer_list>
#include <span>

namespace inclino::protocol {

struct CanFrame {
  std::uint32_t id = 0;      // 11-bit (or 29-bit when extended) identifier, no flag bits
  bool extended = false;     // 29-bit identifier
  bool rtr = false;          // remote transmission request
  std::uint8_t dlc = 0;      // 0..8
  std::array<std::uint8_t, 8> data{};

  // The payload as a span of dlc bytes.
  std::span<const std::uint8_t> payload() const { return {data.data(), dlc}; }
  friend bool operator==(const CanFrame&, const CanFrame&) = default;
};

// A classic data frame with identifier `id` and `bytes` (the first 8) as its payload.
inline CanFrame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(std::min<std::size_t>(bytes.size(), 8));
  std::copy_n(bytes.begin(), f.dlc, f.data.begin());
  return f;
}

}  // namespace inclino::protocol
