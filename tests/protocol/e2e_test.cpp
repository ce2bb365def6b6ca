#include "protocol/e2e.hpp"

#include <gtest/gtest.h>

#include <string_view>
#include <vector>

#include "protocol/frames.hpp"

namespace inclino::protocol {
namespace {

std::uint8_t crc_of(std::vector<std::uint8_t> bytes) {
  return crc8_sae_j1850(bytes);
}

TEST(ProtoCrc8, CheckValue) {
  constexpr std::string_view kCheck = "123456789";
  std::vector<std::uint8_t> bytes(kCheck.begin(), kCheck.end());
  EXPECT_EQ(crc8_sae_j1850(bytes), 0x4B);
}

TEST(ProtoCrc8, AutosarVectors) {
  // The CRC-8/SAE-J1850 test vectors of the AUTOSAR CRC library specification.
  EXPECT_EQ(crc_of({0x00, 0x00, 0x00, 0x00}), 0x59);
  EXPECT_EQ(crc_of({0xF2, 0x01, 0x83}), 0x37);
  EXPECT_EQ(crc_of({0x0F, 0xAA, 0x00, 0x55}), 0x79);
  EXPECT_EQ(crc_of({0x00, 0xFF, 0x55, 0x11}), 0xB8);
  EXPECT_EQ(crc_of({0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}), 0xCB);
  EXPECT_EQ(crc_of({0x92, 0x6B, 0x55}), 0x8C);
  EXPECT_EQ(crc_of({0xFF, 0xFF, 0xFF, 0xFF}), 0x74);
  EXPECT_EQ(crc_of({}), 0x00);
}

TEST(ProtoCrc8, CoversTheIdentifierLowByteFirst) {
  std::array<std::uint8_t, 7> data{1, 2, 3, 4, 5, 6, 0};
  EXPECT_EQ(e2e_crc(0x181, data), crc_of({0x81, 0x01, 1, 2, 3, 4, 5, 6, 0}));
  EXPECT_NE(e2e_crc(0x181, data), e2e_crc(0x182, data));
  EXPECT_NE(e2e_crc(0x181, data), crc_of({0x01, 0x81, 1, 2, 3, 4, 5, 6, 0}));
}

TEST(ProtoCounter, RunsZeroToFourteenAndWraps) {
  std::uint8_t c = 0;
  for (int i = 1; i <= 30; ++i) {
    c = next_counter(c);
    EXPECT_EQ(c, i % 15);
    EXPECT_LT(c, 15);
  }
}

// Every byte, the ones a sender keeps (0..14) and the others: its successor mod 15, counted here
// by subtracting 15 until it is below 15; and four worked out by hand.
TEST(ProtoCounter, NextOfEveryByteIsItsSuccessorModuloFifteen) {
  for (int c = 0; c < 256; ++c) {
    int want = c + 1;
    while (want >= 15) want -= 15;
    EXPECT_EQ(next_counter(static_cast<std::uint8_t>(c)), want) << c;
  }
  EXPECT_EQ(next_counter(13), 14);
  EXPECT_EQ(next_counter(14), 0);
  EXPECT_EQ(next_counter(15), 1);   // 16 = 15 + 1
  EXPECT_EQ(next_counter(255), 1);  // 256 = 17 * 15 + 1
}

CanFrame tilt(int node, std::uint8_t counter, double pitch = 1.0) {
  return encode_tilt(node, {pitch, 2.0, 0, counter});
}

TEST(ProtoChecker, ConsecutiveFramesAreOkAcrossTheWrap) {
  E2eChecker checker(100'000);
  std::uint8_t c = 10;
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(checker.check(tilt(1, c), i * 10'000).status, E2eStatus::kOk) << i;
    c = next_counter(c);
  }
}

TEST(ProtoChecker, ClassifiesRepeatedLostCrcAndMalformed) {
  E2eChecker checker(0);
  EXPECT_EQ(checker.check(tilt(1, 3), 0), (E2eVerdict{E2eStatus::kOk, 0}));
  EXPECT_EQ(checker.check(tilt(1, 3), 1), (E2eVerdict{E2eStatus::kRepeated, 0}));
  EXPECT_EQ(checker.check(tilt(1, 4), 2), (E2eVerdict{E2eStatus::kOk, 0}));
  EXPECT_EQ(checker.check(tilt(1, 7), 3), (E2eVerdict{E2eStatus::kLost, 2}));
  EXPECT_EQ(checker.check(tilt(1, 8), 4).status, E2eStatus::kOk);  // resynced after the jump
  EXPECT_EQ(checker.check(tilt(1, 2), 5), (E2eVerdict{E2eStatus::kLost, 8}));  // 8 -> 2 wraps
  EXPECT_EQ(checker.check(tilt(1, 2), 5).status, E2eStatus::kRepeated);
  EXPECT_EQ(checker.check(tilt(1, 1), 6), (E2eVerdict{E2eStatus::kLost, 13}));  // one behind

  CanFrame bad = tilt(1, 2);
  bad.data[0] ^= 0x01;
  EXPECT_EQ(checker.check(bad, 7).status, E2eStatus::kCrcError);
  EXPECT_EQ(checker.check(tilt(1, 2), 8).status, E2eStatus::kOk);  // the CRC error left no trace

  CanFrame shortf = tilt(1, 3);
  shortf.dlc = 7;
  EXPECT_EQ(checker.check(shortf, 9).status, E2eStatus::kMalformed);
  CanFrame c15 = tilt(1, 3);
  c15.data[5] = 15;
  c15.data[7] = e2e_crc(c15.id, std::span<const std::uint8_t, 7>(c15.data.data(), 7));
  EXPECT_EQ(checker.check(c15, 9).status, E2eStatus::kMalformed);
  EXPECT_TRUE(checker.check(tilt(1, 3), 10).usable());
}

TEST(ProtoChecker, OnlyOkIsUsable) {
  EXPECT_TRUE((E2eVerdict{E2eStatus::kOk, 0}).usable());
  for (E2eStatus s : {E2eStatus::kRepeated, E2eStatus::kLost, E2eStatus::kCrcError,
                      E2eStatus::kMalformed, E2eStatus::kTimedOut})
    EXPECT_FALSE((E2eVerdict{s, 0}).usable()) << to_string(s);
}

TEST(ProtoChecker, TracksNodesAndFramesIndependently) {
  E2eChecker checker(0);
  EXPECT_EQ(checker.check(tilt(1, 0), 0).status, E2eStatus::kOk);
  EXPECT_EQ(checker.check(tilt(2, 9), 0).status, E2eStatus::kOk);
  EXPECT_EQ(checker.check(encode_alarm(1, {1, 10, 0, 5}), 0).status, E2eStatus::kOk);
  EXPECT_EQ(checker.check(tilt(1, 1), 1).status, E2eStatus::kOk);
  EXPECT_EQ(checker.check(tilt(2, 10), 1).status, E2eStatus::kOk);
  EXPECT_EQ(checker.check(encode_alarm(1, {0, 10, 0, 6}), 1).status, E2eStatus::kOk);
}

TEST(ProtoChecker, TimesOutAndResyncs) {
  E2eChecker checker(50'000);
  EXPECT_EQ(checker.check(tilt(1, 0), 1'000'000).status, E2eStatus::kOk);
  EXPECT_FALSE(checker.timed_out(0x181, 1'050'000));
  EXPECT_TRUE(checker.timed_out(0x181, 1'050'001));
  EXPECT_FALSE(checker.timed_out(0x182, 9'000'000));  // never seen: not timed out
  // A repeated frame does not refresh the timeout.
  EXPECT_EQ(checker.check(tilt(1, 0), 1'040'000).status, E2eStatus::kRepeated);
  EXPECT_TRUE(checker.timed_out(0x181, 1'050'001));
  EXPECT_EQ(checker.check(tilt(1, 1), 1'060'000).status, E2eStatus::kTimedOut);
  EXPECT_EQ(checker.check(tilt(1, 2), 1'070'000).status, E2eStatus::kOk);
  checker.reset();
  EXPECT_EQ(checker.check(tilt(1, 9), 2'000'000).status, E2eStatus::kOk);
}

// The counter check alone, with the Raw frame's 8-bit counter (modulo 256): lost is the number
// of counters between the last one and this one, (c - last - 1) mod 256.
TEST(E2eCounter, EightBitCounterWrapsAndCountsTheMissing) {
  CounterStream s;
  EXPECT_EQ(advance_counter(s, 254, 256), (E2eVerdict{E2eStatus::kOk, 0}));  // the first
  EXPECT_EQ(advance_counter(s, 255, 256), (E2eVerdict{E2eStatus::kOk, 0}));
  EXPECT_EQ(advance_counter(s, 255, 256), (E2eVerdict{E2eStatus::kRepeated, 0}));
  EXPECT_EQ(advance_counter(s, 2, 256), (E2eVerdict{E2eStatus::kLost, 2}));  // 0 and 1 missing
  EXPECT_EQ(s.counter, 2);
  EXPECT_EQ(advance_counter(s, 1, 256), (E2eVerdict{E2eStatus::kLost, 254}));  // one behind
  EXPECT_EQ(advance_counter(s, 2, 256), (E2eVerdict{E2eStatus::kOk, 0}));
}

}  // namespace
}  // namespace inclino::protocol
