// calib::fast_atan2 against long double atan2l (the exact angle to ~1e-19 rad) and std::atan2:
// the 1e-15 rad bound of calib/fast_atan2.hpp on dense sweeps of the angle and of the ratio, and
// libm's own results (bit for bit) for zeros, infinities, NaN and huge inputs.
#include "calib/fast_atan2.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>

namespace {

using inclino::calib::fast_atan2;

constexpr double kBoundRad = 1e-15;     // against the exact angle (header derivation)
constexpr double kVsLibmRad = 1.5e-15;  // against std::atan2 (1 ulp of its own)
constexpr double kVsLibmDeg = 1.2e-13;  // the same in degrees, each side times 180 / pi
constexpr double kDeg = 180.0 / std::numbers::pi;

double exact_err(double y, double x) {
  const long double ref = std::atan2(static_cast<long double>(y), static_cast<long double>(x));
  return static_cast<double>(std::fabs(static_cast<long double>(fast_atan2(y, x)) - ref));
}

std::uint64_t bits(double v) {
  return std::bit_cast<std::uint64_t>(v);
}

TEST(FastAtan2, WithinTheBoundOnADenseSweepOfTheCircle) {
  // 2^21 angles over the whole circle, each at magnitudes from 1e-300 to 1e300.
  double worst = 0.0, worst_libm = 0.0, worst_deg = 0.0;
  constexpr int kSteps = 1 << 21;
  for (int k = 0; k < kSteps; ++k) {
    const double t = -std::numbers::pi + 2 * std::numbers::pi * (k + 0.5) / kSteps;
    const double m = k % 7 == 0 ? 1e-300 : (k % 7 == 1 ? 1e300 : 1.0 + 0.1 * (k % 5));
    const double x = m * std::cos(t), y = m * std::sin(t);
    const double got = fast_atan2(y, x), libm = std::atan2(y, x);
    worst = std::max(worst, exact_err(y, x));
    worst_libm = std::max(worst_libm, std::fabs(got - libm));
    worst_deg = std::max(worst_deg, std::fabs(got * kDeg - libm * kDeg));
  }
  EXPECT_LE(worst, kBoundRad);
  EXPECT_LE(worst_libm, kVsLibmRad);
  EXPECT_LE(worst_deg, kVsLibmDeg);
  RecordProperty("worst_exact_rad", std::to_string(worst));
}

TEST(FastAtan2, WithinTheBoundForRandomRatiosAndAroundTheReductionPoints) {
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> mant(0.5, 1.0);
  std::uniform_int_distribution<int> expo(-40, 40);
  double worst = 0.0;
  for (int k = 0; k < 2'000'000; ++k) {
    const double x = std::ldexp(mant(rng), expo(rng)) * (k & 1 ? -1 : 1);
    const double y = std::ldexp(mant(rng), expo(rng)) * (k & 2 ? -1 : 1);
    worst = std::max({worst, exact_err(y, x), exact_err(x, y)});
  }
  // lo / hi near tan(pi/8) (the reduction switch) and 1 (45 deg), a few hundred ulp either side.
  for (const double ratio : {0.41421356237309503, 1.0}) {
    double lo = ratio;
    for (int i = 0; i < 300; ++i) lo = std::nextafter(lo, 0.0);
    for (int i = 0; i < 600; ++i, lo = std::nextafter(lo, 2.0))
      for (double sx : {1.0, -1.0})
        for (double sy : {1.0, -1.0})
          worst = std::max({worst, exact_err(sy * lo, sx), exact_err(sx, sy * lo)});
  }
  EXPECT_LE(worst, kBoundRad);
}

TEST(FastAtan2, NearTheAxesAndNinetyDegrees) {
  // A tiny y (pitch near 0), a tiny x (near +-90 deg), subnormals, down to the smallest double.
  double worst = 0.0;
  for (double tiny = 1e-3; tiny > 0.0; tiny *= 0.37)
    for (double sx : {1.0, -1.0})
      for (double sy : {1.0, -1.0})
        worst = std::max({worst, exact_err(sy * tiny, sx), exact_err(sy, sx * tiny)});
  const double denorm = std::numeric_limits<double>::denorm_min();
  for (double s : {1.0, -1.0})
    worst = std::max({worst, exact_err(s * denorm, 1.0), exact_err(1.0, s * denorm),
                      exact_err(s * denorm, denorm), exact_err(s * 0x1p1000, 0x1p1000)});
  EXPECT_LE(worst, kBoundRad);
  // Exact by hand: 45 deg is pi/4 (r = 0 after the reduction); +-90 deg from a tiny x reads
  // pi/2 - (r + ...) with r below half an ulp of pi/2: pi/2 itself.
  EXPECT_EQ(fast_atan2(1.0, 1.0), std::numbers::pi / 4);
  EXPECT_EQ(fast_atan2(-2.5, 2.5), -std::numbers::pi / 4);
  EXPECT_EQ(fast_atan2(1.0, 1e-300), std::numbers::pi / 2);
  EXPECT_EQ(fast_atan2(-1.0, -1e-300), -std::numbers::pi / 2);
}

TEST(FastAtan2, SpecialInputsGiveLibmsResultsBitForBit) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double specials[] = {0.0,
                             -0.0,
                             1.0,
                             -1.0,
                             inf,
                             -inf,
                             nan,
                             -nan,
                             1e305,
                             -1e305,
                             std::numeric_limits<double>::max(),
                             3e-320};
  for (double y : specials)
    for (double x : specials) {
      const double got = fast_atan2(y, x), want = std::atan2(y, x);
      if (std::isnan(want)) {
        EXPECT_TRUE(std::isnan(got)) << y << ", " << x;
      } else if (std::fabs(x) > 0x1p1000 || std::fabs(y) > 0x1p1000 || x == 0.0 || y == 0.0 ||
                 std::isinf(x) || std::isinf(y)) {
        EXPECT_EQ(bits(got), bits(want)) << y << ", " << x << ": " << got << " vs " << want;
      } else {
        EXPECT_LE(exact_err(y, x), kBoundRad) << y << ", " << x;
      }
    }
  // By hand (C11 Annex F atan2): signed zeros and the axes.
  EXPECT_EQ(bits(fast_atan2(-0.0, 1.0)), bits(-0.0));
  EXPECT_EQ(bits(fast_atan2(0.0, 1.0)), bits(0.0));
  EXPECT_EQ(fast_atan2(0.0, -1.0), std::numbers::pi);
  EXPECT_EQ(fast_atan2(-0.0, -1.0), -std::numbers::pi);
  EXPECT_EQ(fast_atan2(1.0, 0.0), std::numbers::pi / 2);
  EXPECT_EQ(fast_atan2(-1.0, -0.0), -std::numbers::pi / 2);
  EXPECT_TRUE(std::isnan(fast_atan2(nan, 1.0)));
  EXPECT_TRUE(std::isnan(fast_atan2(1.0, nan)));
}

}  // namespace
