// gateway/bus_plan: the batch's bus load and the Raw divider, against figures worked by hand
// from ISO 11898-1 frame lengths with worst-case stuffing (Davis et al. 2007, eq. 1):
//   8-byte standard frame: 8*8 + 47 + floor((34 + 64 - 1) / 4) = 111 + 24 = 135 bits
//   1-byte standard frame: 8 + 47 + floor((34 + 8 - 1) / 4)    = 55 + 10  = 65 bits
// SDO per unit: 2 keep-alive frames/s + 20 frames per face over the capture seconds.
#include "gateway/bus_plan.hpp"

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

TEST(BusPlan, SixteenUnitsAt250kNeedEverySecondSampleWithTiltAndAccelPaused) {
  // Divider 1: Raw 100 * 135 + heartbeat 65 + SDO (2 + 20/2) * 135 = 15185 bit/s a unit,
  // 16 units 242960 bit/s = 97.2 % of 250 kbit/s: over 70 %.
  const auto over = bus_of(input(16, 2), 1, true);
  EXPECT_DOUBLE_EQ(over.bits_per_s, 242960);
  EXPECT_NEAR(over.load_percent, 97.184, 1e-9);
  EXPECT_FALSE(over.fits);
  // Divider 2: Raw 50 * 135 = 6750, + 65 + 1620 = 8435 a unit, 134960 bit/s = 53.984 %.
  const auto plan = plan_bus(input(16, 2));
  EXPECT_EQ(plan.raw_divider, 2);
  EXPECT_TRUE(plan.quiet);
  EXPECT_DOUBLE_EQ(plan.raw_hz, 50);
  EXPECT_DOUBLE_EQ(plan.bits_per_s, 134960);
  EXPECT_NEAR(plan.load_percent, 53.984, 1e-9);
  EXPECT_DOUBLE_EQ(plan.frames_per_s, 16 * (50 + 1 + 12));
  EXPECT_TRUE(plan.fits);
}

TEST(BusPlan, OneUnitKeepsEverythingAndEverySample) {
  // Raw 13500 + Tilt 100 * 135 + Accel 10 * 135 + heartbeat 65 + SDO (2 + 4) * 135 = 29225.
  const auto plan = plan_bus(input(1, 5));
  EXPECT_EQ(plan.raw_divider, 1);
  EXPECT_FALSE(plan.quiet);
  EXPECT_DOUBLE_EQ(plan.bits_per_s, 29225);
  EXPECT_NEAR(plan.load_percent, 11.69, 1e-9);
}

TEST(BusPlan, FourUnitsAndA500kBusNeedNoDivider) {
  // Quiet, divider 1, 5 s faces: 13500 + 65 + 810 = 14375 a unit.
  EXPECT_EQ(plan_bus(input(4, 5)).raw_divider, 1);
  EXPECT_NEAR(plan_bus(input(4, 5)).load_percent, 4 * 14375 / 2500.0, 1e-9);  // 23 %
  const auto fast = plan_bus(input(16, 5, 500'000));
  EXPECT_EQ(fast.raw_divider, 1);
  EXPECT_NEAR(fast.load_percent, 46.0, 1e-9);  // 230000 of 500000
}

TEST(BusPlan, ThirtyTwoUnitsNeedEveryThirdSample) {
  // Divider 2: (6750 + 875) * 32 = 244000 = 97.6 %; divider 3: (4500 + 875) * 32 = 172000 = 68.8 %.
  EXPECT_FALSE(bus_of(input(32, 5), 2, true).fits);
  const auto plan = plan_bus(input(32, 5));
  EXPECT_EQ(plan.raw_divider, 3);
  EXPECT_NEAR(plan.load_percent, 68.8, 1e-9);
}

TEST(BusPlan, ABusThatCannotCarryTheBatchSaysSo) {
  // 400 units at 125 kbit/s: the heartbeats and SDOs alone are over 70 %.
  const auto plan = plan_bus(input(400, 5, 125'000));
  EXPECT_FALSE(plan.fits);
  EXPECT_EQ(plan.raw_divider, 100);
}

}  // namespace
}  // namespace inclino::gateway
