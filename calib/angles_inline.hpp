// The per-sample part of calib/angles.cpp (its header has the equations), inline so that a
// caller per sample (the device's pipeline, through FullModeTracker::update) compiles it into its
// own loop: no calls, the Tilt kept in registers. Included by calib/angles.hpp; not for direct use.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "calib/all_finite.hpp"
#include "calib/always_inline.hpp"
#include "calib/exact_threshold.hpp"
#include "calib/fast_atan2.hpp"

namespace inclino::calib {

namespace detail {

inline constexpr double kDeg = 180.0 / std::numbers::pi;

// Maps an angle to (-180, 180]. Most angles already are: they return as they are, which is what
// fmod gives them (fmod is exact, and |deg| < 360 is its own remainder).
inline double wrap180(double deg) {
  if (deg > -180.0 && deg <= 180.0) [[likely]]
    return deg;
  double w = std::fmod(deg, 360.0);
  if (w > 180.0) w -= 360.0;
  if (w <= -180.0) w += 360.0;
  return w;
}

// sqrt(u^2 + v^2). hypot's guard against overflow and underflow of the squares costs as much as
// the root, and a reading in g (|g| ~ 1) never needs it: outside [1e-300, 1e300] hypot itself.
// Relative error below 4e-16 (squares, sum and root each round once), hypot's below 2.2e-16.
inline double norm2(double u, double v) {
  const double s = u * u + v * v;
  if (s > 1e-300 && s < 1e300) [[likely]]
    return std::sqrt(s);
  return std::hypot(u, v);
}

// The factor k of the branch formula for the two axes other than the continued one.
inline double branch_factor(double other, double az) {
  if (az >= 0.0) return 1.0;
  constexpr double kQuarter = std::numbers::pi / 4.0;
  const double t = (fast_atan2(std::fabs(other), -az) - kQuarter) / kQuarter;
  return kQuarter * t + (1.0 - kQuarter) * t * t * t;
}

// Magnitude flags and validity of a reading; false when the angles are not meaningful.
inline bool check_reading(const Eigen::Vector3d& a, const AngleLimits& limits, Tilt& t) {
  if (!a.allFinite()) [[unlikely]] {
    t.valid = false;
    t.magnitude_off = true;
    return false;
  }
  t.magnitude_g = a.norm();
  t.free_fall = t.magnitude_g < limits.free_fall_g;
  t.magnitude_off = t.magnitude_g < limits.min_g || t.magnitude_g > limits.max_g;
  t.inverted = a.z() < 0.0;
  if (t.free_fall) t.valid = false;
  return t.valid;
}

// check_reading for a caller that reads only the angles, valid and inverted (the device's
// pipeline): free fall decided as a.squaredNorm() < free_fall_g2, which is a.norm() <
// limits.free_fall_g exactly when free_fall_g2 = free_fall_g2_of(limits) (norm = sqrt of the
// squared norm, monotone: calib/exact_threshold.hpp); no square root. magnitude_g stays 0,
// magnitude_off false but for non-finite input.
inline bool check_reading_angles(const Eigen::Vector3d& a, double free_fall_g2, Tilt& t) {
  if (!all_finite(a)) [[unlikely]] {
    t.valid = false;
    t.magnitude_off = true;
    return false;
  }
  t.free_fall = a.squaredNorm() < free_fall_g2;
  t.inverted = a.z() < 0.0;
  if (t.free_fall) t.valid = false;
  return t.valid;
}

// norm2 of two lanes: lane i norm2(u_i, v_i) bit for bit (one root for both).
inline lanes::V2 norm2x2(lanes::V2 u, lanes::V2 v) {
  using namespace lanes;
  const V2 s = u * u + v * v;
  if (all((s > constant<bits(1e-300)>()) & (s < constant<bits(1e300)>()))) [[likely]]
    return sqrt(s);
  return make(norm2(lane0(u), lane0(v)), norm2(lane1(u), lane1(v)));
}

// wrap180(deg) + 0.0 of two lanes (+0 for -0), lane by lane.
inline lanes::V2 wrap180x2(lanes::V2 deg) {
  using namespace lanes;
  if (!all((deg > constant<bits(-180.0)>()) & (deg <= constant<bits(180.0)>()))) [[unlikely]]
    deg = make(wrap180(lane0(deg)), wrap180(lane1(deg)));
  return deg + splat(0.0);
}

// The angles of compute_tilt_full for a reading that passed the check: pitch in lane 0, roll in
// lane 1: atan2((-Ax1, Ay1), (n_p k_p, n_r k_r)) with n_p = norm2(Ay1, Az1), n_r = norm2(Ax1, Az1)
// and the branch factor k on the branch's lane (1, and no product, while upright: n * 1 is n).
INCLINO_ALWAYS_INLINE lanes::V2 full_angles(const Eigen::Vector3d& a, FullBranch branch) {
  using namespace lanes;
  const V2 az = splat(a.z());
  V2 n = norm2x2(make(a.y(), a.x()), az);
  if (a.z() < 0.0) [[unlikely]]
    n = n * (branch == FullBranch::pitch ? make(branch_factor(a.y(), a.z()), 1.0)
                                         : make(1.0, branch_factor(a.x(), a.z())));
  // atan2 gives -180 for (-0, negative) and -0.0 for some inputs: report 180 and +0.
  return wrap180x2(fast_atan2x2(make(-a.x(), a.y()), n) * constant<bits(kDeg)>());
}

// compute_tilt_full: the check, then full_angles.
// kAnglesOnly: check_reading_angles with free_fall_g2 instead of check_reading with limits.
template <bool kAnglesOnly = false>
INCLINO_ALWAYS_INLINE Tilt tilt_full(const Eigen::Vector3d& a, FullBranch branch,
                                     const AngleLimits& limits, double free_fall_g2 = 0.0) {
  Tilt t;
  if constexpr (kAnglesOnly) {
    if (!check_reading_angles(a, free_fall_g2, t)) return t;
  } else {
    if (!check_reading(a, limits, t)) return t;
  }
  const lanes::V2 deg = full_angles(a, branch);
  t.pitch_deg = lanes::lane0(deg);
  t.roll_deg = lanes::lane1(deg);
  return t;
}

// FullModeTracker's rule: the branch chosen while upright (or on the first finite reading).
INCLINO_ALWAYS_INLINE void choose_branch(const Eigen::Vector3d& a, bool& primed,
                                         FullBranch& branch) {
  if (all_finite(a) && (a.z() >= 0.0 || !primed)) {
    branch = std::fabs(a.x()) >= std::fabs(a.y()) ? FullBranch::pitch : FullBranch::roll;
    primed = true;
  }
}

}  // namespace detail

// The threshold of check_reading_angles: the least squared norm whose norm is not below
// limits.free_fall_g (a bisection, for configuration time).
inline double free_fall_g2_of(const AngleLimits& limits) {
  const double g = limits.free_fall_g;
  return least_true([g](double s) { return !(std::sqrt(s) < g); });
}

INCLINO_ALWAYS_INLINE Tilt FullModeTracker::update(const Eigen::Vector3d& a,
                                                   const AngleLimits& limits) {
  detail::choose_branch(a, primed_, branch_);
  return detail::tilt_full(a, branch_, limits);
}

// FullModeTracker for a caller that reads only pitch, roll, valid and inverted (the device's
// pipeline, per sample): those bit for bit as FullModeTracker::update with the AngleLimits the
// threshold came from; magnitude_g and magnitude_off as check_reading_angles (no root for |a|).
class FullModeAngles {
 public:
  explicit FullModeAngles(const AngleLimits& limits = {})
      : free_fall_g2_(free_fall_g2_of(limits)) {}
  INCLINO_ALWAYS_INLINE Tilt update(const Eigen::Vector3d& a) {
    detail::choose_branch(a, primed_, branch_);
    return detail::tilt_full<true>(a, branch_, AngleLimits{}, free_fall_g2_);
  }
  // update() with the angles as (pitch, roll) lanes in `deg` instead of the Tilt's pitch_deg and
  // roll_deg (which stay 0): the same values, (+0, +0) when not valid.
  INCLINO_ALWAYS_INLINE Tilt update(const Eigen::Vector3d& a, lanes::V2& deg) {
    detail::choose_branch(a, primed_, branch_);
    Tilt t;
    if (!detail::check_reading_angles(a, free_fall_g2_, t)) {
      deg = lanes::splat(0.0);
      return t;
    }
    deg = detail::full_angles(a, branch_);
    return t;
  }
  FullBranch branch() const { return branch_; }
  // Forgets the branch (as FullModeTracker::reset), keeps the limits.
  void reset() {
    branch_ = FullBranch::pitch;
    primed_ = false;
  }

 private:
  double free_fall_g2_;
  FullBranch branch_ = FullBranch::pitch;
  bool primed_ = false;
};

}  // namespace inclino::calib
