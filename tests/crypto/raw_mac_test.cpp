// crypto/raw_mac: the 48-byte Raw-window report of 0x2200:4. The expected bytes were computed
// independently with Python (struct.pack('<IIqqq', ...) for the window; hmac.new(secret,
// b"inclino-raw-v1" + struct.pack('<II', serial, token) + window, hashlib.sha256).digest()[:16]
// for the MAC) and pasted here.
#include "crypto/raw_mac.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

namespace inclino::crypto {
namespace {

std::vector<std::uint8_t> secret() {
  std::vector<std::uint8_t> s;
  for (int i = 0; i < 32; ++i) s.push_back(static_cast<std::uint8_t>(i));  // 00 01 .. 1F
  return s;
}

constexpr std::uint32_t kSerial = 0x12345678;
constexpr std::uint32_t kToken = 0xCAFEBABE;

const RawWindow kWindow{256, 500, {-123456, 7890123, 8191500}};
constexpr std::array<std::uint8_t, 32> kWindowBytes = {
    0x00, 0x01, 0x00, 0x00, 0xF4, 0x01, 0x00, 0x00, 0xC0, 0x1D, 0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
    0xCB, 0x64, 0x78, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0xFE, 0x7C, 0x00, 0x00, 0x00, 0x00, 0x00};
constexpr RawMac kMac = {0x70, 0xBF, 0xD5, 0xBE, 0x57, 0xCD, 0xB5, 0xAC,
                         0x93, 0x9B, 0x09, 0x01, 0xF3, 0x7B, 0xA9, 0xB2};

TEST(RawMac, WindowBytesAreLittleEndian) {
  EXPECT_EQ(encode_window(kWindow), kWindowBytes);
  EXPECT_EQ(decode_window(kWindowBytes), kWindow);
  const RawWindow high{0xFFFFFF00u, 3, {-3 * 32768, 3 * 32767, -1}};
  constexpr std::array<std::uint8_t, 32> high_bytes = {
      0x00, 0xFF, 0xFF, 0xFF, 0x03, 0x00, 0x00, 0x00, 0x00, 0x80, 0xFE,
      0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0x7F, 0x01, 0x00, 0x00, 0x00,
      0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(encode_window(high), high_bytes);
  EXPECT_EQ(decode_window(high_bytes), high);
}

TEST(RawMac, MacMatchesPythonHmac) {
  const auto s = secret();
  EXPECT_EQ(raw_mac(s, kSerial, kToken, kWindow), kMac);
  const RawReportBytes report = encode_report(s, kSerial, kToken, kWindow);
  EXPECT_TRUE(std::equal(kWindowBytes.begin(), kWindowBytes.end(), report.begin()));
  EXPECT_TRUE(std::equal(kMac.begin(), kMac.end(), report.begin() + 32));
  EXPECT_TRUE(verify_report(s, kSerial, kToken, report));
}

TEST(RawMac, VerifyRefusesAnyChange) {
  const auto s = secret();
  const RawReportBytes good = encode_report(s, kSerial, kToken, kWindow);
  for (std::size_t byte = 0; byte < good.size(); ++byte) {
    RawReportBytes bad = good;
    bad[byte] ^= 0x01;
    EXPECT_FALSE(verify_report(s, kSerial, kToken, bad)) << "byte " << byte;
  }
  EXPECT_FALSE(verify_report(s, kSerial + 1, kToken, good));  // another unit
  EXPECT_FALSE(verify_report(s, kSerial, kToken + 1, good));  // another session
  auto other = s;
  other[0] ^= 0x80;
  EXPECT_FALSE(verify_report(other, kSerial, kToken, good));  // another secret
}

TEST(RawMac, AccumulatesAndStartsTheNextWindow) {
  RawWindow w{10, 0, {}};
  add_sample(w, 1000, -2, 16384);
  add_sample(w, -32768, 32767, -1);
  EXPECT_EQ(w, (RawWindow{10, 2, {1000 - 32768, -2 + 32767, 16384 - 1}}));
  EXPECT_EQ(next_window(w), (RawWindow{12, 0, {0, 0, 0}}));
}

}  // namespace
}  // namespace inclino::crypto
