#include "device/sensor/pacer.hpp"

#include <gtest/gtest.h>

namespace inclino::device {
namespace {

TEST(Pacer, TicksStayOnTheGridWhateverTheLateness) {
  Pacer p(10'000, 1'000'000);
  EXPECT_EQ(p.next_due_us(), 1'000'000);
  EXPECT_EQ(p.advance(1'000'300), 0u);  // 300 us late: next due still on the grid
  EXPECT_EQ(p.next_due_us(), 1'010'000);
  EXPECT_EQ(p.advance(1'019'999), 0u);
  EXPECT_EQ(p.next_due_us(), 1'020'000);
  EXPECT_EQ(p.ticks(), 2u);
}

TEST(Pacer, OverrunSkipsWholePeriodsInsteadOfBursting) {
  Pacer p(10'000, 0);
  EXPECT_EQ(p.advance(35'000), 3u);  // ticks at 10, 20, 30 ms are missed
  EXPECT_EQ(p.next_due_us(), 40'000);
  EXPECT_EQ(p.skipped(), 3u);
  EXPECT_EQ(p.advance(40'000), 0u);
  EXPECT_EQ(p.next_due_us(), 50'000);
}

TEST(Pacer, RefusesNonPositivePeriod) {
  EXPECT_THROW(Pacer(0, 0), std::invalid_argument);
}

TEST(Pacer, SleepsUntilTheDeadline) {
  const auto due = monotonic_now_us() + 5'000;
  sleep_until_monotonic_us(due);
  EXPECT_GE(monotonic_now_us(), due);
}

}  // namespace
}  // namespace inclino::device
