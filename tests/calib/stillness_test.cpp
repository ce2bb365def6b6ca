#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <numbers>
#include <random>

#include "calib/exact_threshold.hpp"
#include "calib/stillness.hpp"
#include "sim/random.hpp"

namespace inclino::calib {
namespace {

// A still part with white noise of `sigma_mg` per axis around `g`.
Eigen::Vector3d noisy(const Eigen::Vector3d& g, double sigma_mg, std::uint64_t i) {
  return g + sigma_mg * 1e-3 *
                 Eigen::Vector3d(sim::gaussian(1, 1, i), sim::gaussian(1, 2, i),
                                 sim::gaussian(1, 3, i));
}

// Time in s until still() first becomes true at `rate_hz`, or -1.
double time_to_still(StillnessDetector& d, double rate_hz, double max_s, double sigma_mg = 1.56) {
  const double dt = 1.0 / rate_hz;
  for (std::uint64_t i = 0; i * dt < max_s; ++i) {
    d.update(noisy({0, 0, 1}, sigma_mg, i), dt);
    if (d.still()) return static_cast<double>(i) * dt;
  }
  return -1.0;
}

TEST(CalibStillness, BecomesStillAfterMinStillTimeWhateverTheRate) {
  for (double rate : {50.0, 100.0, 400.0}) {
    StillnessDetector d;  // min_still_s = 2
    const double t = time_to_still(d, rate, 10.0);
    EXPECT_GE(t, 2.0) << rate;
    EXPECT_LT(t, 2.3) << rate;  // quiet is reached within the first samples
    EXPECT_NEAR(d.dispersion_mg(), std::sqrt(3.0) * 1.56, 1.2);
    EXPECT_TRUE(d.mean_g().isApprox(Eigen::Vector3d(0, 0, 1), 1e-3));
  }
  StillnessConfig c;
  c.min_still_s = 0.5;
  StillnessDetector quick(c);
  EXPECT_NEAR(time_to_still(quick, 100.0, 5.0), 0.5, 0.1);
}

TEST(CalibStillness, MotionEndsStillnessAtOnce) {
  StillnessDetector d;
  ASSERT_GT(time_to_still(d, 100.0, 5.0), 0.0);
  // A knock: 200 mg for 50 ms.
  int samples_still = 0;
  for (int i = 0; i < 5; ++i) {
    d.update({0.2, 0.0, 1.0}, 0.01);
    samples_still += d.still();
  }
  EXPECT_FALSE(d.still());
  EXPECT_LT(samples_still, 3);
  EXPECT_EQ(d.quiet_s(), 0.0);
}

TEST(CalibStillness, SlowRotationIsNotStill) {
  // 0.5 deg/s: the dispersion stays quiet (lag of the mean about 4 mg) but the mean drifts.
  StillnessDetector d;
  const double rate_deg_s = 0.5;
  bool ever_still = false;
  for (int i = 0; i < 2000; ++i) {
    const double a = rate_deg_s * i * 0.01 * std::numbers::pi / 180.0;
    d.update(noisy({-std::sin(a), 0.0, std::cos(a)}, 1.56, static_cast<std::uint64_t>(i)), 0.01);
    ever_still |= d.still();
  }
  EXPECT_FALSE(ever_still);
}

TEST(CalibStillness, HysteresisHoldsStateInsideTheBand) {
  StillnessConfig c;
  c.still_mg = 8;
  c.motion_mg = 16;
  StillnessDetector d(c);
  ASSERT_GT(time_to_still(d, 100.0, 5.0), 0.0);
  // Noise of 7 mg per axis is about 12 mg of dispersion: between the thresholds.
  for (std::uint64_t i = 1000; i < 1600; ++i) d.update(noisy({0, 0, 1}, 7.0, i), 0.01);
  EXPECT_GT(d.dispersion_mg(), 8.0);
  EXPECT_LT(d.dispersion_mg(), 16.0);
  EXPECT_TRUE(d.still());
  // From motion, the same band does not make it still.
  StillnessDetector e(c);
  for (std::uint64_t i = 0; i < 20; ++i) e.update({0.3 * (i % 2), 0, 1}, 0.01);
  for (std::uint64_t i = 1000; i < 1600; ++i) e.update(noisy({0, 0, 1}, 7.0, i), 0.01);
  EXPECT_FALSE(e.still());
}

// Time in s after a step from (0, 0, 1) g to `to` until the quiet period begins (quiet_s > 0).
double time_to_quiet_after_step(StillnessDetector& d, const Eigen::Vector3d& to) {
  for (std::uint64_t i = 0; i < 300; ++i) d.update(noisy({0, 0, 1}, 1.56, i), 0.01);
  for (std::uint64_t i = 0; i < 1000; ++i) {
    d.update(noisy(to, 1.56, 1000 + i), 0.01);
    if (d.quiet_s() > 0.0) return static_cast<double>(i) * 0.01;
  }
  return -1.0;
}

TEST(CalibStillness, JumpRestartForgetsAFaceChangeAtOnce) {
  // Without it, the dispersion after a step of D decays as D^2 exp(-t/tau) (mean lag D e^-t/tau
  // feeding the variance): below 8 mg after tau ln(D^2 / (8 mg)^2) = 0.25 ln(4 / 6.4e-5) = 2.76 s
  // for a 2 g step. With it the variance restarts at motion_mg^2 and needs
  // tau ln((16^2 - 7.3) / (8^2 - 7.3)) = 0.25 ln(4.39) = 0.37 s (7.3 mg^2: noise, 3 x 1.56^2).
  StillnessDetector plain;
  EXPECT_NEAR(time_to_quiet_after_step(plain, {0, 0, -1}), 2.76, 0.1);
  StillnessConfig c;
  c.jump_mg = 25.0;
  StillnessDetector jump(c);
  EXPECT_NEAR(time_to_quiet_after_step(jump, {0, 0, -1}), 0.37, 0.05);
  StillnessDetector jump90(c);
  EXPECT_NEAR(time_to_quiet_after_step(jump90, {1, 0, 0}), 0.37, 0.05);
  EXPECT_FALSE(jump.still());  // still only after min_still_s more
}

TEST(CalibStillness, WithJumpRestartMotionStaysMotion) {
  StillnessConfig c;
  c.jump_mg = 25.0;
  // A rotation at 45 deg/s (mean lag omega tau = 196 mg) for 20 s, starting from still: the
  // deviation from the mean grows by 7.9 mg per sample and passes 25 mg on the 4th sample.
  StillnessDetector d(c);
  ASSERT_GT(time_to_still(d, 100.0, 5.0), 0.0);
  double quiet_max = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double a = 0.45 * i * std::numbers::pi / 180.0;
    d.update(noisy({-std::sin(a), 0.0, std::cos(a)}, 1.56, static_cast<std::uint64_t>(i)), 0.01);
    if (i < 4) continue;
    EXPECT_FALSE(d.still()) << i;
    quiet_max = std::max(quiet_max, d.quiet_s());
  }
  EXPECT_EQ(quiet_max, 0.0);
  // The slow rotation of SlowRotationIsNotStill (below the jump) is still refused by the drift.
  StillnessDetector s(c);
  bool ever_still = false;
  for (int i = 0; i < 2000; ++i) {
    const double a = 0.5 * i * 0.01 * std::numbers::pi / 180.0;
    s.update(noisy({-std::sin(a), 0.0, std::cos(a)}, 1.56, static_cast<std::uint64_t>(i)), 0.01);
    ever_still |= s.still();
  }
  EXPECT_FALSE(ever_still);
  // A knock of 200 mg ends stillness on its first sample.
  StillnessDetector k(c);
  ASSERT_GT(time_to_still(k, 100.0, 5.0), 0.0);
  k.update({0.2, 0.0, 1.0}, 0.01);
  EXPECT_FALSE(k.still());
  EXPECT_EQ(k.quiet_s(), 0.0);
}

TEST(CalibStillness, DispersionFollowsTheEquationsWhenTheStepChanges) {
  // The header's filter written out: alpha = 1 - exp(-dt / tau), v += alpha (|a - m|^2 - v),
  // m += alpha (a - m); the steps change between 10, 20 and 5 ms and back (a late sample, a
  // burst), so an alpha kept from the last step would show.
  StillnessConfig c;
  c.time_constant_s = 0.2;
  StillnessDetector d(c);
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  double v = 0;
  const double steps_s[] = {0.01, 0.01, 0.02, 0.01, 0.005, 0.005, 0.01, 0.02, 0.02, 0.01};
  for (std::uint64_t i = 0; i < 200; ++i) {
    const double dt = steps_s[i % std::size(steps_s)];
    const Eigen::Vector3d a = noisy({0.1, -0.2, 0.97}, 5.0, i);
    d.update(a, dt);
    if (i == 0) {
      m = a;  // the first reading primes the mean
    } else {
      const double alpha = 1.0 - std::exp(-dt / c.time_constant_s);
      v += alpha * ((a - m).squaredNorm() - v);
      m += alpha * (a - m);
    }
    ASSERT_NEAR(d.dispersion_mg(), 1000.0 * std::sqrt(v), 1e-9) << i;
    ASSERT_LT((d.mean_g() - m).norm(), 1e-12) << i;
  }
}

TEST(CalibStillness, BadInputCountsAsMotionAndResetForgets) {
  StillnessDetector d;
  ASSERT_GT(time_to_still(d, 100.0, 5.0), 0.0);
  d.update({NAN, 0, 1}, 0.01);
  EXPECT_FALSE(d.still());
  ASSERT_GT(time_to_still(d, 100.0, 5.0), 0.0);
  d.update({0, 0, 1}, 0.0);
  EXPECT_FALSE(d.still());
  d.reset();
  EXPECT_FALSE(d.still());
  EXPECT_EQ(d.dispersion_mg(), 0.0);
}

// The detector as the equations of calib/stillness.cpp state it, with the square roots: the
// dispersion 1000 sqrt(v) and the drift 1000 |m - anchor| compared with the thresholds in mg.
struct SqrtReference {
  StillnessConfig c;
  bool primed = false, still = false;
  Eigen::Vector3d m = Eigen::Vector3d::Zero(), anchor = Eigen::Vector3d::Zero();
  double v = 0, quiet_s = 0;
  void restart() {
    quiet_s = 0;
    anchor = m;
  }
  void update(const Eigen::Vector3d& a, double dt) {
    if (!a.allFinite() || !(dt > 0) || !std::isfinite(dt)) {
      still = false;
      restart();
      return;
    }
    if (!primed) {
      primed = true;
      m = a;
      v = 0;
      restart();
      return;
    }
    if (c.jump_mg > 0 && 1000.0 * std::sqrt((a - m).squaredNorm()) > c.jump_mg) {
      m = a;
      v = 1e-6 * c.motion_mg * c.motion_mg;
      still = false;
      restart();
      return;
    }
    const double alpha = 1.0 - std::exp(-dt / c.time_constant_s);
    v += alpha * ((a - m).squaredNorm() - v);
    m += alpha * (a - m);
    const double disp = 1000.0 * std::sqrt(v),
                 drift = 1000.0 * std::sqrt((m - anchor).squaredNorm());
    if (disp > c.motion_mg) {
      still = false;
      restart();
    } else if (disp < c.still_mg && drift < c.still_mg) {
      quiet_s += dt;
      if (quiet_s >= c.min_still_s) still = true;
    } else if (!still || drift >= c.motion_mg) {
      still = false;
      restart();
    }
  }
};

// Configuration k of a family: time constant tau0 + k dtau, still level still0 + k dstill, motion
// at `ratio` times it, k min_step of quiet before still, and a jump threshold on odd k.
StillnessConfig family(int k, double tau0, double dtau, double still0, double dstill, double ratio,
                       double min_step, double jump_mg) {
  StillnessConfig c;
  c.time_constant_s = tau0 + dtau * k;
  c.still_mg = still0 + dstill * k;
  c.motion_mg = ratio * c.still_mg;
  c.min_still_s = min_step * k;
  c.jump_mg = (k % 2 == 1) ? jump_mg : 0.0;
  return c;
}

// Feeds a detector (through `update`) and the square-root reference the same samples, for each
// of `configs` configurations of the family: noise levels that cross both thresholds, slow
// drifts, a jump every jump_every samples, bad samples (bad(i, a)), dt from dt_of(i); every
// sample's still(), quiet time (a sum of the same dt in the same order) and dispersion equal.
// Counts the still samples and the state changes, to show both states were exercised.
template <class Family, class Update, class Bad, class Dt>
void against_reference(std::uint64_t seed, int configs, Family config_of, int samples,
                       int jump_every, Update update, Bad bad, Dt dt_of, int& still_samples,
                       int& changes) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < configs; ++k) {
    SCOPED_TRACE(k);
    const StillnessConfig c = config_of(k);
    StillnessDetector d(c);
    SqrtReference ref{c};
    Eigen::Vector3d g(0, 0, 1);
    double noise_g = 0;
    bool was_still = false;
    for (int i = 0; i < samples; ++i) {
      if (i % 64 == 0) noise_g = 1e-3 * c.motion_mg * 1.5 * std::fabs(u(rng));
      g += Eigen::Vector3d(u(rng), u(rng), u(rng)) * 2e-5;
      if (i % jump_every == 0) g = Eigen::Vector3d(u(rng), u(rng), u(rng));
      Eigen::Vector3d a = g + noise_g * Eigen::Vector3d(u(rng), u(rng), u(rng));
      bad(i, a);
      const double dt = dt_of(i);
      update(d, a, dt);
      ref.update(a, dt);
      ASSERT_EQ(d.still(), ref.still) << i;
      ASSERT_EQ(d.quiet_s(), ref.quiet_s) << i;
      ASSERT_EQ(d.dispersion_mg(), 1000.0 * std::sqrt(ref.v)) << i;
      still_samples += d.still() ? 1 : 0;
      changes += d.still() != was_still ? 1 : 0;
      was_still = d.still();
    }
  }
}

// The square-free decisions against the reference, six configurations, with NaN
// samples and zero dt.
TEST(CalibStillness, DecisionsOnSquaresAreThoseOfTheSquareRoots) {
  int still_samples = 0, changes = 0;
  against_reference(
      2026, 6, [](int k) { return family(k, 0.05, 0.07, 4.0, 2.0, 2.0, 0.05, 100.0); }, 60000, 3001,
      [](StillnessDetector& d, const Eigen::Vector3d& a, double dt) { d.update(a, dt); },
      [](int i, Eigen::Vector3d& a) {
        if (i % 7919 == 11) a(2) = NAN;
      },
      [](int i) { return (i % 331 == 0) ? 0.0 : (i % 17 == 0 ? 0.013 : 0.01); }, still_samples,
      changes);
  // The input exercised both states and the transitions, not one side only.
  EXPECT_GT(still_samples, 10000);
  EXPECT_GT(changes, 100);
}

// update_valid_dt (the pipeline's call, no test of dt) against the same reference for the dt a
// caller may give it (finite, > 0: the ODR's, a changed one, the pipeline's 1e-6 floor).
TEST(CalibStillness, UpdateWithValidDtIsTheReferenceForPositiveDt) {
  int still_samples = 0, changes = 0;
  against_reference(
      2027, 4, [](int k) { return family(k, 0.1, 0.1, 5.0, 3.0, 1.8, 0.1, 120.0); }, 40000, 2503,
      [](StillnessDetector& d, const Eigen::Vector3d& a, double dt) { d.update_valid_dt(a, dt); },
      [](int i, Eigen::Vector3d& a) {
        if (i % 6007 == 11) a(0) = INFINITY;
      },
      [](int i) { return (i % 331 == 0) ? 1e-6 : (i % 17 == 0 ? 0.013 : 0.01); }, still_samples,
      changes);
  EXPECT_GT(still_samples, 5000);
  EXPECT_GT(changes, 50);
}

// least_true (calib/exact_threshold.hpp), which gives the detector its thresholds on the squares:
// each comparison of f(v) = 1000 sqrt(v) against the comparison itself at the threshold, its
// neighbour doubles and random v of every magnitude, and two thresholds worked out by hand.
double f_mg(double v) {
  return 1000.0 * std::sqrt(v);
}

// v near t (its neighbours), then random doubles of every exponent, +0, +inf and NaN.
template <class Check>
void for_test_values(double t, Check check) {
  if (!std::isnan(t)) {
    double v = t;
    for (int i = 0; i < 4; ++i) v = std::nextafter(v, 0.0);
    for (int i = 0; i < 9; ++i, v = std::nextafter(v, INFINITY)) check(v);
  }
  std::mt19937_64 rng(1217);
  std::uniform_real_distribution<double> mant(1.0, 2.0);
  std::uniform_int_distribution<int> expo(-1074, 1023);
  for (int i = 0; i < 200000; ++i) check(std::ldexp(mant(rng), expo(rng)));
  std::uniform_real_distribution<double> near(0.5, 2.0);  // around the thresholds' squares
  for (int i = 0; i < 200000; ++i) check(near(rng) * (std::isnan(t) || t == 0 ? 1.0 : t));
  check(0.0);
  check(-0.0);
  check(std::numeric_limits<double>::infinity());
  check(std::numeric_limits<double>::quiet_NaN());
}

TEST(CalibStillnessThreshold, GreaterThanIsTheSquareComparedWithTheThreshold) {
  for (const double m : {10.0, 20.0, 16.0, 8.0, 0.3, 1e-9, 12345.678}) {
    const double t = least_true([m](double v) { return f_mg(v) > m; });
    for_test_values(t, [&](double v) { ASSERT_EQ(f_mg(v) > m, v >= t) << m << " " << v; });
  }
}

TEST(CalibStillnessThreshold, LessThanAndAtLeastAreTheSquareComparedWithTheThreshold) {
  for (const double m : {10.0, 20.0, 8.0, 16.0, 0.0, -1.0}) {
    const double below = least_true([m](double v) { return !(f_mg(v) < m); });
    const double from = least_true([m](double v) { return f_mg(v) >= m; });
    for_test_values(below, [&](double v) { ASSERT_EQ(f_mg(v) < m, v < below) << m << " " << v; });
    for_test_values(from, [&](double v) { ASSERT_EQ(f_mg(v) >= m, v >= from) << m << " " << v; });
  }
}

TEST(CalibStillnessThreshold, ThresholdsAreTheSquaresWorkedOutByHand) {
  // 1000 sqrt(v) > 10 first for v just above 1e-4: sqrt(1e-4) = 0.01 (1e-4 as a double is
  // 1e-4 (1 - 4.8e-17), its root rounds to the double 0.01, times 1000 rounds to 10, not > 10);
  // the threshold is within a few ulps of 1e-4, and f there is 10 + one ulp of 10.
  const double t10 = least_true([](double v) { return f_mg(v) > 10.0; });
  EXPECT_NEAR(t10, 1e-4, 1e-4 * 1e-15);
  EXPECT_EQ(f_mg(t10), std::nextafter(10.0, 20.0));
  EXPECT_EQ(f_mg(std::nextafter(t10, 0.0)), 10.0);
  // sqrt(v) >= 0.3 from v within an ulp or two of 0.09.
  const double t03 = least_true([](double v) { return std::sqrt(v) >= 0.3; });
  EXPECT_NEAR(t03, 0.09, 0.09 * 1e-15);
  EXPECT_EQ(std::sqrt(t03), 0.3);
  EXPECT_LT(std::sqrt(std::nextafter(t03, 0.0)), 0.3);
  // Always true: +0; never true: NaN (so "v >= t" is false like the comparison).
  EXPECT_EQ(least_true([](double) { return true; }), 0.0);
  EXPECT_TRUE(std::isnan(least_true([](double v) { return f_mg(v) > INFINITY; })));
}

}  // namespace
}  // namespace inclino::calib
