// Pitch and roll from a calibrated acceleration in the three angle modes of SPEC section 3.
// The one implementation the device (Tilt frame, Modbus registers) and the gateway both use.
//
// Body axes: Xb forward, Yb right, Zb down; lying flat reads (0, 0, +1) g. Pitch is the angle of
// Xb above the horizontal plane, roll the angle of Yb below it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace inclino::calib {

// Values as stored in object 0x2001.
enum class AngleMode : std::uint8_t { full = 0, horizon = 1, euler = 2 };

std::string_view angle_mode_name(AngleMode m);
// "full", "horizon" or "euler"; nullopt otherwise.
std::optional<AngleMode> parse_angle_mode(std::string_view name);

// When a reading is too far from 1 g to be a static tilt.
struct AngleLimits {
  double min_g = 0.85;        // below: magnitude flagged (vibration, acceleration)
  double max_g = 1.15;        // above: magnitude flagged
  double free_fall_g = 0.30;  // below: free fall, angles not meaningful
};

struct Tilt {
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
  double magnitude_g = 0.0;
  bool inverted = false;       // Az1 < 0 (Zb points up): status bit 6
  bool magnitude_off = false;  // |g| outside [min_g, max_g]
  bool free_fall = false;      // |g| < free_fall_g
  bool valid = true;           // false on free fall or non-finite input; angles are then 0
};

// Pitch and roll of a calibrated reading in g. Never NaN: non-finite input gives 0, 0, !valid.
//  full:    (-180, 180]; when Az1 < 0 the angle with the larger magnitude continues past +-90.
//           The original SPEC rule, kept for callers that hold no state; it jumps where
//           |pitch0| = |roll0| inverted and at Az1 = 0: use FullModeTracker for a stream.
//  horizon: both in [-90, 90] (CiA 410 slope), `inverted` tells the hemisphere.
//  euler:   ST DT0058 Rxyz: roll = atan2(Ay1, Az1) in (-180, 180], pitch in [-90, 90].
Tilt compute_tilt(const Eigen::Vector3d& accel_g, AngleMode mode, const AngleLimits& limits = {});

// compute_tilt(accel_g, AngleMode::horizon, {})'s (pitch_deg, roll_deg), bit for bit, without
// its magnitude fields: both angles on two lanes, no |a| root (for the certificate's grid, which
// computes 50 000 of them per calibration).
std::array<double, 2> horizon_angles_deg(const Eigen::Vector3d& accel_g);

// Which angle carries the inversion in `full` mode (docs/angles.md).
enum class FullBranch : std::uint8_t { pitch, roll };

// `full` mode on one branch, continuous on the whole sphere but at two points. Upright (Az1 >= 0)
// both branches give (pitch0, roll0) exactly. Inverted, the pitch branch keeps roll0 and turns
// pitch on through +-180 (flat upside down: 180, 0; a pure pitch rotation reads its angle), the
// roll branch the other way round. Pitch branch singular at rolled +-135 deg, roll branch at
// pitched +-135 deg: within asin(0.1) = 5.74 deg of them a 0.1 deg rotation can move the angle
// by more than 1 deg (no rule that reads a full turn can do better: docs/angles.md).
Tilt compute_tilt_full(const Eigen::Vector3d& accel_g, FullBranch branch,
                       const AngleLimits& limits = {});

// `full` mode for a stream of readings (per sample, e.g. the device's pipeline): the branch is
// chosen while upright, where both branches agree, by the larger of |pitch0|, |roll0| (pitch
// on a tie), and kept while inverted. Pitching over reads pitch past 90, rolling over roll past
// 90, and no 0.1 deg rotation moves an angle by more than 1 deg away from the branch's two
// singular points. A stream that starts inverted chooses as if it had just turned over.
class FullModeTracker {
 public:
  Tilt update(const Eigen::Vector3d& accel_g, const AngleLimits& limits = {});
  FullBranch branch() const { return branch_; }
  void reset() { *this = FullModeTracker{}; }

 private:
  FullBranch branch_ = FullBranch::pitch;
  bool primed_ = false;
};

// Smallest signed difference a - b of two angles in degrees, in (-180, 180].
double angle_diff_deg(double a_deg, double b_deg);

// Mean of angles on the circle, atan2(sum sin, sum cos): the mean of 179.9 and -179.9 is 180,
// where the arithmetic mean reads 0.
class CircularMean {
 public:
  void add(double deg);
  // In (-180, 180]; nullopt when empty or when the angles cancel (e.g. 0 and 180).
  std::optional<double> mean_deg() const;
  std::uint64_t count() const { return n_; }
  void reset() { *this = CircularMean{}; }

 private:
  double sin_sum_ = 0.0, cos_sum_ = 0.0;
  std::uint64_t n_ = 0;
};

}  // namespace inclino::calib

#include "calib/angles_inline.hpp"  // IWYU pragma: export
