// Hexadecimal digits: the value of one character, by a 256-entry table (one look-up, no branch).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace inclino::protocol {

namespace detail {

constexpr std::array<std::int8_t, 256> make_hex_digit_values() {
  std::array<std::int8_t, 256> t{};
  for (auto& v : t) v = -1;
  for (int c = '0'; c <= '9'; ++c)
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - '0');
  for (int c = 'A'; c <= 'F'; ++c)
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - 'A' + 10);
  for (int c = 'a'; c <= 'f'; ++c)
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c - 'a' + 10);
  return t;
}

inline constexpr auto kHexDigitValues = make_hex_digit_values();

}  // namespace detail

// The value 0..15 of the hex digit `c` (0-9, A-F, a-f); -1 for any other character.
constexpr int hex_digit_value(char c) {
  return detail::kHexDigitValues[static_cast<unsigned char>(c)];
}

}  // namespace inclino::protocol
