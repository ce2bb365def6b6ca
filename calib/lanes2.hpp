// Two doubles operated on lane by lane, for the per-sample path: pitch and roll, or
// the x and y of an acceleration, go through the same operations side by side. SSE2 on x86-64
// (one instruction for both lanes), two scalars elsewhere. Every lane's result is the scalar IEEE
// operation's, bit for bit: add, sub, mul, div and sqrt are correctly rounded either way, and
// nothing is contracted into an FMA (separate mul and add instructions, no -mfma).
//   V2: the two values; M2: a per-lane condition (all ones or all zeros per lane with SSE2).
//   Comparisons are ordered: false in a lane holding NaN, as the scalar operators.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace inclino::calib::lanes {

// A double as the template argument of constant<>(): its bit pattern. Clang 14, which builds
// the fuzz targets, takes no floating-point template arguments (GCC 12 does).
constexpr std::uint64_t bits(double value) {
  return std::bit_cast<std::uint64_t>(value);
}

#if defined(__SSE2__)

struct V2 {
  __m128d v;
};
struct M2 {
  __m128d v;
};

// (lane 0, lane 1).
inline V2 make(double l0, double l1) {
  return {_mm_set_pd(l1, l0)};
}
inline V2 splat(double a) {
  return {_mm_set1_pd(a)};
}
// p[0], p[1] (any alignment).
inline V2 load(const double* p) {
  return {_mm_loadu_pd(p)};
}
// p[0], p[1] with p 16-byte aligned: the load can be the operand of the instruction using it.
inline V2 load_aligned(const double* p) {
  return {_mm_load_pd(p)};
}

namespace constants {
// (C, C) in memory. Not const on purpose, and never written: GCC 12 builds a vector constant it
// can see as a scalar load and an unpack (two instructions per use); a value it cannot see is
// loaded as the memory operand of the instruction that uses it (none).
template <std::uint64_t B>
struct Pair {
  alignas(16) static inline double v[2] = {std::bit_cast<double>(B), std::bit_cast<double>(B)};
};
}  // namespace constants

// splat(c) for a constant c given as bits(c), as a memory operand (constants::Pair).
template <std::uint64_t B>
inline V2 constant() {
  return {_mm_load_pd(constants::Pair<B>::v)};
}
inline void store(double* p, V2 a) {
  _mm_storeu_pd(p, a.v);
}
// *p0 = lane 0, *p1 = lane 1 (two scalar stores, no shuffle).
inline void store_lanes(double* p0, double* p1, V2 a) {
  _mm_storel_pd(p0, a.v);
  _mm_storeh_pd(p1, a.v);
}
inline double lane0(V2 a) {
  return _mm_cvtsd_f64(a.v);
}
inline double lane1(V2 a) {
  return _mm_cvtsd_f64(_mm_unpackhi_pd(a.v, a.v));
}
// (lane 0, lane 0) and (lane 1, lane 1): splat(lane0(a)) and splat(lane1(a)) in one unpack (GCC
// 12 builds splat(lane1(a)) as two, the lane's extraction and its splat).
inline V2 broadcast0(V2 a) {
  return {_mm_unpacklo_pd(a.v, a.v)};
}
inline V2 broadcast1(V2 a) {
  return {_mm_unpackhi_pd(a.v, a.v)};
}

inline V2 operator+(V2 a, V2 b) {
  return {_mm_add_pd(a.v, b.v)};
}
inline V2 operator-(V2 a, V2 b) {
  return {_mm_sub_pd(a.v, b.v)};
}
inline V2 operator*(V2 a, V2 b) {
  return {_mm_mul_pd(a.v, b.v)};
}
inline V2 operator/(V2 a, V2 b) {
  return {_mm_div_pd(a.v, b.v)};
}
inline V2 sqrt(V2 a) {
  return {_mm_sqrt_pd(a.v)};
}
inline V2 abs(V2 a) {
  return {_mm_andnot_pd(constant<bits(-0.0)>().v, a.v)};
}

inline M2 operator<(V2 a, V2 b) {
  return {_mm_cmplt_pd(a.v, b.v)};
}
inline M2 operator<=(V2 a, V2 b) {
  return {_mm_cmple_pd(a.v, b.v)};
}
inline M2 operator>(V2 a, V2 b) {
  return {_mm_cmpgt_pd(a.v, b.v)};
}
inline M2 operator>=(V2 a, V2 b) {
  return {_mm_cmpge_pd(a.v, b.v)};
}
inline M2 operator==(V2 a, V2 b) {
  return {_mm_cmpeq_pd(a.v, b.v)};
}
inline M2 operator&(M2 a, M2 b) {
  return {_mm_and_pd(a.v, b.v)};
}
inline M2 operator^(M2 a, M2 b) {
  return {_mm_xor_pd(a.v, b.v)};
}
// True when the condition holds in both lanes.
inline bool all(M2 m) {
  return _mm_movemask_pd(m.v) == 3;
}
// The condition as two bits: bit i set when it holds in lane i.
inline unsigned mask_bits(M2 m) {
  return static_cast<unsigned>(_mm_movemask_pd(m.v));
}

// Lane by lane: m ? a : b.
inline V2 select(M2 m, V2 a, V2 b) {
  return {_mm_or_pd(_mm_and_pd(m.v, a.v), _mm_andnot_pd(m.v, b.v))};
}
// Lane by lane a < b ? a : b, so b when either is NaN (minpd's rule, one instruction).
inline V2 min(V2 a, V2 b) {
  return {_mm_min_pd(a.v, b.v)};
}
// Lane by lane a > b ? a : b, so b when either is NaN (maxpd's rule).
inline V2 max(V2 a, V2 b) {
  return {_mm_max_pd(a.v, b.v)};
}
// Lane by lane std::trunc for |a| < 2^31 (through int32, as static_cast<std::int32_t>).
inline V2 trunc_small(V2 a) {
  return {_mm_cvtepi32_pd(_mm_cvttpd_epi32(a.v))};
}
// Lane by lane static_cast<std::int32_t>(a) (truncation) for |a| < 2^15, as two int16 in one
// word: lane 0 in bits 0..15, lane 1 in bits 16..31 (cvttpd2dq, packssdw: no lane leaves the
// vector registers).
inline std::uint32_t trunc_int16x2(V2 a) {
  const __m128i i = _mm_cvttpd_epi32(a.v);
  return static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_packs_epi32(i, i)));
}
// Lane by lane: m ? a : +0.
inline V2 select_or_zero(M2 m, V2 a) {
  return {_mm_and_pd(m.v, a.v)};
}
// Lane by lane: m ? -a : a (the sign bit flipped, exact).
inline V2 negate_where(M2 m, V2 a) {
  return {_mm_xor_pd(a.v, _mm_and_pd(m.v, constant<bits(-0.0)>().v))};
}
// Lane by lane std::copysign(mag, sgn).
inline V2 copysign(V2 mag, V2 sgn) {
  const __m128d sign = constant<bits(-0.0)>().v;
  return {_mm_or_pd(_mm_andnot_pd(sign, mag.v), _mm_and_pd(sign, sgn.v))};
}

#else  // two scalars

struct V2 {
  double v[2];
};
struct M2 {
  bool v[2];
};

inline V2 make(double l0, double l1) {
  return {{l0, l1}};
}
inline V2 splat(double a) {
  return {{a, a}};
}
inline V2 load(const double* p) {
  return {{p[0], p[1]}};
}
inline V2 load_aligned(const double* p) {
  return load(p);
}
template <std::uint64_t B>
inline V2 constant() {
  return splat(std::bit_cast<double>(B));
}
inline void store(double* p, V2 a) {
  p[0] = a.v[0], p[1] = a.v[1];
}
inline void store_lanes(double* p0, double* p1, V2 a) {
  *p0 = a.v[0], *p1 = a.v[1];
}
inline double lane0(V2 a) {
  return a.v[0];
}
inline double lane1(V2 a) {
  return a.v[1];
}
inline V2 broadcast0(V2 a) {
  return splat(a.v[0]);
}
inline V2 broadcast1(V2 a) {
  return splat(a.v[1]);
}

#define INCLINO_LANES_OP(R, op, T)                 \
  inline R operator op(T a, T b) {                 \
    return {{a.v[0] op b.v[0], a.v[1] op b.v[1]}}; \
  }
INCLINO_LANES_OP(V2, +, V2)
INCLINO_LANES_OP(V2, -, V2)
INCLINO_LANES_OP(V2, *, V2)
INCLINO_LANES_OP(V2, /, V2)
INCLINO_LANES_OP(M2, <, V2)
INCLINO_LANES_OP(M2, <=, V2)
INCLINO_LANES_OP(M2, >, V2)
INCLINO_LANES_OP(M2, >=, V2)
INCLINO_LANES_OP(M2, ==, V2)
INCLINO_LANES_OP(M2, &, M2)
INCLINO_LANES_OP(M2, ^, M2)
#undef INCLINO_LANES_OP
inline V2 sqrt(V2 a) {
  return {{std::sqrt(a.v[0]), std::sqrt(a.v[1])}};
}
inline V2 abs(V2 a) {
  return {{std::fabs(a.v[0]), std::fabs(a.v[1])}};
}
inline bool all(M2 m) {
  return m.v[0] && m.v[1];
}
inline unsigned mask_bits(M2 m) {
  return (m.v[0] ? 1u : 0u) | (m.v[1] ? 2u : 0u);
}
inline V2 select(M2 m, V2 a, V2 b) {
  return {{m.v[0] ? a.v[0] : b.v[0], m.v[1] ? a.v[1] : b.v[1]}};
}
inline V2 select_or_zero(M2 m, V2 a) {
  return select(m, a, splat(0.0));
}
inline std::uint32_t trunc_int16x2(V2 a) {
  return static_cast<std::uint16_t>(static_cast<std::int32_t>(a.v[0])) |
         static_cast<std::uint32_t>(static_cast<std::uint16_t>(static_cast<std::int32_t>(a.v[1])))
             << 16;
}
inline V2 min(V2 a, V2 b) {
  return {{a.v[0] < b.v[0] ? a.v[0] : b.v[0], a.v[1] < b.v[1] ? a.v[1] : b.v[1]}};
}
inline V2 max(V2 a, V2 b) {
  return {{a.v[0] > b.v[0] ? a.v[0] : b.v[0], a.v[1] > b.v[1] ? a.v[1] : b.v[1]}};
}
inline V2 negate_where(M2 m, V2 a) {
  return {{m.v[0] ? -a.v[0] : a.v[0], m.v[1] ? -a.v[1] : a.v[1]}};
}
inline V2 copysign(V2 mag, V2 sgn) {
  return {{std::copysign(mag.v[0], sgn.v[0]), std::copysign(mag.v[1], sgn.v[1])}};
}

#endif

}  // namespace inclino::calib::lanes
