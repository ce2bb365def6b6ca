#include "protocol/candump.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

namespace inclino::protocol {
namespace {

CandumpLine make(std::uint32_t id, bool ext, std::uint8_t dlc, std::int64_t t = 1700000000123456) {
  CandumpLine l;
  l.time_us = t;
  l.iface = "vcan0";
  l.frame.id = id;
  l.frame.extended = ext;
  l.frame.dlc = dlc;
  for (int i = 0; i < dlc; ++i) l.frame.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  return l;
}

TEST(ProtoCandump, FormatsLikeCandumpL) {
  EXPECT_EQ(format_candump(make(0x181, false, 8)),
            "(1700000000.123456) vcan0 181#A0A1A2A3A4A5A6A7");
  EXPECT_EQ(format_candump(make(0x12345678, true, 2)), "(1700000000.123456) vcan0 12345678#A0A1");
  EXPECT_EQ(format_candump(make(0x7FF, false, 0, 5)), "(0.000005) vcan0 7FF#");
  CandumpLine rtr = make(0x123, false, 0);
  rtr.frame.rtr = true;
  EXPECT_EQ(format_candump(rtr), "(1700000000.123456) vcan0 123#R");
}

TEST(ProtoCandump, RoundTrips) {
  for (std::uint8_t dlc = 0; dlc <= 8; ++dlc) {
    for (const auto& [id, ext] :
         {std::pair{0x000u, false}, std::pair{0x581u, false}, std::pair{0x7FFu, false},
          std::pair{0x1FFFFFFFu, true}, std::pair{0x0u, true}}) {
      const CandumpLine in = make(id, ext, dlc, 123456789);
      auto out = parse_candump(format_candump(in));
      ASSERT_TRUE(out.has_value()) << format_candump(in);
      EXPECT_EQ(out->time_us, in.time_us);
      EXPECT_EQ(out->iface, in.iface);
      EXPECT_EQ(out->frame, in.frame);
    }
  }
  CandumpLine rtr = make(0x701, false, 0);
  rtr.frame.rtr = true;
  auto out = parse_candump(format_candump(rtr));
  ASSERT_TRUE(out);
  EXPECT_TRUE(out->frame.rtr);
  EXPECT_EQ(out->frame.id, 0x701u);
}

TEST(ProtoCandump, AcceptsLowercaseAndTrailingNewline) {
  auto l = parse_candump("(1.000001) can0 1ab#deadBEEF\r\n");
  ASSERT_TRUE(l);
  EXPECT_EQ(l->time_us, 1000001);
  EXPECT_EQ(l->iface, "can0");
  EXPECT_EQ(l->frame.id, 0x1ABu);
  EXPECT_EQ(l->frame.dlc, 4);
  EXPECT_EQ(l->frame.data[0], 0xDE);
  EXPECT_EQ(l->frame.data[3], 0xEF);
}

TEST(ProtoCandump, TheLargestTimeRoundTrips) {
  // 9e12 s is the largest accepted (9e18 us < INT64_MAX = 9.22e18).
  const auto line = parse_candump("(9000000000000.999999) vcan0 123#01");
  ASSERT_TRUE(line.has_value());
  EXPECT_EQ(line->time_us, 9'000'000'000'000'999'999LL);
  EXPECT_EQ(format_candump(*line), "(9000000000000.999999) vcan0 123#01");
  EXPECT_FALSE(parse_candump("(9000000000001.000000) vcan0 123#01").has_value());
}

TEST(ProtoCandump, RefusesMalformedLines) {
  for (const char* bad : {
           "",
           "garbage",
           "1700000000.123456 vcan0 181#00",   // no parentheses
           "(1700000000.12345) vcan0 181#00",  // 5 fraction digits
           "(1700000000) vcan0 181#00",        // no fraction
           "(abc.123456) vcan0 181#00",        // bad seconds
           "(1.123456)vcan0 181#00",           // no space
           "(1.123456) vcan0",                 // no frame
           "(1.123456)  181#00",               // empty interface
           "(1.123456) vcan0 18#00",           // 2-digit id
           "(1.123456) vcan0 1811#00",         // 4-digit id
           "(1.123456) vcan0 800#00",          // 11-bit id too large
           "(1.123456) vcan0 20000000#00",     // 29-bit id too large
           "(1.123456) vcan0 18G#00",          // bad hex in id
           "(1.123456) vcan0 181#0",           // odd number of digits
           "(1.123456) vcan0 181#0011223344556677889",
           "(1.123456) vcan0 181#001122334455667788",  // 9 bytes
           "(1.123456) vcan0 181#ZZ",                  // bad hex in data
           "(1.123456) vcan0 181",                     // no '#'
           "(-1.500000) vcan0 123#",                   // negative time (fuzz_candump)
           "(+1.500000) vcan0 123#",                   // a sign
           "(1x.500000) vcan0 123#",                   // seconds not all digits
           "(1.12345x) vcan0 123#",                    // fraction not all digits
           "(8888888888888888.123450) vcan0 121#",     // microseconds overflow int64
       }) {
    EXPECT_FALSE(parse_candump(bad).has_value()) << bad;
  }
}

// The buffer form reads a line up to its newline as parse_candump_view reads the line alone:
// interface a view into the buffer, remote frames with anything after the 'R', CR and spaces
// before the newline.
TEST(ProtoCandump, LineInABufferReadsAsTheLineAlone) {
  const std::string buf =
      "(1.000001) vcan0 123#R junk\n(9000000000000.999999) v 12345678#01 \r\n(2.0) v 1#\n";
  const char* const end = buf.data() + buf.size();
  std::int64_t t = 0;
  std::string_view iface;
  CanFrame f;
  const char* nl = parse_candump_line(buf.data(), end, t, iface, f);
  ASSERT_EQ(nl, buf.data() + buf.find('\n'));
  EXPECT_EQ(t, 1000001);
  EXPECT_EQ(iface, "vcan0");
  EXPECT_EQ(iface.data(), buf.data() + 11);
  EXPECT_TRUE(f.rtr);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.dlc, 0);
  nl = parse_candump_line(nl + 1, end, t, iface, f);
  ASSERT_NE(nl, nullptr);
  EXPECT_EQ(*nl, '\n');
  EXPECT_EQ(t, 9000000000000999999);
  EXPECT_EQ(iface, "v");
  EXPECT_TRUE(f.extended);
  EXPECT_FALSE(f.rtr);
  EXPECT_EQ(f.id, 0x12345678u);
  EXPECT_EQ(f.dlc, 1);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(parse_candump_line(nl + 1, end, t, iface, f), nullptr);  // five decimals short
}

// Lines built from candump-like pieces, then mutated at random: the buffer form accepts
// "LINE\n" exactly when parse_candump_view accepts LINE, with the same result.
TEST(ProtoCandump, BufferAndTextFormsAgreeOnMutatedLines) {
  std::mt19937 rng(17);
  const std::string alphabet = "0123456789ABCDEFabcdef#.() Rrxz-\r";
  const std::vector<std::string> seeds = {"(1700000000.000100) vcan0 181#D204C9FD010300B4",
                                          "(0.000000) can0 0CF02980#0040830000001114",
                                          "(12.345678) x 7FF#",
                                          "(1.000001) vcan1 123#R",
                                          "(99.999999) vcan0 18FECA80#04FF00F0FF01",
                                          "(9000000000000.000000) v 7FF#01 \r"};
  int accepted = 0, refused = 0;
  for (int i = 0; i < 200000; ++i) {
    std::string text = seeds[static_cast<std::size_t>(i) % seeds.size()];
    const int mutations = static_cast<int>(rng() % 3);
    for (int m = 0; m < mutations; ++m) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0:
          text[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          text.erase(at, 1);
          break;
        default:
          text.insert(at, 1, alphabet[rng() % alphabet.size()]);
      }
    }
    const auto view = parse_candump_view(text);
    const std::string line = text + "\n";
    std::int64_t t = -1;
    std::string_view iface;
    CanFrame f;
    const char* nl = parse_candump_line(line.data(), line.data() + line.size(), t, iface, f);
    ASSERT_EQ(nl != nullptr, view.has_value()) << text;
    if (!view) {
      ++refused;
      continue;
    }
    ++accepted;
    EXPECT_EQ(nl, line.data() + text.size()) << text;
    EXPECT_EQ(t, view->time_us) << text;
    EXPECT_EQ(iface, view->iface) << text;
    EXPECT_EQ(f, view->frame) << text;
  }
  EXPECT_GT(accepted, 50000);  // the unmutated and harmlessly mutated lines
  EXPECT_GT(refused, 50000);
}

}  // namespace
}  // namespace inclino::protocol
