// gateway/sdo_budget: the batch's shared SDO budget, against figures worked by hand (an SDO
// frame is 135 bits: 8-byte standard frame, worst-case stuffing, protocol/bus_load.hpp) and a
// brute-force check of every 1 ms step's window over a simulated batch (streams integrated over
// the window, as the model at the top of gateway/master/sdo_budget.hpp counts them).
#include "gateway/master/sdo_budget.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

namespace inclino::gateway {
namespace {

constexpr double kLimit = 175'000;  // 70 % of 250 kbit/s

TEST(SdoBudget, AnEmptyBusTakes1296FramesASecond) {
  SdoBudget b(kLimit);
  EXPECT_EQ(b.frames_allowed(0), 1296);  // floor(175000 / 135) = floor(1296.3)
  for (int i = 0; i < 648; ++i) ASSERT_EQ(b.admit(2, 0), 0) << i;
  EXPECT_EQ(b.admit(2, 0), 1000);  // the window (0, 1000] has no room until t = 1000
  EXPECT_EQ(b.admit(2, 999), 1);
  EXPECT_EQ(b.admit(2, 1000), 0);  // the frames of t = 0 have left the window
}

TEST(SdoBudget, StreamsAndTheirReserveTakeTheirShareFirst) {
  SdoBudget b(kLimit);
  // Sixteen units with Raw at 50 Hz and a heartbeat: 16 * 6815 = 109040 bit/s, and a reserve of
  // 3 frames each: 48 * 135 = 6480 bit; left 175000 - 115520 = 59480 bit = 440.6 frames.
  for (int u = 0; u < 16; ++u) ASSERT_EQ(b.set_streams(u, 6815, 0), 0);
  EXPECT_EQ(b.frames_allowed(0), 440);
  for (int i = 0; i < 220; ++i) ASSERT_EQ(b.admit(2, 10), 0) << i;
  EXPECT_GT(b.admit(2, 10), 0);
}

TEST(SdoBudget, AStreamCountsForTheTimeItRanInTheWindow) {
  SdoBudget b(kLimit);
  for (int u = 0; u < 16; ++u) b.set_streams(u, 6815, 0);
  for (int u = 0; u < 16; ++u) b.set_streams(u, 0, 500);  // every session over at t = 500
  // The fullest window holding t = 600 starts at or before 0: the streams' 500 ms = 54520 bit,
  // and the reserve of the sixteen units stopped inside it (6480): floor(114000 / 135) = 844.
  EXPECT_EQ(b.frames_allowed(600), 844);
  // (499, 1499] holds 1 ms of them: 109.04 + 6480 bit; floor(168410.96 / 135) = 1247.
  EXPECT_EQ(b.frames_allowed(1499), 1247);
  EXPECT_EQ(b.frames_allowed(1500), 1296);  // (500, 1500]: none, and no reserve
}

TEST(SdoBudget, AStreamThatSlowedCountsItsFastPartOnly) {
  // Sixteen units' Raw from 50 Hz down to 1 Hz at t = 500 (after their last face): 16 * (135 +
  // 65) = 3200 bit/s from then on. At t = 700 the fullest window holding it is (0, 1000]: 0.5 s *
  // 109040 + 0.2 s * 3200 (to now) + 0.3 s * 3200 (after now) + 6480 reserve = 62600 bit;
  // floor(112400 / 135) = 832 frames. (Counting the fastest total in the window, as a budget
  // without the integration would, leaves 488.)
  SdoBudget b(kLimit);
  for (int u = 0; u < 16; ++u) b.set_streams(u, 6815, 0);
  for (int u = 0; u < 16; ++u) b.set_streams(u, 200, 500);
  EXPECT_EQ(b.frames_allowed(700), 832);
  // At t = 1200, (200, 1200]: 0.3 s * 109040 + 0.7 s * 3200 + 6480 = 41432; floor(989.4).
  EXPECT_EQ(b.frames_allowed(1200), 989);
  // From t = 1500 the windows hold the slow streams only: 3200 + 6480 bit, floor(165320 / 135).
  EXPECT_EQ(b.frames_allowed(1500), 1224);
}

TEST(SdoBudget, TheWaitEndsWhenEnoughEarlierFramesHaveLeft) {
  SdoBudget b(kLimit);
  ASSERT_EQ(b.admit(600, 0), 0);
  ASSERT_EQ(b.admit(600, 300), 0);
  // 1200 + 200 > 1296; without the 600 of t = 0 it fits: at t = 1000, 600 ms after t = 400.
  EXPECT_EQ(b.admit(200, 400), 600);
  EXPECT_EQ(b.admit(200, 999), 1);
  EXPECT_EQ(b.admit(200, 1000), 0);
}

TEST(SdoBudget, ARiseOfTheStreamsWaitsForRoomLikeARequest) {
  SdoBudget b(kLimit);
  ASSERT_EQ(b.admit(1200, 0), 0);
  // 1200 frames at t = 0 (162000 bit) beside 109040 bit/s from t = 100 on and one unit's reserve
  // (405): the window (0-, 1000-] would hold 162000 + 0.9 * 109040 + 405 = 260541 bit. The rise
  // waits (asked again within kRiseRecheckMs), and nothing changes meanwhile.
  EXPECT_EQ(b.set_streams(1, 109'040, 100), SdoBudget::kRiseRecheckMs);
  EXPECT_EQ(b.frames_allowed(100), 1296 - 1200);
  // At t = 884: 162000 + 0.116 * 109040 + 405 = 175053.6, still over; at t = 885 the window
  // (0-, 1000-] holds 162000 + 0.115 * 109040 + 405 = 174944.6: the rise goes.
  EXPECT_GT(b.set_streams(1, 109'040, 884), 0);
  EXPECT_EQ(b.set_streams(1, 109'040, 885), 0);
  // At t = 886 the window (0-, 1000-] holds the 1200 frames, the stream's 115 ms from t = 885
  // (12539.6 bit) and the reserve: 174944.6; 2 frames more (270 bit) do not fit. The wait (exact
  // for a request: the windows' content does not depend on when it goes) is until t = 1000.
  EXPECT_EQ(b.admit(2, 886), 1000 - 886);
  EXPECT_EQ(b.admit(2, 1000), 0);
  // Lowering never waits.
  EXPECT_EQ(b.set_streams(1, 200, 1001), 0);
}

TEST(SdoBudget, AWaitEndsWhereTheOverfullWindowsHaveLeft) {
  // Streams of 100000 bit/s on (0, 500], none after; at t = 900, 1200 frames (162000 bit) beside
  // the stopped unit's reserve (405 bit) leave 12595 bit for streams in a window. The window
  // (s, s + 1000] holds 100000 * (500 - s) / 1000 of them for s in [0, 500): within 12595 from
  // s = 374.05 on, so the request goes once every window holding it starts there: t = 1375.
  SdoBudget b(kLimit);
  ASSERT_EQ(b.set_streams(1, 100'000, 0), 0);
  ASSERT_EQ(b.set_streams(1, 0, 500), 0);
  EXPECT_EQ(b.admit(1200, 900), 1375 - 900);
  EXPECT_GT(b.admit(1200, 1374), 0);  // s = 374: 12600 + 162000 + 405 = 175005
  EXPECT_EQ(b.admit(1200, 1375), 0);  // s = 375: 12500 + 162000 + 405 = 174905
}

TEST(SdoBudget, ARequestLargerThanTheBudgetGoesAloneInAnEmptyWindow) {
  SdoBudget b(200);  // floor(200 / 135) = 1 frame a second: a 2-frame request never fits
  EXPECT_EQ(b.frames_allowed(0), 1);
  EXPECT_EQ(b.admit(2, 0), 0);     // alone: admitted
  EXPECT_EQ(b.admit(2, 10), 990);  // not beside another
  EXPECT_EQ(b.admit(2, 1000), 0);
  SdoBudget full(kLimit);
  full.set_streams(1, 200'000, 0);  // the streams alone over the limit
  EXPECT_LT(full.frames_allowed(0), 0);
  EXPECT_EQ(full.admit(2, 0), 0);
  EXPECT_EQ(full.admit(2, 5), 995);
}

TEST(SdoBudget, NoWindowOfASimulatedBatchIsOverTheLimit) {
  // Sixteen units asking for 2-frame exchanges at random, their streams switching at random
  // between none (session over), Raw once a second, Raw at 50 Hz and Raw with Accel; every
  // request and rise retried at its wait. Then every window (end - 1000, end] at 1 ms steps is
  // checked by brute force from the simulation's own record: the streams' bits (each ms at the
  // total in force over it), the admitted frames * 135 bit and 3 frames for each unit that
  // streamed in the window, within 175000 bit.
  constexpr std::size_t kMs = 12'000, kUnits = 16;
  constexpr double kKinds[] = {0, 200, 6815, 8165};
  SdoBudget b(kLimit);
  std::mt19937 rng(7);
  std::vector<double> total_at(kMs, 0.0);  // the stream total over (t, t + 1]
  std::vector<int> frames_at(kMs, 0);
  // per unit: ms (up to t) over which it streamed, for the window's count of streaming units
  std::vector<std::vector<int>> streamed(kUnits, std::vector<int>(kMs + 1, 0));
  std::vector<double> unit(kUnits, 0.0), wanted(kUnits, 0.0);
  std::vector<std::int64_t> next(kUnits, 0), next_rise(kUnits, 0);
  for (std::int64_t t = 0; t < static_cast<std::int64_t>(kMs); ++t) {
    const auto ti = static_cast<std::size_t>(t);
    if (t % 40 == 0) wanted[rng() % kUnits] = kKinds[rng() % 4];  // a rise may have to wait
    for (std::size_t u = 0; u < kUnits; ++u) {
      if (wanted[u] == unit[u] || t < next_rise[u]) continue;
      const auto wait = b.set_streams(static_cast<int>(u), wanted[u], t);
      ASSERT_TRUE(wanted[u] > unit[u] || wait == 0) << "a lowering waited";
      if (wait == 0)
        unit[u] = wanted[u];
      else
        next_rise[u] = t + wait;
    }
    for (std::size_t u = 0; u < kUnits; ++u) {
      total_at[ti] += unit[u];
      streamed[u][ti + 1] = streamed[u][ti] + (unit[u] > 0 ? 1 : 0);
    }
    for (std::size_t u = 0; u < kUnits; ++u) {
      if (t < next[u]) continue;
      const auto wait = b.admit(2, t);
      if (wait == 0) {
        frames_at[ti] += 2;
        next[u] = t + static_cast<std::int64_t>(rng() % 4);  // the answer, then the next request
      } else {
        next[u] = t + wait;
      }
    }
  }
  int admitted = 0;
  for (int f : frames_at) admitted += f;
  // The demand is always above the budget, so every second takes at least the smallest budget
  // (all sixteen with Raw and Accel: 175000 - 16 * 8165 - 6480 = 37880 bit = 280 frames): the
  // budget is used, not only respected.
  EXPECT_GE(admitted, 11 * 280);
  double fullest = 0;
  for (std::size_t end = 1000; end < kMs; ++end) {
    double bits = 0;
    for (std::size_t t = end - 1000; t < end; ++t) bits += total_at[t] / 1000.0;  // (t, t + 1]
    for (std::size_t t = end - 999; t <= end; ++t) bits += frames_at[t] * 135.0;
    for (std::size_t u = 0; u < kUnits; ++u)
      if (streamed[u][end] - streamed[u][end - 1000] > 0) bits += 3 * 135.0;
    fullest = std::max(fullest, bits);
    ASSERT_LE(bits, kLimit + 1e-6) << "window ending at " << end << " ms";
  }
  // Held, and filled: the fullest window is within two requests of the limit.
  EXPECT_GT(fullest, kLimit - 2 * 270);
  std::printf("fullest window %.1f bit, %d frames admitted in 12 s\n", fullest, admitted);
}

}  // namespace
}  // namespace inclino::gateway
