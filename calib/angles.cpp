// Pitch and roll (SPEC section 3), with a = (Ax1, Ay1, Az1) in g:
//   pitch0 = atan2(-Ax1, sqrt(Ay1^2 + Az1^2))     roll0 = atan2(Ay1, sqrt(Ax1^2 + Az1^2))
// full:    Az1 >= 0: (pitch0, roll0); Az1 < 0: the larger of |pitch0|, |roll0| (pitch on a tie)
//          becomes +-180 - angle, e.g. flat upside down reads pitch 180, roll 0.
// horizon: (pitch0, roll0).
// euler:   (pitch0, atan2(Ay1, Az1)).
// Full-mode branches (docs/angles.md), h(t) = (pi/4) t + (1 - pi/4) t^3 on t in [-1, 1]:
//   pitch branch: roll0,  pitch = atan2(-Ax1, sqrt(Ay1^2 + Az1^2) * k),
//   roll branch:  pitch0, roll  = atan2(Ay1, sqrt(Ax1^2 + Az1^2) * k),
//   k = 1 upright, else h((beta - 45 deg) / 45 deg) with beta = atan2(|Ay1|, -Az1) (pitch
//   branch) or atan2(|Ax1|, -Az1) (roll branch) in [0, 90] deg. k = 1 at Az1 = 0 (continuous),
//   -1 on the plane of a pure rotation (pitch = 180 - pitch0 there), 0 at beta = 45 deg: the
//   two singular points. h' = 1 per radian at 0 makes them isotropic: the angle turns once
//   around each at the least rate possible, 1 / sin(distance).
// Circular mean of angles t_k: atan2(sum sin t_k, sum cos t_k).
// The per-sample atan2 (pitch0, roll0, euler roll, beta) is calib::fast_atan2, within 1e-15 rad
// of the exact angle and 1.2e-13 deg of std::atan2 in degrees (calib/fast_atan2.hpp); the
// circular mean keeps std::atan2.
#include "calib/angles.hpp"

#include <cmath>
#include <numbers>

#include "calib/fast_atan2.hpp"

namespace inclino::calib {

namespace {
using detail::kDeg;
using detail::norm2;
using detail::wrap180;

// Continues an angle in [-90, 90] past +-90 into the other hemisphere.
double beyond90(double deg) {
  return wrap180(deg >= 0.0 ? 180.0 - deg : -180.0 - deg);
}

bool check_reading(const Eigen::Vector3d& a, const AngleLimits& limits, Tilt& t) {
  return detail::check_reading(a, limits, t);
}
}  // namespace

Tilt compute_tilt_full(const Eigen::Vector3d& a, FullBranch branch, const AngleLimits& limits) {
  return detail::tilt_full(a, branch, limits);
}

std::string_view angle_mode_name(AngleMode m) {
  switch (m) {
    case AngleMode::full:
      return "full";
    case AngleMode::horizon:
      return "horizon";
    case AngleMode::euler:
      return "euler";
  }
  return "?";
}

std::optional<AngleMode> parse_angle_mode(std::string_view name) {
  for (AngleMode m : {AngleMode::full, AngleMode::horizon, AngleMode::euler})
    if (angle_mode_name(m) == name) return m;
  return std::nullopt;
}

Tilt compute_tilt(const Eigen::Vector3d& a, AngleMode mode, const AngleLimits& limits) {
  Tilt t;
  if (!check_reading(a, limits, t)) return t;
  const double pitch0 = fast_atan2(-a.x(), norm2(a.y(), a.z())) * kDeg;
  if (mode == AngleMode::euler) {  // roll0 not used
    t.pitch_deg = pitch0 + 0.0;
    t.roll_deg = wrap180(fast_atan2(a.y(), a.z()) * kDeg) + 0.0;
    return t;
  }
  const double roll0 = fast_atan2(a.y(), norm2(a.x(), a.z())) * kDeg;
  switch (mode) {
    case AngleMode::full:
      t.pitch_deg = pitch0;
      t.roll_deg = roll0;
      if (t.inverted) {
        if (std::fabs(pitch0) >= std::fabs(roll0))
          t.pitch_deg = beyond90(pitch0);
        else
          t.roll_deg = beyond90(roll0);
      }
      break;
    case AngleMode::horizon:
      t.pitch_deg = pitch0;
      t.roll_deg = roll0;
      break;
    case AngleMode::euler:  // returned above
      break;
  }
  // atan2 returns -0.0 for some inputs; report +0.
  t.pitch_deg += 0.0;
  t.roll_deg += 0.0;
  return t;
}

std::array<double, 2> horizon_angles_deg(const Eigen::Vector3d& a) {
  // Upright (Az1 >= 0), full mode's angles are the horizon formula's (compute_tilt_full), on two
  // lanes bit for bit as the scalars (detail::full_angles); both lie in [-90, 90], where the
  // wrap is only the + 0 of compute_tilt. Free fall is compute_tilt's |a| < free_fall_g, decided
  // on the square exactly (check_reading_angles). Anything else takes compute_tilt itself.
  static const double kFreeFallG2 = free_fall_g2_of(AngleLimits{});
  Tilt checked;
  if (a.z() >= 0.0 && detail::check_reading_angles(a, kFreeFallG2, checked)) [[likely]] {
    const lanes::V2 deg = detail::full_angles(a, FullBranch::pitch);
    return {lanes::lane0(deg), lanes::lane1(deg)};
  }
  const Tilt t = compute_tilt(a, AngleMode::horizon);
  return {t.pitch_deg, t.roll_deg};
}

double angle_diff_deg(double a_deg, double b_deg) {
  return wrap180(a_deg - b_deg);
}

void CircularMean::add(double deg) {
  if (!std::isfinite(deg)) return;
  sin_sum_ += std::sin(deg / kDeg);
  cos_sum_ += std::cos(deg / kDeg);
  ++n_;
}

std::optional<double> CircularMean::mean_deg() const {
  // The resultant of n unit vectors that cancel is rounding noise, about n * 1e-16.
  if (n_ == 0 || std::hypot(sin_sum_, cos_sum_) < 1e-9 * static_cast<double>(n_))
    return std::nullopt;
  return wrap180(std::atan2(sin_sum_, cos_sum_) * kDeg) + 0.0;
}

}  // namespace inclino::calib
