#include "protocol/frames.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "protocol/e2e.hpp"
#include "protocol/scaling.hpp"

namespace inclino::protocol {
namespace {

std::int16_t i16(const CanFrame& f, int at) {
  return static_cast<std::int16_t>(f.data[at] | (f.data[at + 1] << 8));
}

TEST(ProtoScaling, RoundsHalfAwayFromZero) {
  EXPECT_EQ(angle_to_centideg(0.005), 1);
  EXPECT_EQ(angle_to_centideg(-0.005), -1);
  EXPECT_EQ(angle_to_centideg(0.00499), 0);
  EXPECT_EQ(angle_to_centideg(-0.00499), 0);
  EXPECT_EQ(angle_to_centideg(0.015), 2);
  EXPECT_EQ(angle_to_centideg(-0.015), -2);
  EXPECT_EQ(angle_to_centideg(-12.345), -angle_to_centideg(12.345));  // symmetric
  EXPECT_EQ(g_to_decimg(0.00005), 1);
  EXPECT_EQ(g_to_decimg(-0.00005), -1);
  EXPECT_EQ(celsius_to_centi(-0.005), -1);
}

TEST(ProtoScaling, Saturates) {
  EXPECT_EQ(angle_to_centideg(180.004), 18000);
  EXPECT_EQ(angle_to_centideg(1e9), 18000);
  EXPECT_EQ(angle_to_centideg(-1e9), -18000);
  EXPECT_EQ(angle_to_centideg(std::numeric_limits<double>::infinity()), 18000);
  EXPECT_EQ(angle_to_centideg(std::numeric_limits<double>::quiet_NaN()), 0);
  EXPECT_EQ(g_to_decimg(4.0), 32767);
  EXPECT_EQ(g_to_decimg(-4.0), -32767);
  EXPECT_EQ(celsius_to_centi(1000), 32767);
  EXPECT_EQ(celsius_to_centi(-1000), -32767);
}

TEST(ProtoTilt, RoundTripsEveryPitchAndRoll) {
  for (int raw = -18000; raw <= 18000; ++raw) {
    const Tilt in{raw * 0.01, -raw * 0.01, static_cast<std::uint8_t>(raw & 0x7F),
                  static_cast<std::uint8_t>((raw + 18000) % 15)};
    const CanFrame f = encode_tilt(7, in);
    ASSERT_EQ(i16(f, 0), raw);
    ASSERT_EQ(i16(f, 2), -raw);
    auto out = decode_tilt(7, f);
    ASSERT_TRUE(out.ok()) << raw;
    ASSERT_EQ(angle_to_centideg(out->pitch_deg), raw);
    ASSERT_EQ(angle_to_centideg(out->roll_deg), -raw);
    ASSERT_EQ(out->status, in.status);
    ASSERT_EQ(out->counter, in.counter);
  }
}

TEST(ProtoTilt, LayoutAndWorkedExample) {
  // docs/protocol.md: node 1, pitch 12.34, roll -5.67, status 0x01, counter 3.
  const CanFrame f = encode_tilt(1, {12.34, -5.67, 0x01, 3});
  EXPECT_EQ(f.id, 0x181u);
  EXPECT_EQ(f.dlc, 8);
  const std::array<std::uint8_t, 8> expected{0xD2, 0x04, 0xC9, 0xFD, 0x01, 0x03, 0x00, 0x00};
  for (int i = 0; i < 7; ++i) EXPECT_EQ(f.data[i], expected[i]) << i;
  EXPECT_EQ(f.data[7], crc8_sae_j1850(std::array<std::uint8_t, 9>{0x81, 0x01, 0xD2, 0x04, 0xC9,
                                                                  0xFD, 0x01, 0x03, 0x00}));
  EXPECT_EQ(f.data[7], 0xB4);  // computed independently (Python) for the doc
}

TEST(ProtoTilt, EncoderClampsCounterAndKeepsEveryStatusBit) {
  // Bit 7 (older store generation in use) is a status bit: all eight pass.
  const CanFrame f = encode_tilt(1, {0, 0, 0xFF, 17});
  EXPECT_EQ(f.data[4], 0xFF);
  EXPECT_EQ(f.data[5], 2);
  EXPECT_TRUE(decode_tilt(1, f).ok());
  const CanFrame sat = encode_tilt(1, {400, -400, 0, 0});
  EXPECT_EQ(i16(sat, 0), 18000);
  EXPECT_EQ(i16(sat, 2), -18000);
}

// Re-protects a modified frame so that only the intended fault remains.
CanFrame reprotect(CanFrame f) {
  f.data[7] = e2e_crc(f.id, std::span<const std::uint8_t, 7>(f.data.data(), 7));
  return f;
}

TEST(ProtoTilt, DecoderRefusesBadFrames) {
  const CanFrame good = encode_tilt(1, {1, 2, 0, 0});
  EXPECT_EQ(decode_tilt(2, good).error(), Error::kWrongId);
  EXPECT_EQ(decode_tilt(0, good).error(), Error::kWrongId);
  CanFrame f = good;
  f.dlc = 7;
  EXPECT_EQ(decode_tilt(1, f).error(), Error::kWrongDlc);
  f = good;
  f.extended = true;
  EXPECT_EQ(decode_tilt(1, f).error(), Error::kWrongId);
  f = good;
  f.rtr = true;
  EXPECT_EQ(decode_tilt(1, f).error(), Error::kWrongId);
  for (int byte = 0; byte < 8; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      f = good;
      f.data[byte] ^= static_cast<std::uint8_t>(1 << bit);
      EXPECT_FALSE(decode_tilt(1, f).ok()) << byte << ":" << bit;  // every single-bit error
    }
  }
  f = good;
  f.data[0] ^= 1;
  EXPECT_EQ(decode_tilt(1, f).error(), Error::kCrcMismatch);
  f = good;
  f.data[5] = 15;
  EXPECT_EQ(decode_tilt(1, reprotect(f)).error(), Error::kOutOfRange);
  f = good;
  f.data[5] = 0x10;
  EXPECT_EQ(decode_tilt(1, reprotect(f)).error(), Error::kOutOfRange);
  f = good;
  f.data[6] = 1;
  EXPECT_EQ(decode_tilt(1, reprotect(f)).error(), Error::kMalformed);
  f = good;
  f.data[4] = 0x80;  // bit 7: older store generation in use, a valid status
  ASSERT_TRUE(decode_tilt(1, reprotect(f)).ok());
  EXPECT_EQ(decode_tilt(1, reprotect(f))->status, 0x80);
  f = good;
  f.data[0] = 0x51;  // 18001
  f.data[1] = 0x46;
  EXPECT_EQ(decode_tilt(1, reprotect(f)).error(), Error::kOutOfRange);
}

TEST(ProtoAlarm, RoundTripAndLayout) {
  for (int raw = -18000; raw <= 18000; raw += 7) {
    const Alarm in{static_cast<std::uint8_t>(raw & 3), raw * 0.01, -raw * 0.01,
                   static_cast<std::uint8_t>((raw + 18000) % 15)};
    const CanFrame f = encode_alarm(127, in);
    ASSERT_EQ(f.id, 0x4FFu);
    auto out = decode_alarm(127, f);
    ASSERT_TRUE(out.ok());
    ASSERT_EQ(angle_to_centideg(out->pitch_deg), raw);
    ASSERT_EQ(angle_to_centideg(out->roll_deg), -raw);
    ASSERT_EQ(out->bits, in.bits);
    ASSERT_EQ(out->counter, in.counter);
  }
  const CanFrame f = encode_alarm(1, {kAlarmPitch, 15.0, -1.0, 4});
  EXPECT_EQ(i16(f, 0), 1500);
  EXPECT_EQ(i16(f, 2), -100);
  EXPECT_EQ(f.data[4], 0x01);
  EXPECT_EQ(f.data[5], 4);
  EXPECT_EQ(f.data[6], 0);
  CanFrame bad = f;
  bad.data[4] = 0x04;
  EXPECT_EQ(decode_alarm(1, reprotect(bad)).error(), Error::kMalformed);
  bad = f;
  bad.data[7] ^= 0xFF;
  EXPECT_EQ(decode_alarm(1, bad).error(), Error::kCrcMismatch);
  EXPECT_EQ(decode_alarm(1, encode_tilt(1, {})).error(), Error::kWrongId);
}

TEST(ProtoAccel, RoundTripsEveryValue) {
  for (int raw = -32767; raw <= 32767; ++raw) {
    const Accel in{raw * 0.0001, -raw * 0.0001, raw * 0.0001, raw * 0.01};
    auto out = decode_accel(3, encode_accel(3, in));
    ASSERT_TRUE(out.ok());
    ASSERT_EQ(g_to_decimg(out->ax_g), raw);
    ASSERT_EQ(g_to_decimg(out->ay_g), -raw);
    ASSERT_EQ(g_to_decimg(out->az_g), raw);
    ASSERT_TRUE(out->temperature_c.has_value());
    ASSERT_EQ(celsius_to_centi(*out->temperature_c), raw);
  }
  CanFrame f = encode_accel(3, {});
  f.data[4] = 0x00;
  f.data[5] = 0x80;  // -32768 is never sent as an acceleration
  EXPECT_EQ(decode_accel(3, f).error(), Error::kOutOfRange);
  // No temperature: bytes 6-7 are 0x8000 (00 80 little-endian), decoded as not available.
  f = encode_accel(3, {0, 0, 0, std::nullopt});
  EXPECT_EQ(f.data[6], 0x00);
  EXPECT_EQ(f.data[7], 0x80);
  ASSERT_TRUE(decode_accel(3, f).ok());
  EXPECT_FALSE(decode_accel(3, f)->temperature_c.has_value());
  // A temperature below the scale saturates at -327.67 (raw -32767), never reads as missing.
  EXPECT_EQ(i16(encode_accel(3, {0, 0, 0, -400.0}), 6), -32767);
  f = encode_accel(3, {1.0, 0, 0, 25.0});
  EXPECT_EQ(i16(f, 0), 10000);
  EXPECT_EQ(i16(f, 6), 2500);
  f.dlc = 6;
  EXPECT_EQ(decode_accel(3, f).error(), Error::kWrongDlc);
}

TEST(ProtoRaw, RoundTripsEveryValue) {
  for (int v = -32768; v <= 32767; ++v) {
    const Raw in{static_cast<std::int16_t>(v), static_cast<std::int16_t>(-1 - v),
                 static_cast<std::int16_t>(v / 3), static_cast<std::uint8_t>(v & 0xFF)};
    auto out = decode_raw(9, encode_raw(9, in));
    ASSERT_TRUE(out.ok());
    ASSERT_EQ(*out, in);
  }
  EXPECT_EQ(decode_raw(9, encode_raw(8, {})).error(), Error::kWrongId);
}

// The expected bytes were computed with a bit-by-bit CRC-8 written in Python from the
// CRC-8/SAE-J1850 parameters (poly 0x1D, init 0xFF, xorout 0xFF, no reflection; its check value
// 0x4B on "123456789" verified first) over the CAN ID low byte, high byte and bytes 0..6.
TEST(ProtoRaw, LayoutAndCrcBytes) {
  struct Case {
    int node;
    Raw raw;
    std::array<std::uint8_t, 8> bytes;
  };
  const Case cases[] = {
      {9, {1000, -2, 16384, 0x2A}, {0xE8, 0x03, 0xFE, 0xFF, 0x00, 0x40, 0x2A, 0x93}},
      {1, {0, 0, 0, 0}, {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08}},
      {127, {-32768, 32767, -1, 255}, {0x00, 0x80, 0xFF, 0x7F, 0xFF, 0xFF, 0xFF, 0x49}},
  };
  for (const auto& c : cases) {
    const CanFrame f = encode_raw(c.node, c.raw);
    EXPECT_EQ(f.id, 0x380u + static_cast<std::uint32_t>(c.node));
    EXPECT_EQ(f.dlc, 8);
    EXPECT_EQ(f.data, c.bytes) << "node " << c.node;
    CanFrame wire;
    wire.id = 0x380u + static_cast<std::uint32_t>(c.node);
    wire.dlc = 8;
    wire.data = c.bytes;
    const auto out = decode_raw(c.node, wire);
    ASSERT_TRUE(out.ok());
    EXPECT_EQ(*out, c.raw);
  }
}

TEST(ProtoRaw, CorruptionIsACrcMismatch) {
  const CanFrame good = encode_raw(9, {1000, -2, 16384, 0x2A});
  for (int byte = 0; byte < 8; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      CanFrame f = good;
      f.data[byte] ^= static_cast<std::uint8_t>(1u << bit);
      EXPECT_EQ(decode_raw(9, f).error(), Error::kCrcMismatch) << byte << ":" << bit;
    }
  }
  // The CRC covers the ID: node 10's frame bytes under node 9's ID are refused.
  CanFrame moved = encode_raw(10, {1000, -2, 16384, 0x2A});
  moved.id = 0x389;
  EXPECT_EQ(decode_raw(9, moved).error(), Error::kCrcMismatch);
}

TEST(ProtoHeartbeat, States) {
  for (NmtState s :
       {NmtState::kBootUp, NmtState::kStopped, NmtState::kOperational, NmtState::kPreOperational}) {
    const CanFrame f = encode_heartbeat(5, s);
    EXPECT_EQ(f.id, 0x705u);
    EXPECT_EQ(f.dlc, 1);
    EXPECT_EQ(*decode_heartbeat(5, f), s);
  }
  CanFrame f = encode_heartbeat(5, NmtState::kOperational);
  EXPECT_EQ(f.data[0], 0x05);
  f.data[0] = 0x06;
  EXPECT_EQ(decode_heartbeat(5, f).error(), Error::kOutOfRange);
  f.dlc = 2;
  EXPECT_EQ(decode_heartbeat(5, f).error(), Error::kWrongDlc);
}

TEST(ProtoEmcy, RoundTripAndLayout) {
  const Emcy in{kEmcyDataSet, 0x81, {1, 2, 3, 4, 5}};
  const CanFrame f = encode_emcy(1, in);
  EXPECT_EQ(f.id, 0x081u);
  EXPECT_EQ(f.data[0], 0x00);
  EXPECT_EQ(f.data[1], 0x63);
  EXPECT_EQ(f.data[2], 0x81);
  EXPECT_EQ(f.data[7], 5);
  EXPECT_EQ(*decode_emcy(1, f), in);
  EXPECT_EQ(decode_emcy(2, f).error(), Error::kWrongId);
}

TEST(ProtoNodeOf, FindsTheNode) {
  EXPECT_EQ(node_of(kTiltBase, encode_tilt(42, {})), 42);
  EXPECT_EQ(node_of(kTiltBase, encode_accel(42, {})), 0);
  CanFrame f;
  f.id = 0x180;
  EXPECT_EQ(node_of(kTiltBase, f), 0);
  f.id = 0x200;
  EXPECT_EQ(node_of(kTiltBase, f), 0);
}

TEST(ProtoNodes, ValidRange) {
  EXPECT_FALSE(valid_node(0));
  EXPECT_TRUE(valid_node(1));
  EXPECT_TRUE(valid_node(127));
  EXPECT_FALSE(valid_node(128));
}

}  // namespace
}  // namespace inclino::protocol
