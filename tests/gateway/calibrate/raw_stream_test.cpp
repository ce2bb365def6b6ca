// gateway::RawStream: counters unwrapped into sequence numbers, lost/corrupt/repeated frames
// counted, and a window report accepted only when its MAC and the gateway's own count and sums
// agree. The device's report is built with crypto::encode_report (whose bytes are checked against
// Python's hmac in raw_mac_test.cpp); the expected sums are worked out by hand below.
#include "gateway/calibrate/raw_stream.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace inclino::gateway {
namespace {

constexpr std::uint32_t kSerial = 4242;
constexpr std::uint32_t kToken = 0x5EC0DE01;

const std::vector<std::uint8_t>& secret() {
  static const std::vector<std::uint8_t> s(32, 0x5A);
  return s;
}

// The sample of sequence number `seq`: ax = seq, ay = -seq, az = 1000.
protocol::Raw sample(std::uint32_t seq) {
  return {static_cast<std::int16_t>(seq), static_cast<std::int16_t>(-static_cast<int>(seq)), 1000,
          static_cast<std::uint8_t>(seq & 0xFF)};
}

crypto::RawReportBytes report(std::uint32_t first, std::uint32_t count, std::int64_t ax,
                              std::int64_t ay, std::int64_t az, std::uint32_t token = kToken) {
  return crypto::encode_report(secret(), kSerial, token, {first, count, {ax, ay, az}});
}

TEST(RawStream, AWholeWindowIsAcceptedAndTheNextStartsAfterIt) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 300; ++seq) EXPECT_EQ(s.add(sample(seq)), seq);
  // [0, 290): sum of 0..289 = 289 * 290 / 2 = 41905; az 290 * 1000.
  EXPECT_EQ(s.check_report(secret(), kSerial, kToken, report(0, 290, 41905, -41905, 290000)), "");
  EXPECT_EQ(s.window_start(), 290u);
  for (std::uint32_t seq = 300; seq < 310; ++seq) s.add(sample(seq));
  // [290, 305): 290 + ... + 304 = 15 * 297 = 4455.
  EXPECT_EQ(s.check_report(secret(), kSerial, kToken, report(290, 15, 4455, -4455, 15000)), "");
  EXPECT_EQ(s.lost(), 0u);
}

TEST(RawStream, ALostFrameAcrossTheCounterWrapIsCountedAndRefusesTheWindow) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 300; ++seq)
    if (seq != 256) s.add(sample(seq));  // counter 255, then 1: one frame missing
  EXPECT_EQ(s.lost(), 1u);
  EXPECT_EQ(s.next_seq(), 300u);
  // The device sent all 300: 0..299 sums to 44850.
  const auto why = s.check_report(secret(), kSerial, kToken, report(0, 300, 44850, -44850, 300000));
  EXPECT_NE(why.find("the device sent 300 Raw samples"), std::string::npos) << why;
  EXPECT_NE(why.find("the gateway received 299"), std::string::npos) << why;
  EXPECT_NE(why.find("1 Raw frames lost"), std::string::npos) << why;
}

TEST(RawStream, ACorruptFrameRefusesTheWindow) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 10; ++seq) s.add(sample(seq));
  s.note_corrupt();
  EXPECT_EQ(s.corrupt(), 1u);
  const auto why = s.check_report(secret(), kSerial, kToken, report(0, 10, 45, -45, 10000));
  EXPECT_NE(why.find("1 Raw frames lost, corrupt"), std::string::npos) << why;
}

TEST(RawStream, AForgedSampleWithAGoodCrcIsCaughtByTheSums) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 10; ++seq) {
    auto r = sample(seq);
    if (seq == 4) r.ax_lsb = 400;  // a forger's frame (its CRC would be right)
    s.add(r);
  }
  const auto why = s.check_report(secret(), kSerial, kToken, report(0, 10, 45, -45, 10000));
  EXPECT_NE(why.find("sums 45, -45, 10000 LSB), the gateway received 10 (sums 441"),
            std::string::npos)
      << why;
}

TEST(RawStream, AWrongMacOrTokenIsRefused) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 10; ++seq) s.add(sample(seq));
  auto bad = report(0, 10, 45, -45, 10000);
  bad[40] ^= 0x01;
  EXPECT_NE(s.check_report(secret(), kSerial, kToken, bad).find("MAC"), std::string::npos);
  RawStream t;
  for (std::uint32_t seq = 0; seq < 10; ++seq) t.add(sample(seq));
  const auto other_session = report(0, 10, 45, -45, 10000, kToken + 1);
  EXPECT_NE(t.check_report(secret(), kSerial, kToken, other_session).find("MAC"),
            std::string::npos);
  EXPECT_NE(t.check_report(secret(), kSerial, kToken, std::vector<std::uint8_t>(47)).find("47"),
            std::string::npos);
}

TEST(RawStream, AWindowThatDoesNotStartWhereTheLastEndedIsRefused) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 10; ++seq) s.add(sample(seq));
  // Samples 0..4 left out of any window: 5 + .. + 9 = 35.
  const auto why = s.check_report(secret(), kSerial, kToken, report(5, 5, 35, -35, 5000));
  EXPECT_NE(why.find("starts at sample 5, the gateway's at 0"), std::string::npos) << why;
}

TEST(RawStream, ARepeatedFrameIsCountedNotAdded) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 5; ++seq) s.add(sample(seq));
  EXPECT_EQ(s.add(sample(4)), 4u);
  EXPECT_EQ(s.repeated(), 1u);
  EXPECT_EQ(s.next_seq(), 5u);
  EXPECT_TRUE(s.received_through(5));
  EXPECT_FALSE(s.received_through(6));
}

TEST(RawStream, A256FrameSlipCostsOneWindowNotEveryLaterOne) {
  RawStream s;
  for (std::uint32_t seq = 0; seq < 100; ++seq) s.add(sample(seq));
  // 256 frames lost in a row (seq 100..355): the counter shows no gap.
  for (std::uint32_t seq = 356; seq < 400; ++seq) s.add(sample(seq));
  EXPECT_EQ(s.lost(), 0u);
  EXPECT_EQ(s.next_seq(), 144u);  // numbered 256 too low
  // The device closed its window at 390 (0..389: 389 * 390 / 2 = 75855); the newest frame
  // received (seq 399) is renumbered to 399, near 390.
  EXPECT_TRUE(s.anchor(390));
  EXPECT_EQ(s.next_seq(), 400u);
  EXPECT_EQ(s.lost(), 256u);
  EXPECT_NE(s.check_report(secret(), kSerial, kToken, report(0, 390, 75855, -75855, 390000)), "");
  // The next window is checked on the right numbers: 390..409 = 20 * 399.5 = 7990.
  for (std::uint32_t seq = 400; seq < 420; ++seq) s.add(sample(seq));
  EXPECT_FALSE(s.anchor(410));  // nothing to renumber
  EXPECT_EQ(s.check_report(secret(), kSerial, kToken, report(390, 20, 7990, -7990, 20000)), "");
}

}  // namespace
}  // namespace inclino::gateway
