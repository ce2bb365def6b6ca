// The table-driven CRC-8/SAE-J1850 of protocol/e2e against a bit-serial reference written here
// from the definition (poly x^8 + x^4 + x^3 + x^2 + 1 = 0x1D, init 0xFF, MSB first, no reflection,
// xorout 0xFF): one message bit at a time into the shift register, not a byte XOR then 8 shifts.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <string_view>
#include <vector>

#include "protocol/e2e.hpp"
#include "tests/protocol/crc8_reference.hpp"

namespace {

using inclino::protocol::test::reference_crc8;

TEST(ProtoCrc8Table, CheckValueOf123456789Is0x4B) {
  constexpr std::string_view kCheck = "123456789";
  const std::vector<std::uint8_t> bytes(kCheck.begin(), kCheck.end());
  EXPECT_EQ(reference_crc8(bytes), 0x4B);  // the reference itself is right
  EXPECT_EQ(inclino::protocol::crc8_sae_j1850(bytes), 0x4B);
}

TEST(ProtoCrc8Table, AgreesWithTheBitSerialReferenceOnRandomInputs) {
  std::mt19937 rng(20261217);
  std::uniform_int_distribution<int> length(0, 64);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 100000; ++i) {
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(length(rng)));
    for (auto& b : bytes) b = static_cast<std::uint8_t>(byte(rng));
    ASSERT_EQ(inclino::protocol::crc8_sae_j1850(bytes), reference_crc8(bytes)) << "input " << i;
  }
}

TEST(ProtoCrc8Table, AgreesOnEverySingleByte) {
  for (int v = 0; v < 256; ++v) {
    const std::vector<std::uint8_t> bytes{static_cast<std::uint8_t>(v)};
    EXPECT_EQ(inclino::protocol::crc8_sae_j1850(bytes), reference_crc8(bytes)) << v;
  }
}

// The E2E CRC: the reference over (id & 0xFF), (id >> 8) & 0xFF, data[0..6].
TEST(ProtoCrc8Table, E2eCrcIsTheReferenceOverIdLowHighAndSevenBytes) {
  std::mt19937 rng(15);
  for (int i = 0; i < 20000; ++i) {
    const std::uint32_t id = rng() & 0x7FF;
    std::array<std::uint8_t, 7> data{};
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    std::vector<std::uint8_t> bytes{static_cast<std::uint8_t>(id & 0xFF),
                                    static_cast<std::uint8_t>(id >> 8)};
    bytes.insert(bytes.end(), data.begin(), data.end());
    ASSERT_EQ(inclino::protocol::e2e_crc(id, data), reference_crc8(bytes)) << id;
  }
}

}  // namespace
