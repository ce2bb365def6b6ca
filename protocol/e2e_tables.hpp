// The tables of the CRC-8/SAE-J1850 (poly 0x1D, MSB first) in protocol/e2e, as constants every
// translation unit can inline (the Tilt frame's CRC is built in registers, protocol/frames.cpp):
//   T[v] = v x^8 mod P(x)   (GF(2) polynomials, P = x^8 + x^4 + x^3 + x^2 + 1): crc' = T[crc ^ b]
//   T^k = T applied k times: after the bytes b_0..b_(n-1) from init I,
//   crc_n = T^n[I ^ b_0] ^ T^(n-1)[b_1] ^ ... ^ T^1[b_(n-1)]   (T is linear over GF(2))
// Included by protocol/e2e.hpp; not for direct use.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace inclino::protocol::detail {

using Crc8Table = std::array<std::uint8_t, 256>;

// T: the CRC of each byte value alone with init 0 and no xorout.
constexpr Crc8Table make_crc8_table() {
  Crc8Table table{};
  for (int v = 0; v < 256; ++v) {
    auto crc = static_cast<std::uint8_t>(v);
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80) ? static_cast<std::uint8_t>((crc << 1) ^ 0x1D)
                         : static_cast<std::uint8_t>(crc << 1);
    }
    table[static_cast<std::size_t>(v)] = crc;
  }
  return table;
}

// kCrc8Pow[k - 1] = T^k for k = 1..9: T^(k+1)[v] = T[T^k[v]].
constexpr std::array<Crc8Table, 9> make_crc8_power_tables() {
  std::array<Crc8Table, 9> t{};
  t[0] = make_crc8_table();
  for (std::size_t k = 1; k < t.size(); ++k)
    for (std::size_t v = 0; v < 256; ++v) t[k][v] = t[0][t[k - 1][v]];
  return t;
}

inline constexpr std::array<Crc8Table, 9> kCrc8Pow = make_crc8_power_tables();

}  // namespace inclino::protocol::detail
