// gateway/sdo_budget: the batch's shared SDO budget, against figures worked by hand (an SDO
// frame is 135 bits: 8-byte standard frame, worst-case stuffing, protocol/bus_load.hpp) and a
// brute-force check of every 1 ms step's window over a simulated batch.
#include "gateway/sdo_budget.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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

TEST(SdoBudget, StreamsTakeTheirShareFirst) {
  SdoBudget b(kLimit);
  // Sixteen units with Raw at 50 Hz and a heartbeat: 16 * 6815 = 109040 bit/s; left 65960 bit/s
  // = 488.6 frames.
  for (int u = 0; u < 16; ++u) b.set_streams(u, 6815, 0);
  EXPECT_EQ(b.frames_allowed(0), 488);
  for (int i = 0; i < 244; ++i) ASSERT_EQ(b.admit(2, 10), 0) << i;
  EXPECT_GT(b.admit(2, 10), 0);
}

TEST(SdoBudget, AStreamCountsUntilItHasLeftTheWindow) {
  SdoBudget b(kLimit);
  for (int u = 0; u < 16; ++u) b.set_streams(u, 6815, 0);
  for (int u = 0; u < 16; ++u) b.set_streams(u, 0, 500);  // every session over at t = 500
  EXPECT_EQ(b.frames_allowed(600), 488);                  // the window (-400, 600] saw the streams
  EXPECT_EQ(b.frames_allowed(1499), 488);                 // (499, 1499] still holds t = 499
  EXPECT_EQ(b.frames_allowed(1500), 1296);                // (500, 1500]: none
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
  // 109040 bit/s beside 1200 frames (162000 bit) is over 175000: the rise waits until the
  // frames of t = 0 have left, and nothing changes meanwhile.
  EXPECT_EQ(b.set_streams(1, 109'040, 100), 900);
  EXPECT_EQ(b.frames_allowed(100), 1296);
  EXPECT_EQ(b.set_streams(1, 109'040, 1000), 0);
  EXPECT_EQ(b.frames_allowed(1000), 488);
  // Lowering never waits.
  ASSERT_EQ(b.admit(488, 1000), 0);
  EXPECT_EQ(b.set_streams(1, 200, 1001), 0);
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
  // Sixteen units asking for 2-frame exchanges at random, Raw streams switching between 50 Hz
  // and once a second; every request retried at its wait. Then every window (t - 1000, t] at
  // 1 ms steps is checked by brute force: streams (the largest total in force in it) plus the
  // admitted frames * 135 bit within 175000 bit.
  SdoBudget b(kLimit);
  std::mt19937 rng(7);
  std::vector<double> total_at(12'000, 0.0);  // stream total in force at each ms
  std::vector<int> frames_at(12'000, 0);
  std::vector<double> unit(16, 0.0), wanted(16, 0.0);
  std::vector<std::int64_t> next(16, 0), next_rise(16, 0);
  for (std::int64_t t = 0; t < 12'000; ++t) {
    if (t % 70 == 0) {  // a unit switches its Raw stream (a rise may have to wait)
      const auto u = static_cast<std::size_t>(rng() % 16);
      wanted[u] = wanted[u] > 1000 ? 200 : 6815;
    }
    for (std::size_t u = 0; u < 16; ++u) {
      if (wanted[u] == unit[u] || t < next_rise[u]) continue;
      const auto wait = b.set_streams(static_cast<int>(u), wanted[u], t);
      if (wait == 0)
        unit[u] = wanted[u];
      else
        next_rise[u] = t + wait;
    }
    double total = 0;
    for (double v : unit) total += v;
    total_at[static_cast<std::size_t>(t)] = total;
    for (std::size_t u = 0; u < 16; ++u) {
      if (t < next[u]) continue;
      const auto wait = b.admit(2, t);
      if (wait == 0) {
        frames_at[static_cast<std::size_t>(t)] += 2;
        next[u] = t + static_cast<std::int64_t>(rng() % 4);  // the answer, then the next request
      } else {
        next[u] = t + wait;
      }
    }
  }
  int admitted = 0;
  for (int f : frames_at) admitted += f;
  // The demand is always above the budget, so every second takes at least the smallest budget
  // (488 frames, all sixteen streams at 50 Hz): the budget is used, not only respected.
  EXPECT_GE(admitted, 11 * 488);
  for (std::size_t end = 999; end < total_at.size(); ++end) {
    double streams = 0;
    int frames = 0;
    for (std::size_t t = end - 999; t <= end; ++t) {
      streams = std::max(streams, total_at[t]);
      frames += frames_at[t];
    }
    ASSERT_LE(streams + frames * 135.0, kLimit) << "window ending at " << end << " ms";
  }
}

}  // namespace
}  // namespace inclino::gateway
