// atan2 for the per-sample angles (issue 14): one division and a degree-21 odd polynomial instead
// of libm's table-driven atan2, within 1e-15 rad of the exact angle.
//
//   fast_atan2(y, x), for finite x, y with 0 < |x|, |y| <= 2^1000 (every other input, i.e. zeros,
//   infinities, NaN and huge values: std::atan2 itself, so those results are unchanged):
//     lo = min(|x|, |y|), hi = max(|x|, |y|), c = tan(pi/8) = sqrt(2) - 1
//     lo <= c hi:  r = lo / hi,                 a = atan(r)             (r in [0, c])
//     else:        r = (lo - hi) / (lo + hi),   a = pi/4 + atan(r)      (r in [-c, 0]; the identity
//                  atan(t) = pi/4 + atan((t - 1) / (t + 1)) with t = lo / hi, one division)
//     atan(r) ~ p(r) = r + r s q(s),  s = r^2,  q = sum c_i s^i, i = 0..9   (Estrin's scheme)
//     |y| > |x|: a = pi/2 - a;   x < 0: a = pi - a;   result copysign(a, y)
//   the three offsets folded into one: a = C + sigma p(r), C in {0, pi/4, pi/2, 3pi/4, pi} and
//   sigma = +-1 by (reduced, |y| > |x|, x < 0), e.g. reduced and |y| > |x|: pi/2 - (pi/4 + p).
//
// Error bound, |fast_atan2(y, x) - atan2(y, x)| (exact atan2, radians), u = 2^-53 = 1.11e-16:
//   q: c_i from a Chebyshev fit (mpmath chebyfit, 60 digits) of (atan(sqrt s) - sqrt s) / s^1.5 on
//     s in [0, 0.4143^2], rounded to double. |p(r) - atan(r)| with those double c_i, evaluated
//     exactly (mpmath) at 200 001 points of [0, 0.4143]: <= 5.4e-17; |p' - atan'| <= 5.3e-14
//     there, so between points (spacing 2.1e-6) at most 1.1e-19 more; p and atan are odd.
//     0.4143 > c(1 + 2u) covers the rounded reduction: |r| <= 0.41422.     ->  5.5e-17
//   r: lo / hi rounds once, (lo - hi) / (lo + hi) three times: relative <= 3u, and
//     |atan'| <= 1, so <= 3u * 0.4143                                      ->  1.4e-16
//   p evaluated in double: each term c_i s^i of q carries <= 10 roundings (gamma_10 = 1.11e-15)
//     and sum |c_i| s^i <= 0.3726, so |dq| <= 4.2e-16; times |r s| <= 0.0711: 3.0e-17; the
//     products r s and (r s) q and s itself: 3u on |r s q| <= 0.0237: 0.8e-17; r + r s q rounds
//     once on <= 0.393: 4.4e-17                                           ->  1.0e-16
//   C + sigma p: C as a double is <= 1.23e-16 off (pi 1.22e-16, 3pi/4 9.2e-17, pi/2 6.1e-17,
//     pi/4 3.1e-17), the sum (< 4) rounds once by <= 2.22e-16               ->  3.5e-16
//   sum                                                                     <=  6.4e-16 < 1e-15
// std::atan2 (glibc) is within 1 ulp (<= 4.4e-16 on [-pi, pi]) of the exact angle, so the two
// differ by at most 1.5e-15 rad; in degrees (both times 180/pi, each product rounding by <= 1.4e-14
// below 180) by at most 1.2e-13 deg. A Tilt frame (0.01 deg) or any register can therefore only
// change where the angle lies within 1.2e-13 deg of a rounding boundary. tests/calib/
// fast_atan2_test.cpp checks the bound against long double atan2l and std::atan2 on a dense sweep.
#pragma once

#include <cmath>
#include <numbers>

namespace inclino::calib {

// atan2(y, x) within 1e-15 rad (the derivation above); std::atan2 outside the fast domain.
inline double fast_atan2(double y, double x) {
  const double ax = std::fabs(x), ay = std::fabs(y);
  // Also false for NaN: every special case goes to libm.
  if (!(ax > 0.0 && ay > 0.0 && ax <= 0x1p1000 && ay <= 0x1p1000)) return std::atan2(y, x);
  constexpr double kTanPi8 = 0.41421356237309503;  // sqrt(2) - 1
  constexpr double kPi = std::numbers::pi, kPi2 = kPi / 2, kPi4 = kPi / 4;
  constexpr double k3Pi4 = 2.356194490192345;  // the double nearest 3 pi / 4
  const bool swap = ay > ax;
  const double lo = swap ? ax : ay, hi = swap ? ay : ax;
  const bool reduce = lo > kTanPi8 * hi;
  const double r = reduce ? (lo - hi) / (lo + hi) : lo / hi;
  const double s = r * r, s2 = s * s, s4 = s2 * s2, s8 = s4 * s4;
  constexpr double c0 = -0.3333333333333325, c1 = 0.19999999999898055, c2 = -0.1428571426603675,
                   c3 = 0.11111109632646955, c4 = -0.09090852431505488, c5 = 0.07691052888381247,
                   c6 = -0.06649589720185561, c7 = 0.05736185185327642, c8 = -0.04482850449708469,
                   c9 = 0.022743902656055522;
  const double q = (c0 + c1 * s) + s2 * (c2 + c3 * s) + s4 * ((c4 + c5 * s) + s2 * (c6 + c7 * s)) +
                   s8 * (c8 + c9 * s);
  const double p = r + (r * s) * q;
  // C and sigma by (reduce, swap, x < 0): C + sigma p.
  static constexpr double kC[8] = {0.0, kPi4, kPi2, kPi4, kPi, k3Pi4, kPi2, k3Pi4};
  static constexpr double kSigma[8] = {1.0, 1.0, -1.0, -1.0, -1.0, -1.0, 1.0, 1.0};
  const int k = (x < 0.0 ? 4 : 0) | (swap ? 2 : 0) | (reduce ? 1 : 0);
  return std::copysign(kC[k] + kSigma[k] * p, y);
}

}  // namespace inclino::calib
