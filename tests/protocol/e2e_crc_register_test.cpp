// e2e_crc_le (the E2E CRC of protocol/e2e.hpp from the 7 data bytes in one register)
// and the Tilt frame built with it, against a bit-serial CRC-8/SAE-J1850 written here from the
// definition (poly x^8 + x^4 + x^3 + x^2 + 1 = 0x1D, init 0xFF, MSB first, no reflection, xorout
// 0xFF) over (id & 0xFF), (id >> 8) & 0xFF and data[0..6] as e2e.hpp defines the E2E CRC.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>
#include <vector>

#include "protocol/e2e.hpp"
#include "protocol/frames.hpp"
#include "protocol/scaling.hpp"
#include "tests/protocol/crc8_reference.hpp"

namespace {

using namespace inclino::protocol;

using inclino::protocol::test::reference_crc8;

std::uint8_t reference_e2e(std::uint32_t id, const std::array<std::uint8_t, 7>& data) {
  std::vector<std::uint8_t> bytes{static_cast<std::uint8_t>(id & 0xFF),
                                  static_cast<std::uint8_t>((id >> 8) & 0xFF)};
  bytes.insert(bytes.end(), data.begin(), data.end());
  return reference_crc8(bytes);
}

std::uint64_t to_le(const std::array<std::uint8_t, 7>& data) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < 7; ++i) v |= static_cast<std::uint64_t>(data[i]) << (8 * i);
  return v;
}

TEST(ProtoCrcRegister, ReferenceGivesTheCheckValue) {
  constexpr std::string_view kCheck = "123456789";
  EXPECT_EQ(reference_crc8({kCheck.begin(), kCheck.end()}), 0x4B);
}

// Every value of every byte (the ID bytes and data 0..6), the others random.
TEST(ProtoCrcRegister, EveryValueInEveryPositionIsTheBitSerialCrc) {
  std::mt19937 rng(256);
  for (int pos = 0; pos < 9; ++pos) {
    for (int v = 0; v < 256; ++v) {
      std::uint32_t id = rng() & 0xFFFF;
      std::array<std::uint8_t, 7> data{};
      for (auto& b : data) b = static_cast<std::uint8_t>(rng());
      if (pos == 0) id = (id & 0xFF00) | static_cast<std::uint32_t>(v);
      if (pos == 1) id = (id & 0x00FF) | static_cast<std::uint32_t>(v) << 8;
      if (pos >= 2) data[static_cast<std::size_t>(pos - 2)] = static_cast<std::uint8_t>(v);
      ASSERT_EQ(e2e_crc_le(id, to_le(data)), reference_e2e(id, data)) << pos << " " << v;
    }
  }
  // A single byte alone (the rest zero), as the table's definition.
  for (int v = 0; v < 256; ++v) {
    std::array<std::uint8_t, 7> data{};
    data[6] = static_cast<std::uint8_t>(v);
    ASSERT_EQ(e2e_crc_le(0, to_le(data)), reference_e2e(0, data)) << v;
  }
}

TEST(ProtoCrcRegister, RandomMessagesAndTheIgnoredTopByte) {
  std::mt19937_64 rng(1714);
  for (int i = 0; i < 100000; ++i) {
    const auto id = static_cast<std::uint32_t>(rng() & 0x7FF);
    std::array<std::uint8_t, 7> data{};
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    const std::uint64_t top = rng() << 56;  // bits 56..63 are not part of the message
    ASSERT_EQ(e2e_crc_le(id, to_le(data) | top), reference_e2e(id, data)) << i;
    ASSERT_EQ(e2e_crc_le(id, to_le(data)), e2e_crc(id, data)) << i;
  }
}

// encode_tilt's bytes against the frame assembled by hand: angle_to_centideg (the division
// rule of protocol/scaling.hpp) little-endian in bytes 0..3, the status, counter % 15, byte 6
// zero, the bit-serial CRC; ID 0x180 + (node & 0x7F), DLC 8.
TEST(ProtoCrcRegister, TiltFrameIsTheFrameAssembledByHand) {
  std::mt19937_64 rng(180);
  std::uniform_real_distribution<double> angle(-200.0, 200.0);
  for (int i = 0; i < 200000; ++i) {
    Tilt t;
    t.pitch_deg = i % 3 == 0 ? std::round(angle(rng) * 200) / 200 : angle(rng);  // boundaries
    t.roll_deg = i % 5 == 0 ? NAN : angle(rng);
    t.status = static_cast<std::uint8_t>(rng());
    t.counter = static_cast<std::uint8_t>(rng());
    const int node = static_cast<int>(rng() % 256);
    const CanFrame f = encode_tilt(node, t);
    const auto pitch = static_cast<std::uint16_t>(angle_to_centideg(t.pitch_deg));
    const auto roll = static_cast<std::uint16_t>(angle_to_centideg(t.roll_deg));
    const std::array<std::uint8_t, 7> data{static_cast<std::uint8_t>(pitch & 0xFF),
                                           static_cast<std::uint8_t>(pitch >> 8),
                                           static_cast<std::uint8_t>(roll & 0xFF),
                                           static_cast<std::uint8_t>(roll >> 8),
                                           t.status,
                                           static_cast<std::uint8_t>(t.counter % 15),
                                           0};
    const std::uint32_t id = 0x180 + static_cast<std::uint32_t>(node & 0x7F);
    ASSERT_EQ(f.id, id) << i;
    ASSERT_EQ(f.dlc, 8) << i;
    ASSERT_FALSE(f.extended || f.rtr) << i;
    for (std::size_t k = 0; k < 7; ++k) ASSERT_EQ(f.data[k], data[k]) << i << " byte " << k;
    ASSERT_EQ(f.data[7], reference_e2e(id, data)) << i;
  }
}

}  // namespace
