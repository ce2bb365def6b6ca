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

#include "calib/all_finite.hpp"

namespace {

using inclino::calib::fast_atan2;
using inclino::calib::fast_atan2x2;
namespace lanes = inclino::calib::lanes;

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

// fast_atan2x2, two lanes at once (the pipeline's pitch and roll): each lane against atan2l with
// the same bound, the two lanes fed different angles (a lane must not read the other's state:
// reduction, swap and sign differ between the lanes on most pairs).
TEST(FastAtan2x2, EachLaneWithinTheBoundOnADenseSweep) {
  double worst = 0.0;
  constexpr int kSteps = 1 << 20;
  for (int k = 0; k < kSteps; ++k) {
    const double t0 = -std::numbers::pi + 2 * std::numbers::pi * (k + 0.5) / kSteps;
    const double t1 =
        -std::numbers::pi +
        2 * std::numbers::pi * ((static_cast<std::int64_t>(k) * 7919) % kSteps + 0.25) / kSteps;
    const double m0 = k % 3 == 0 ? 1e-300 : 1.0 + 0.1 * (k % 5), m1 = k % 5 == 0 ? 1e300 : 0.7;
    const double x0 = m0 * std::cos(t0), y0 = m0 * std::sin(t0);
    const double x1 = m1 * std::cos(t1), y1 = m1 * std::sin(t1);
    const lanes::V2 got = fast_atan2x2(lanes::make(y0, y1), lanes::make(x0, x1));
    const long double ref0 = std::atan2(static_cast<long double>(y0), static_cast<long double>(x0));
    const long double ref1 = std::atan2(static_cast<long double>(y1), static_cast<long double>(x1));
    worst = std::max({worst, static_cast<double>(std::fabs(lanes::lane0(got) - ref0)),
                      static_cast<double>(std::fabs(lanes::lane1(got) - ref1))});
  }
  EXPECT_LE(worst, kBoundRad);
  RecordProperty("worst_exact_rad", std::to_string(worst));
}

TEST(FastAtan2x2, AroundTheReductionPointsInEitherLane) {
  double worst = 0.0;
  for (const double ratio : {0.41421356237309503, 1.0}) {
    double lo = ratio;
    for (int i = 0; i < 300; ++i) lo = std::nextafter(lo, 0.0);
    for (int i = 0; i < 600; ++i, lo = std::nextafter(lo, 2.0))
      for (double sx : {1.0, -1.0})
        for (double sy : {1.0, -1.0}) {
          // lane 0 (sy lo, sx), lane 1 (sx, sy lo): one below 45 deg, the other above.
          const lanes::V2 got = fast_atan2x2(lanes::make(sy * lo, sx), lanes::make(sx, sy * lo));
          const long double ref0 = std::atan2(static_cast<long double>(sy * lo), sx);
          const long double ref1 = std::atan2(static_cast<long double>(sx), sy * lo);
          worst = std::max({worst, static_cast<double>(std::fabs(lanes::lane0(got) - ref0)),
                            static_cast<double>(std::fabs(lanes::lane1(got) - ref1))});
        }
  }
  EXPECT_LE(worst, kBoundRad);
  // By hand: 45 deg is pi/4, 135 deg 3 pi/4 (the double nearest), -90 deg from a tiny x.
  const lanes::V2 v = fast_atan2x2(lanes::make(1.0, 2.0), lanes::make(1.0, -2.0));
  EXPECT_EQ(lanes::lane0(v), std::numbers::pi / 4);
  EXPECT_EQ(lanes::lane1(v), 2.356194490192345);
}

TEST(FastAtan2x2, SpecialInputsInOneLaneGiveLibmsResultsAndLeaveTheOtherLane) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double specials[] = {0.0, -0.0, inf, -inf, nan, 1e305, -1e305, 3e-320, 1.0, -1.0};
  for (double y : specials)
    for (double x : specials)
      for (int lane = 0; lane < 2; ++lane) {
        // The other lane an ordinary angle (0.6, -0.8): 143.13 deg.
        const lanes::V2 got = lane == 0 ? fast_atan2x2(lanes::make(y, 0.6), lanes::make(x, -0.8))
                                        : fast_atan2x2(lanes::make(0.6, y), lanes::make(-0.8, x));
        const double special = lane == 0 ? lanes::lane0(got) : lanes::lane1(got);
        const double other = lane == 0 ? lanes::lane1(got) : lanes::lane0(got);
        const double want = std::atan2(y, x);
        if (std::isnan(want)) {
          EXPECT_TRUE(std::isnan(special)) << y << ", " << x;
        } else if (std::fabs(x) > 0x1p1000 || std::fabs(y) > 0x1p1000 || x == 0.0 || y == 0.0) {
          EXPECT_EQ(bits(special), bits(want)) << y << ", " << x;
        } else {
          EXPECT_LE(exact_err(y, x), kBoundRad) << y << ", " << x;
          EXPECT_LE(std::fabs(special - want), kVsLibmRad) << y << ", " << x;
        }
        EXPECT_LE(std::fabs(other - std::atan2(0.6, -0.8)), kVsLibmRad) << y << ", " << x;
      }
}

}  // namespace

// calib/lanes2.hpp's lane helpers and calib/all_finite.hpp against the scalar
// definitions they stand for: mask_bits (bit i = the condition in lane i), store_lanes (two
// scalar stores), trunc_int16x2 (static_cast<std::int32_t> of each lane, its low 16 bits), and
// all_finite (std::isfinite of every component).

namespace inclino::calib {
namespace {

TEST(CalibLanes, MaskBitsAreTheLanesConditions) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double v[] = {-1.0, 0.0, -0.0, 2.5, nan, 1e300};
  for (const double a : v)
    for (const double b : v) {
      const lanes::V2 x = lanes::make(a, b), zero = lanes::splat(0.0);
      const unsigned want = (a < 0.0 ? 1u : 0u) | (b < 0.0 ? 2u : 0u);
      EXPECT_EQ(lanes::mask_bits(x < zero), want) << a << ", " << b;
      const unsigned want_ge = (a >= 0.0 ? 1u : 0u) | (b >= 0.0 ? 2u : 0u);
      EXPECT_EQ(lanes::mask_bits(x >= zero), want_ge) << a << ", " << b;
    }
}

TEST(CalibLanes, StoreLanesWritesEachLaneWhereItIsTold) {
  double p = 0, r = 0, untouched = 7;
  lanes::store_lanes(&p, &r, lanes::make(-1.25, 3.5));
  EXPECT_EQ(p, -1.25);
  EXPECT_EQ(r, 3.5);
  EXPECT_EQ(untouched, 7);
}

// broadcast0/1 copy one lane's bits to both (NaN payloads, -0 and denormals included): the bit
// patterns of each lane compared with the input's.
TEST(CalibLanes, BroadcastCopiesOneLanesBitsToBoth) {
  const auto bits_of = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  const double v[] = {-1.25,
                      0.0,
                      -0.0,
                      3.5e-310,
                      std::bit_cast<double>(0x7ff4000000000123ull),
                      std::bit_cast<double>(0xfff8000000000000ull),
                      -1e308};
  for (const double a : v)
    for (const double b : v) {
      const lanes::V2 x = lanes::make(a, b);
      double lo[2], hi[2];
      lanes::store(lo, lanes::broadcast0(x));
      lanes::store(hi, lanes::broadcast1(x));
      EXPECT_EQ(bits_of(lo[0]), bits_of(a));
      EXPECT_EQ(bits_of(lo[1]), bits_of(a));
      EXPECT_EQ(bits_of(hi[0]), bits_of(b));
      EXPECT_EQ(bits_of(hi[1]), bits_of(b));
    }
}

TEST(CalibLanes, TruncInt16x2IsTheCastOfEachLane) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-32767.9, 32767.9);
  for (int i = 0; i < 200000; ++i) {
    double a = U(rng), b = U(rng);
    if (i % 4 == 1) a = std::round(a) + ((rng() & 1) ? 0.5 : -0.5);  // halves truncate too
    if (i % 4 == 2) b = std::nextafter(std::round(b), 0.0);          // just inside an integer
    if (i % 97 == 0) a = -0.0;
    const auto want = static_cast<std::uint32_t>(
        static_cast<std::uint16_t>(static_cast<std::int32_t>(a)) |
        static_cast<std::uint32_t>(static_cast<std::uint16_t>(static_cast<std::int32_t>(b))) << 16);
    ASSERT_EQ(lanes::trunc_int16x2(lanes::make(a, b)), want) << a << ", " << b;
  }
}

TEST(CalibAllFinite, IsStdIsfiniteOfEveryComponent) {
  const double inf = std::numeric_limits<double>::infinity();
  const double v[] = {0.0,
                      -0.0,
                      1.0,
                      -3.5e307,
                      std::numeric_limits<double>::max(),
                      std::numeric_limits<double>::denorm_min(),
                      inf,
                      -inf,
                      std::numeric_limits<double>::quiet_NaN(),
                      -std::numeric_limits<double>::quiet_NaN()};
  int finite = 0, not_finite = 0;
  for (const double x : v)
    for (const double y : v)
      for (const double z : v) {
        const bool want = std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
        ASSERT_EQ(all_finite(Eigen::Vector3d(x, y, z)), want) << x << ", " << y << ", " << z;
        (want ? finite : not_finite)++;
      }
  EXPECT_EQ(finite, 6 * 6 * 6);
  EXPECT_EQ(not_finite, 1000 - 216);
}

}  // namespace
}  // namespace inclino::calib
