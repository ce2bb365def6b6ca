#include "device/sensor/replay_source.hpp"

#include <gtest/gtest.h>

#include "tests/device/file_test_util.hpp"

namespace inclino::device {
namespace {

using testing::fresh_dir;
using testing::put;

std::string csv_file(const std::string& text) {
  const auto f = (fresh_dir() / "samples.csv").string();
  put(f, text);
  return f;
}

std::string open_error(const std::string& file) {
  try {
    ReplaySource s(file);
  } catch (const SourceError& e) {
    return e.what();
  }
  return "";
}

std::vector<RawSample> read_all(ReplaySource& s, int max) {
  std::vector<RawSample> out;
  RawSample r;
  for (int i = 0; i < max && s.read(r) == ReadStatus::kOk; ++i) out.push_back(r);
  return out;
}

TEST(ReplaySource, ReplaysTheSamplesInOrderThenEnds) {
  const auto f = csv_file("ax,ay,az\n1,2,3\n-4,-5,-6\n");
  ReplaySource s(f);
  EXPECT_DOUBLE_EQ(s.odr_hz(), 100.0);
  EXPECT_DOUBLE_EQ(s.sensitivity_g_per_lsb(), 0.001);
  EXPECT_EQ(s.size(), 2u);
  RawSample r;
  ASSERT_EQ(s.read(r), ReadStatus::kOk);
  EXPECT_EQ(r.ax, 1);
  EXPECT_EQ(r.ay, 2);
  EXPECT_EQ(r.az, 3);
  EXPECT_FALSE(r.temperature_c);
  ASSERT_EQ(s.read(r), ReadStatus::kOk);
  EXPECT_EQ(r.az, -6);
  EXPECT_EQ(s.read(r), ReadStatus::kEnd);
  EXPECT_EQ(s.read(r), ReadStatus::kEnd);
  EXPECT_EQ(s.error(), "");
}

TEST(ReplaySource, LoopsWhenAsked) {
  const auto f = csv_file("ax,ay,az\n1,0,0\n2,0,0\n3,0,0\n");
  ReplaySource s(f, {.odr_hz = 50, .sensitivity_g_per_lsb = 0.004, .loop = true});
  EXPECT_DOUBLE_EQ(s.odr_hz(), 50.0);
  EXPECT_DOUBLE_EQ(s.sensitivity_g_per_lsb(), 0.004);
  const auto got = read_all(s, 7);
  ASSERT_EQ(got.size(), 7u);
  const int expect[] = {1, 2, 3, 1, 2, 3, 1};
  for (int i = 0; i < 7; ++i) EXPECT_EQ(got[i].ax, expect[i]);
  EXPECT_EQ(s.wraps(), 2u);
}

TEST(ReplaySource, ReadsTheSolversCsvIgnoringPosition) {
  const auto f = csv_file(
      "position,ax,ay,az\n"
      "z_down,10,-20,1000\n"
      ",11,-21,1001\n"
      "x_up,-1000,3,4\n");
  ReplaySource s(f);
  const auto got = read_all(s, 10);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[1].ax, 11);
  EXPECT_EQ(got[1].az, 1001);
  EXPECT_EQ(got[2].ax, -1000);
}

TEST(ReplaySource, TemperatureColumnAndAnyColumnOrder) {
  const auto f = csv_file(
      "# a comment line\r\n"
      "temp_c, az, ay, ax, t_us\r\n"
      "25.5, 1000, 2, 1, 0\r\n"
      "\r\n"
      ", 999, 3, 4, 10000\r\n");
  ReplaySource s(f);
  const auto got = read_all(s, 10);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].ax, 1);
  EXPECT_EQ(got[0].ay, 2);
  EXPECT_EQ(got[0].az, 1000);
  ASSERT_TRUE(got[0].temperature_c);
  EXPECT_DOUBLE_EQ(*got[0].temperature_c, 25.5);
  EXPECT_FALSE(got[1].temperature_c);  // empty cell: no temperature
  EXPECT_EQ(got[1].ax, 4);
}

TEST(ReplaySource, IntegralDecimalsAreAccepted) {
  ReplaySource s(csv_file("ax,ay,az\n12.0,-3e2,0\n"));
  RawSample r;
  ASSERT_EQ(s.read(r), ReadStatus::kOk);
  EXPECT_EQ(r.ax, 12);
  EXPECT_EQ(r.ay, -300);
}

TEST(ReplaySource, ErrorsNameTheFileAndLine) {
  auto f = csv_file("ax,ay,az\n1,2,3\n4,5\n");
  EXPECT_EQ(open_error(f), f + ":3: 2 cells, the header has 3");
  f = csv_file("ax,ay,az\n1,2,3\n\n4,5.5,6\n");
  EXPECT_EQ(open_error(f), f + ":4: not an integer LSB value: \"5.5\"");
  f = csv_file("ax,ay,az\n1,x,3\n");
  EXPECT_EQ(open_error(f), f + ":2: not an integer LSB value: \"x\"");
  f = csv_file("ax,ay,az,temp_c\n1,2,3,hot\n");
  EXPECT_EQ(open_error(f), f + ":2: temp_c is not a number: \"hot\"");
  f = csv_file("ax,ay,azz\n1,2,3\n");
  EXPECT_EQ(open_error(f),
            f + ":1: header must name the columns ax, ay and az (found \"ax,ay,azz\")");
  f = csv_file("ax,ay,az,ax\n1,2,3,4\n");
  EXPECT_EQ(open_error(f), f + ":1: column ax twice");
  f = csv_file("1,2,3\n");
  EXPECT_NE(open_error(f).find(f + ":1: header must name"), std::string::npos);
  f = csv_file("ax,ay,az\n99999999999,0,0\n");
  EXPECT_EQ(open_error(f), f + ":2: not an integer LSB value: \"99999999999\"");
}

TEST(ReplaySource, EmptyHeaderOnlyAndMissingFilesAreRefused) {
  auto f = csv_file("");
  EXPECT_EQ(open_error(f), f + ": empty (no header line)");
  f = csv_file("position,ax,ay,az\n");
  EXPECT_EQ(open_error(f), f + ": no samples after the header");
  EXPECT_EQ(open_error(f + ".missing"), f + ".missing: cannot open");
  try {
    ReplaySource s(csv_file("ax,ay,az\n1,2,3\n"), {.odr_hz = 0});
    ADD_FAILURE() << "rate 0 accepted";
  } catch (const SourceError& e) {
    EXPECT_NE(std::string(e.what()).find("rate must be positive"), std::string::npos);
  }
}

}  // namespace
}  // namespace inclino::device
