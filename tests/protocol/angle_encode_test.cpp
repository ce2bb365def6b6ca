// The angles of the Tilt and Alarm frames (encode_tilt, encode_alarm round by truncation, not
// libm's floor) against the scaling rule of protocol/scaling.hpp (angle_to_centideg): the same
// int16 for every input tried, in particular a few ulp either side of every rounding boundary.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "protocol/frames.hpp"
#include "protocol/scaling.hpp"

namespace {

using namespace inclino::protocol;

std::int16_t tilt_pitch_of(double deg) {
  Tilt t;
  t.pitch_deg = deg;
  const CanFrame f = encode_tilt(5, t);
  return static_cast<std::int16_t>(f.data[0] | (f.data[1] << 8));
}
std::int16_t tilt_roll_of(double deg) {
  Tilt t;
  t.roll_deg = deg;
  const CanFrame f = encode_tilt(5, t);
  return static_cast<std::int16_t>(f.data[2] | (f.data[3] << 8));
}
std::int16_t alarm_pitch_of(double deg) {
  Alarm a;
  a.pitch_deg = deg;
  const CanFrame f = encode_alarm(5, a);
  return static_cast<std::int16_t>(f.data[0] | (f.data[1] << 8));
}

TEST(ProtoAngleEncode, ByHand) {
  EXPECT_EQ(tilt_pitch_of(12.34), 1234);
  EXPECT_EQ(tilt_pitch_of(-12.34), -1234);
  EXPECT_EQ(tilt_pitch_of(0.006), 1);
  EXPECT_EQ(tilt_pitch_of(-0.006), -1);
  EXPECT_EQ(tilt_pitch_of(0.004), 0);
  EXPECT_EQ(tilt_pitch_of(-0.0), 0);
  EXPECT_EQ(tilt_pitch_of(180.0), 18000);
  EXPECT_EQ(tilt_pitch_of(-180.0), -18000);
  EXPECT_EQ(tilt_pitch_of(400.0), 18000);
  EXPECT_EQ(tilt_pitch_of(-1e300), -18000);
  EXPECT_EQ(tilt_pitch_of(std::numeric_limits<double>::infinity()), 18000);
  EXPECT_EQ(tilt_pitch_of(-std::numeric_limits<double>::infinity()), -18000);
  EXPECT_EQ(tilt_pitch_of(std::numeric_limits<double>::quiet_NaN()), 0);
  EXPECT_EQ(tilt_roll_of(-179.99), -17999);
}

TEST(ProtoAngleEncode, SameAsTheScalingRuleAroundEveryBoundaryAndOnADenseSweep) {
  std::vector<double> inputs;
  // Every half-centidegree boundary of [-180.01, 180.01] and 4 ulp either side of it.
  for (int k = -36002; k <= 36002; ++k) {
    double d = k * 0.005;
    for (int i = 0; i < 4; ++i) d = std::nextafter(d, -1e9);
    for (int i = 0; i < 9; ++i, d = std::nextafter(d, 1e9)) inputs.push_back(d);
  }
  for (double d = -200.0; d <= 200.0; d += 0.000137) inputs.push_back(d);
  for (double d : {0.0,
                   -0.0,
                   1e-300,
                   -1e-300,
                   0.005,
                   -0.005,
                   0.015,
                   -0.015,
                   179.995,
                   -179.995,
                   180.005,
                   -180.005,
                   327.67,
                   -327.68,
                   1e300,
                   -1e300,
                   std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::max(),
                   std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::quiet_NaN()})
    inputs.push_back(d);
  for (const double d : inputs) {
    const std::int16_t want = angle_to_centideg(d);
    ASSERT_EQ(tilt_pitch_of(d), want) << d;
    ASSERT_EQ(tilt_roll_of(d), want) << d;
    ASSERT_EQ(alarm_pitch_of(d), want) << d;
  }
  // Pitch and roll together (encode_tilt rounds both at once): every input beside another one,
  // so that one angle on the exact path and the other not, and both on either, all occur.
  const std::size_t n = inputs.size();
  for (std::size_t i = 0; i < n; ++i) {
    Tilt t;
    t.pitch_deg = inputs[i];
    t.roll_deg = inputs[(i * 7919 + 13) % n];
    const CanFrame f = encode_tilt(5, t);
    ASSERT_EQ(static_cast<std::int16_t>(f.data[0] | (f.data[1] << 8)),
              angle_to_centideg(t.pitch_deg))
        << t.pitch_deg << ", " << t.roll_deg;
    ASSERT_EQ(static_cast<std::int16_t>(f.data[2] | (f.data[3] << 8)),
              angle_to_centideg(t.roll_deg))
        << t.pitch_deg << ", " << t.roll_deg;
  }
}

}  // namespace
