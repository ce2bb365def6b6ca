// gateway/bus_plan: the batch's bus load and the Raw divider, against figures worked by hand
// from ISO 11898-1 frame lengths with worst-case stuffing (Davis et al. 2007, eq. 1):
//   8-byte standard frame: 8*8 + 47 + floor((34 + 64 - 1) / 4) = 111 + 24 = 135 bits
//   1-byte standard frame: 8 + 47 + floor((34 + 8 - 1) / 4)    = 55 + 10  = 65 bits
// SDO per unit in the busiest second: 2 keep-alive frames + 20 per face end, every unit's face
// end in it (ceil(1 / capture_s) of them); the mean: 2 + 20 / capture_s. The divider: the
// smallest that fits and leaves half of the limit to SDO, else the smallest that fits.
#include "gateway/calibrate/bus_plan.hpp"

#include <gtest/gtest.h>

namespace inclino::gateway {
namespace {

BusPlanInput input(int units, double capture_s, double bit_rate_bps = 250'000) {
  BusPlanInput in;
  in.units = units;
  in.capture_s = capture_s;
  in.bit_rate_bps = bit_rate_bps;
  return in;
}

TEST(BusPlan, SixteenUnitsAt250kTakeEveryThirdSampleWithTiltAndAccelPaused) {
  // Divider 1: Raw 100 * 135 + heartbeat 65 + SDO (2 + 20) * 135 = 16535 bit/s a unit in the
  // busiest second, 16 units 264560 bit/s = 105.824 % of 250 kbit/s: over 70 %.
  const auto over = bus_of(input(16, 2), 1, true);
  EXPECT_DOUBLE_EQ(over.bits_per_s, 264560);
  EXPECT_NEAR(over.load_percent, 105.824, 1e-9);
  EXPECT_FALSE(over.fits);
  // Divider 2: Raw 50 * 135 = 6750, + 65 + 2970 = 9785 a unit, 156560 bit/s = 62.624 %; the
  // mean over a 2 s face: SDO (2 + 10) * 135 = 1620, 8435 a unit, 134960 bit/s = 53.984 %. It
  // fits, but its streams (16 * 6815 = 109040 bit/s) take more than half of the 175000.
  const auto two = bus_of(input(16, 2), 2, true);
  EXPECT_DOUBLE_EQ(two.bits_per_s, 156560);
  EXPECT_NEAR(two.load_percent, 62.624, 1e-9);
  EXPECT_NEAR(two.mean_load_percent, 53.984, 1e-9);
  EXPECT_TRUE(two.fits);
  EXPECT_DOUBLE_EQ(two.stream_bits_per_s, 16 * 6815);
  // Divider 3: Raw 100 / 3 * 135 = 4500, + 65 = 4565 a unit, 73040 bit/s of streams (<= 87500);
  // the busiest second 16 * (4565 + 2970) = 120560 bit/s = 48.224 %, the mean 16 * (4565 +
  // 1620) = 98960 = 39.584 %.
  const auto plan = plan_bus(input(16, 2));
  EXPECT_EQ(plan.raw_divider, 3);
  EXPECT_TRUE(plan.quiet);
  EXPECT_DOUBLE_EQ(plan.raw_hz, 100.0 / 3);
  EXPECT_DOUBLE_EQ(plan.stream_bits_per_s, 73040);
  EXPECT_DOUBLE_EQ(plan.bits_per_s, 120560);
  EXPECT_NEAR(plan.load_percent, 48.224, 1e-9);
  EXPECT_NEAR(plan.mean_load_percent, 39.584, 1e-9);
  EXPECT_DOUBLE_EQ(plan.frames_per_s, 16 * (100.0 / 3 + 1 + 22));
  EXPECT_TRUE(plan.fits);
}

TEST(BusPlan, TheDividerLeavesHalfTheLimitToSdoWhenItCan) {
  // Four units at 125 kbit/s, <= 60 % (75000 bit/s): divider 1 fits (4 * 16535 = 66140 =
  // 52.912 %) but its streams (4 * 13565 = 54260) are over 37500; divider 2: 4 * 6815 = 27260.
  auto in = input(4, 2, 125'000);
  in.max_load_percent = 60;
  EXPECT_TRUE(bus_of(in, 1, true).fits);
  const auto plan = plan_bus(in);
  EXPECT_EQ(plan.raw_divider, 2);
  EXPECT_NEAR(plan.load_percent, 31.312, 1e-9);  // 4 * 9785 = 39140 of 125000
  // One unit with Tilt every 1 ms (135000 bit/s): no divider leaves half of 175000, so the
  // smallest that fits: 135000 + 13500 + Accel 1350 + 65 + 2970 = 152885 = 61.154 %.
  auto fast_tilt = input(1, 2);
  fast_tilt.tilt_period_ms = 1;
  const auto kept = plan_bus(fast_tilt);
  EXPECT_EQ(kept.raw_divider, 1);
  EXPECT_TRUE(kept.fits);
  EXPECT_NEAR(kept.load_percent, 61.154, 1e-9);
}

TEST(BusPlan, OneUnitKeepsEverythingAndEverySample) {
  // Raw 13500 + Tilt 100 * 135 + Accel 10 * 135 + heartbeat 65 = 28415, + SDO (2 + 20) * 135
  // = 31385 in the busiest second (12.554 %); the mean over 5 s faces (2 + 4) * 135: 29225.
  const auto plan = plan_bus(input(1, 5));
  EXPECT_EQ(plan.raw_divider, 1);
  EXPECT_FALSE(plan.quiet);
  EXPECT_DOUBLE_EQ(plan.bits_per_s, 31385);
  EXPECT_NEAR(plan.load_percent, 12.554, 1e-9);
  EXPECT_NEAR(plan.mean_load_percent, 11.69, 1e-9);
}

TEST(BusPlan, FourUnitsNeedNoDividerAndSixteenAt500kEverySecondSample) {
  // Quiet, divider 1: 13500 + 65 + 2970 = 16535 a unit; streams 4 * 13565 = 54260 <= 87500.
  EXPECT_EQ(plan_bus(input(4, 5)).raw_divider, 1);
  EXPECT_NEAR(plan_bus(input(4, 5)).load_percent, 4 * 16535 / 2500.0, 1e-9);  // 26.456 %
  // 500 kbit/s, <= 350000: divider 1 fits (264560 = 52.912 %) but its streams 16 * 13565 =
  // 217040 are over 175000; divider 2: 109040, busiest 156560 = 31.312 %.
  EXPECT_TRUE(bus_of(input(16, 5, 500'000), 1, true).fits);
  const auto fast = plan_bus(input(16, 5, 500'000));
  EXPECT_EQ(fast.raw_divider, 2);
  EXPECT_NEAR(fast.load_percent, 31.312, 1e-9);
}

TEST(BusPlan, ThirtyTwoUnitsNeedEverySixthSample) {
  // Divider 5: Raw 20 * 135 = 2700, (2700 + 65 + 2970) * 32 = 183520 = 73.408 %; divider 6:
  // Raw 16.67 * 135 = 2250, (2250 + 3035) * 32 = 169120 = 67.648 %.
  EXPECT_FALSE(bus_of(input(32, 5), 5, true).fits);
  EXPECT_NEAR(bus_of(input(32, 5), 5, true).load_percent, 73.408, 1e-9);
  const auto plan = plan_bus(input(32, 5));
  EXPECT_EQ(plan.raw_divider, 6);
  EXPECT_NEAR(plan.load_percent, 67.648, 1e-9);
}

TEST(BusPlan, FacesShorterThanASecondPutSeveralFaceEndsInTheBusiestSecond) {
  // 0.4 s faces: ceil(2.5) = 3 face ends, SDO 2 + 60 = 62 frames = 8370 bit; the mean 2 + 50 =
  // 52 frames = 7020 bit. One unit quiet at divider 1: 13500 + 65 + 8370 = 21935 (8.774 %),
  // mean 20585 (8.234 %).
  const auto one = bus_of(input(1, 0.4), 1, true);
  EXPECT_DOUBLE_EQ(one.bits_per_s, 21935);
  EXPECT_NEAR(one.load_percent, 8.774, 1e-9);
  EXPECT_NEAR(one.mean_load_percent, 8.234, 1e-9);
}

TEST(BusPlan, AUnitsStreamsAreRawTiltAccelAndHeartbeat) {
  BusPlanInput in;
  // Raw 50 * 135 + Accel 10 * 135 + heartbeat 65 = 8165; with Tilt 100 * 135 more: 21665.
  EXPECT_DOUBLE_EQ(unit_stream_bits_per_s(in, 2, false, true), 8165);
  EXPECT_DOUBLE_EQ(unit_stream_bits_per_s(in, 2, true, true), 21665);
  // After a batch unit's capture: Raw once a second (divider 100), Tilt and Accel off: 200.
  EXPECT_DOUBLE_EQ(unit_stream_bits_per_s(in, 100, false, false), 200);
}

TEST(BusPlan, ABusThatCannotCarryTheBatchSaysSo) {
  // 400 units at 125 kbit/s: the heartbeats and SDOs alone are over 70 %.
  const auto plan = plan_bus(input(400, 5, 125'000));
  EXPECT_FALSE(plan.fits);
  EXPECT_EQ(plan.raw_divider, 100);
}

}  // namespace
}  // namespace inclino::gateway
