// The tests' bit-serial CRC-8/SAE-J1850, written from the definition (poly x^8 + x^4 + x^3 +
// x^2 + 1 = 0x1D, init 0xFF, MSB first, no reflection, xorout 0xFF): one message bit at a time
// into the shift register, not a byte XOR then 8 shifts as the code under test does.
#pragma once

#include <cstdint>
#include <vector>

namespace inclino::protocol::test {

inline std::uint8_t reference_crc8(const std::vector<std::uint8_t>& bytes) {
  unsigned reg = 0xFF;
  for (const std::uint8_t byte : bytes) {
    for (int bit = 7; bit >= 0; --bit) {
      const unsigned in = (byte >> bit) & 1u;
      const unsigned top = (reg >> 7) & 1u;
      reg = (reg << 1) & 0xFFu;
      if ((top ^ in) != 0) reg ^= 0x1Du;
    }
  }
  return static_cast<std::uint8_t>(reg ^ 0xFFu);
}

}  // namespace inclino::protocol::test
