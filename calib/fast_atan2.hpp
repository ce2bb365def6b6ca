// atan2 for the per-sample angles: one division and a degree-21 odd polynomial instead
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
#include <type_traits>

#include "calib/always_inline.hpp"
#include "calib/lanes2.hpp"

namespace inclino::calib {

namespace detail {
inline constexpr double kTanPi8 = 0.41421356237309503;  // sqrt(2) - 1
inline constexpr double kPi = std::numbers::pi, kPi2 = kPi / 2, kPi4 = kPi / 4;
inline constexpr double k3Pi4 = 2.356194490192345;  // the double nearest 3 pi / 4
template <std::uint64_t V, class T>
inline T c() {
  if constexpr (std::is_same_v<T, double>)
    return std::bit_cast<double>(V);
  else
    return lanes::constant<V>();
}
// q(s) of the derivation, Estrin's scheme.
template <class T>
inline T atan_q(T s) {
  const T s2 = s * s, s4 = s2 * s2, s8 = s4 * s4;
  // c<bits(v)>(): v as a double or as both lanes (lanes::constant, a memory operand).
  return (c<lanes::bits(-0.3333333333333325), T>() + c<lanes::bits(0.19999999999898055), T>() * s) +
         s2 * (c<lanes::bits(-0.1428571426603675), T>() +
               c<lanes::bits(0.11111109632646955), T>() * s) +
         s4 * ((c<lanes::bits(-0.09090852431505488), T>() +
                c<lanes::bits(0.07691052888381247), T>() * s) +
               s2 * (c<lanes::bits(-0.06649589720185561), T>() +
                     c<lanes::bits(0.05736185185327642), T>() * s)) +
         s8 * (c<lanes::bits(-0.04482850449708469), T>() +
               c<lanes::bits(0.022743902656055522), T>() * s);
}
}  // namespace detail

// atan2(y, x) within 1e-15 rad (the derivation above); std::atan2 outside the fast domain.
inline double fast_atan2(double y, double x) {
  using namespace detail;
  const double ax = std::fabs(x), ay = std::fabs(y);
  // Also false for NaN: every special case goes to libm.
  if (!(ax > 0.0 && ay > 0.0 && ax <= 0x1p1000 && ay <= 0x1p1000)) return std::atan2(y, x);
  const bool swap = ay > ax;
  const double lo = swap ? ax : ay, hi = swap ? ay : ax;
  const bool reduce = lo > kTanPi8 * hi;
  const double r = reduce ? (lo - hi) / (lo + hi) : lo / hi;
  const double s = r * r;
  const double p = r + (r * s) * atan_q(s);
  // C and sigma by (reduce, swap, x < 0): C + sigma p.
  static constexpr double kC[8] = {0.0, kPi4, kPi2, kPi4, kPi, k3Pi4, kPi2, k3Pi4};
  static constexpr double kSigma[8] = {1.0, 1.0, -1.0, -1.0, -1.0, -1.0, 1.0, 1.0};
  const int k = (x < 0.0 ? 4 : 0) | (swap ? 2 : 0) | (reduce ? 1 : 0);
  return std::copysign(kC[k] + kSigma[k] * p, y);
}

// fast_atan2 of two lanes at once, lane i fast_atan2(y_i, x_i) bit for bit: the same operations
// lane by lane, with C computed instead of looked up, C = (reduce ? pi/4 : 0), then pi/2 - C when
// |y| > |x|, then pi - C when x < 0. Each step is a double operation whose result is kC's entry:
// pi/2 - pi/4 = pi/4 and pi - pi/2 = pi/2 exactly (powers of two apart), pi - pi/4 rounds to
// k3Pi4, pi - 0 and pi/2 - 0 are pi and pi/2. sigma = -1 when exactly one of |y| > |x| and x < 0
// holds (kSigma), applied as a sign flip (exact, as the product by -1). The domain test on
// lo = min and hi = max is the scalar one (lo > 0 and hi <= 2^1000; a NaN lands in lo or hi and
// fails it); a lane outside it sends both lanes to the scalar function. The selects by swap are
// min(ax, ay) = (ax < ay ? ax : ay) and max(ay, ax) = (ay > ax ? ay : ax), the same condition
// (also false for NaN). In the domain (lo > 0, finite), the reduced operands are
// lo - (reduce ? hi : +0) and hi + (reduce ? lo : +0): lo - 0 = lo, hi + 0 = hi and hi + lo =
// lo + hi exactly.
INCLINO_ALWAYS_INLINE lanes::V2 fast_atan2x2(lanes::V2 y, lanes::V2 x) {
  using namespace lanes;
  using namespace detail;
  const V2 ax = abs(x), ay = abs(y);
  const M2 swap = ay > ax;
  const V2 lo = min(ax, ay), hi = max(ay, ax);
  if (!all((lo > splat(0.0)) & (hi <= constant<bits(0x1p1000)>()))) [[unlikely]]
    return make(fast_atan2(lane0(y), lane0(x)), fast_atan2(lane1(y), lane1(x)));
  const M2 reduce = lo > constant<bits(kTanPi8)>() * hi;
  const V2 r = (lo - select_or_zero(reduce, hi)) / (hi + select_or_zero(reduce, lo));
  const V2 s = r * r;
  const V2 p = r + (r * s) * atan_q(s);
  const M2 negative_x = x < splat(0.0);
  V2 c = select_or_zero(reduce, constant<bits(kPi4)>());
  c = select(swap, constant<bits(kPi2)>() - c, c);
  c = select(negative_x, constant<bits(kPi)>() - c, c);
  return copysign(c + negate_where(swap ^ negative_x, p), y);
}

}  // namespace inclino::calib
