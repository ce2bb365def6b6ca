#include "device/sensor/tilt_alarm.hpp"

#include <gtest/gtest.h>

namespace inclino::device {
namespace {

TiltAlarm make(double limit = 10, double hyst = 1, std::int64_t debounce_us = 200'000) {
  TiltAlarm a;
  a.configure({limit, limit, hyst, debounce_us});
  return a;
}

TEST(TiltAlarm, RaisesOnlyAfterTheDebounceTime) {
  auto a = make();
  EXPECT_EQ(a.update(10.5, 0, 0), 0);
  EXPECT_EQ(a.update(10.5, 0, 199'999), 0);
  EXPECT_EQ(a.update(10.5, 0, 200'000), 1);  // pitch bit
}

TEST(TiltAlarm, ABriefExcursionRestartsTheDebounce) {
  auto a = make();
  a.update(11, 0, 0);
  a.update(9, 0, 100'000);  // back below: the pending raise is forgotten
  EXPECT_EQ(a.update(11, 0, 250'000), 0);
  EXPECT_EQ(a.update(11, 0, 449'999), 0);
  EXPECT_EQ(a.update(11, 0, 450'000), 1);
}

TEST(TiltAlarm, HysteresisHoldsTheAlarmUntilWellBelowTheLimit) {
  auto a = make(10, 1, 0);
  EXPECT_EQ(a.update(0, -10, 0), 2);   // |roll| >= limit: roll bit, no debounce
  EXPECT_EQ(a.update(0, -9.5, 1), 2);  // inside the hysteresis band: stays
  EXPECT_EQ(a.update(0, -8.9, 2), 0);  // below limit - hysteresis: clears
}

TEST(TiltAlarm, DisabledAxisNeverRaises) {
  TiltAlarm a;
  a.configure({0, 5, 1, 0});
  EXPECT_EQ(a.update(90, 0, 0), 0);
  EXPECT_EQ(a.update(90, 6, 1), 2);
}

}  // namespace
}  // namespace inclino::device

namespace inclino::device {
namespace {

TEST(TiltAlarm, AHysteresisAsLargeAsTheLimitStillClears) {
  auto a = make(0.5, 1.0, 0);  // limit 0.5 deg, hysteresis 1 deg: counts as 0.25 deg
  EXPECT_EQ(a.update(0.6, 0, 0), 1);
  EXPECT_EQ(a.update(0.3, 0, 1), 1);
  EXPECT_EQ(a.update(0.2, 0, 2), 0);
}

}  // namespace
}  // namespace inclino::device
